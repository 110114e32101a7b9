// checkStop(): the one place the PIL parts read gStopRequested.
#include "fsmc/pil/error.hpp"

#include "fsmc/sim/cli_common.hpp"

namespace fsmc::pil {

void checkStop() {
    if (fsmc::sim::gStopRequested) throw PilError("interrupted", 130);
}

}  // namespace fsmc::pil
