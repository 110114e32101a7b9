// Compiles the firmware templates exactly as the board does (no exceptions, no RTTI,
// EIGEN_NO_MALLOC, all warnings as errors), so a template that breaks a firmware rule fails the
// host build too.
#include "fsmc/control/controller_config.hpp"
#include "fsmc/control/mixer.hpp"
#include "fsmc/control/sliding_mode.hpp"
#include "fsmc/dronecan/dna_client.hpp"
#include "fsmc/dronecan/dna_server.hpp"
#include "fsmc/dronecan/dsdl.hpp"
#include "fsmc/dronecan/esc_monitor.hpp"
#include "fsmc/dronecan/node_monitor.hpp"
#include "fsmc/dronecan/transport.hpp"
#include "fsmc/dronecan/types.hpp"
#include "fsmc/estimation/attitude_estimator.hpp"
#include "fsmc/loop/attitude_loop.hpp"
#include "fsmc/math/q16.hpp"
#include "fsmc/node/dronecan_fc_node.hpp"
#include "fsmc/node/estimated_attitude.hpp"
#include "fsmc/node/fc_config.hpp"
#include "fsmc/node/fc_node.hpp"
#include "fsmc/node/fc_node_concept.hpp"

namespace fsmc::control {
template class SlidingModeController<float, FuzzyBound<float>>;
template class SlidingModeController<float, ConstantBound<float>>;
template class FuzzyBound<float>;
template class SlidingModeController<fixed::Q16, FuzzyBound<fixed::Q16>>;
template class SlidingModeController<fixed::Q16, ConstantBound<fixed::Q16>>;
template class FuzzyBound<fixed::Q16>;
template class CascadedPid<float>;
template class CascadedPid<fixed::Q16>;
}  // namespace fsmc::control

namespace fsmc::loop {
template class AttitudeLoop<control::FuzzySmc<float>>;
template class AttitudeLoop<control::Smc<float>>;
template class AttitudeLoop<control::FuzzySmc<fixed::Q16>>;
template class AttitudeLoop<control::Smc<fixed::Q16>>;
template class AttitudeLoop<control::CascadedPid<float>>;
template class AttitudeLoop<control::CascadedPid<fixed::Q16>>;
}  // namespace fsmc::loop

namespace fsmc::can {
template hal::CanFrame encodeMomentCommand<float>(const math::Vec3<float>&, std::uint8_t) noexcept;
template hal::CanFrame encodeMomentCommand<fixed::Q16>(const math::Vec3<fixed::Q16>&, std::uint8_t) noexcept;
}  // namespace fsmc::can

namespace fsmc::node {
template class FcNode<control::FuzzySmc<float>>;
template class FcNode<control::FuzzySmc<fixed::Q16>>;
template class FcNode<control::Smc<fixed::Q16>>;
template class FcNode<control::CascadedPid<float>>;
template class FcNode<control::CascadedPid<fixed::Q16>>;
}  // namespace fsmc::node

namespace fsmc::can {
template hal::CanFrame encodeAttitude<float>(const math::Vec3<float>&, std::uint8_t) noexcept;
template hal::CanFrame encodeAttitude<fixed::Q16>(const math::Vec3<fixed::Q16>&, std::uint8_t) noexcept;
template hal::CanFrame encodeTelemS<fixed::Q16>(const math::Vec3<fixed::Q16>&, std::uint8_t) noexcept;
template hal::CanFrame encodeFcTarget<fixed::Q16>(const math::Vec3<fixed::Q16>&, std::uint8_t) noexcept;
}  // namespace fsmc::can

namespace fsmc::control {
// The factory under firmware rules, as the board calls it.
template FuzzySmc<float> makeController<FuzzySmc<float>>(const ControllerConfig&) noexcept;
template FuzzySmc<fixed::Q16> makeController<FuzzySmc<fixed::Q16>>(const ControllerConfig&) noexcept;
template Smc<fixed::Q16> makeController<Smc<fixed::Q16>>(const ControllerConfig&) noexcept;
template CascadedPid<float> makeController<CascadedPid<float>>(const ControllerConfig&) noexcept;
template CascadedPid<fixed::Q16> makeController<CascadedPid<fixed::Q16>>(const ControllerConfig&) noexcept;
template void retuneController<CascadedPid<fixed::Q16>>(CascadedPid<fixed::Q16>&, const ControllerConfig&) noexcept;
}  // namespace fsmc::control

