// The ground-station endpoint (node/gcs_endpoint.hpp) compiled exactly as on the board (no
// exceptions, no RTTI, EIGEN_NO_MALLOC, every warning an error) for both nodes and the laws the
// board flies, so a break of a firmware rule fails the host build too.
#include "fsmc/control/controller_config.hpp"
#include "fsmc/math/q16.hpp"
#include "fsmc/node/dronecan_fc_node.hpp"
#include "fsmc/node/fc_node.hpp"
#include "fsmc/node/gcs_endpoint.hpp"

namespace fsmc::node {
template class GcsEndpoint<FcNode<control::FuzzySmc<float>>>;
template class GcsEndpoint<FcNode<control::FuzzySmc<fixed::Q16>>>;
template class GcsEndpoint<FcNode<control::CascadedPid<float>>>;
template class GcsEndpoint<DronecanFcNode<control::FuzzySmc<float>>>;
template class GcsEndpoint<DronecanFcNode<control::FuzzySmc<fixed::Q16>>>;
template class GcsEndpoint<DronecanFcNode<control::CascadedPid<fixed::Q16>>>;
}  // namespace fsmc::node