namespace fsmc::dronecan {
// The DroneCAN transport: the reassembler as a node would size it (4 transfers in flight, the
// 377-byte GetNodeInfo response fits), fed through a type table; the transfer-ID map; a transfer
// emitted to a function and encoded into an array.
template class Reassembler<4, 400>;
template RxResult Reassembler<4, 400>::feed<const TypeTable&>(const hal::CanFrame&, std::uint64_t,
                                                              const TypeTable&, std::uint8_t) noexcept;
template class TransferIdMap<16>;
using FrameSinkFn = bool (*)(const hal::CanFrame&) noexcept;
template TxResult emitTransfer<FrameSinkFn>(const TxTransfer&, FrameSinkFn&&) noexcept;
TxResult encodeTransferChecked(const TxTransfer& t, std::span<hal::CanFrame> out) noexcept;
TxResult encodeTransferChecked(const TxTransfer& t, std::span<hal::CanFrame> out) noexcept {
    return encodeTransfer(t, out);
}
// Every payload codec under firmware rules (the board's DroneCAN node will call these). T names a
// type, which cannot be parenthesised.
// NOLINTBEGIN(bugprone-macro-parentheses)
#define FSMC_DRONECAN_CODEC(T)                                                              \
    template EncodeResult encode<T>(const T&, std::span<std::uint8_t>) noexcept;            \
    template EncodeResult encode<T>(const T&, Payload<T>&) noexcept;                        \
    template Error decode<T>(std::span<const std::uint8_t>, T&) noexcept;                   \
    template struct Payload<T>;
// NOLINTEND(bugprone-macro-parentheses)
FSMC_DRONECAN_PAYLOAD_TYPES(FSMC_DRONECAN_CODEC)  // every payload type of dsdl/types.txt (types.hpp)
#undef FSMC_DRONECAN_CODEC
// The text helpers at every text field's size.
template bool assignText<80>(BoundedArray<std::uint8_t, 80>&, std::string_view) noexcept;
template bool assignText<92>(BoundedArray<std::uint8_t, 92>&, std::string_view) noexcept;
template bool assignText<128>(BoundedArray<std::uint8_t, 128>&, std::string_view) noexcept;
template bool assignText<255>(BoundedArray<std::uint8_t, 255>&, std::string_view) noexcept;
template std::string_view textView<80>(const BoundedArray<std::uint8_t, 80>&) noexcept;
template std::string_view textView<92>(const BoundedArray<std::uint8_t, 92>&) noexcept;
template std::string_view textView<128>(const BoundedArray<std::uint8_t, 128>&) noexcept;
template std::string_view textView<255>(const BoundedArray<std::uint8_t, 255>&) noexcept;
// Dynamic node IDs (the allocatee over a node's I/O, its anonymous requests).
template class NodeIo<4, 400, 16>;
template bool NodeIo<4, 400, 16>::publishAnonymous<DynamicNodeIdAllocation>(const DynamicNodeIdAllocation&, std::uint8_t,
                                                                           std::uint16_t, std::uint64_t) noexcept;
template void DnaClient::poll<NodeIo<4, 400, 16>>(NodeIo<4, 400, 16>&, std::uint64_t) noexcept;
template class DnaServer<32, 4>;
template void DnaServer<32, 4>::poll<NodeIo<4, 400, 16>>(NodeIo<4, 400, 16>&, std::uint64_t) noexcept;
template class RamDnaStorage<32>;
// Node monitoring and the ESCs' telemetry.
template class NodeMonitor<16>;
template void NodeMonitor<16>::poll<NodeIo<4, 400, 16>>(NodeIo<4, 400, 16>&, std::uint64_t) noexcept;
}  // namespace fsmc::dronecan
namespace fsmc::control {
// The motor mixer and its factory under firmware rules.
template class Mixer<float>;
template class Mixer<fixed::Q16>;
template MixerParams<float> mixerParams<float>(const MixerConfig&) noexcept;
template MixerParams<fixed::Q16> mixerParams<fixed::Q16>(const MixerConfig&) noexcept;
template Mixer<float> makeMixer<float>(const MixerConfig&) noexcept;
template Mixer<fixed::Q16> makeMixer<fixed::Q16>(const MixerConfig&) noexcept;
}  // namespace fsmc::control
namespace fsmc::node {
// The FC's attitude source with sensors imu (the estimator behind it), both scalars.
template class EstimatedAttitude<float>;
template class EstimatedAttitude<fixed::Q16>;
// The flight controller as a DroneCAN node, both scalars.
template class DronecanFcNode<control::FuzzySmc<float>>;
template class DronecanFcNode<control::FuzzySmc<fixed::Q16>>;
template class DronecanFcNode<control::CascadedPid<fixed::Q16>>;
// Both nodes are one interface to the runners, the programs and the board.
static_assert(FlightControllerNode<FcNode<control::FuzzySmc<float>>>);
static_assert(FlightControllerNode<FcNode<control::CascadedPid<fixed::Q16>>>);
static_assert(FlightControllerNode<DronecanFcNode<control::FuzzySmc<float>>>);
static_assert(FlightControllerNode<DronecanFcNode<control::FuzzySmc<fixed::Q16>>>);
}  // namespace fsmc::node
namespace fsmc::estimation {
// The attitude estimator under firmware rules, both scalars.
template class AttitudeEstimator<float>;
template class AttitudeEstimator<fixed::Q16>;
}  // namespace fsmc::estimation
