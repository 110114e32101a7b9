// The fsmc-protocol images (fsmc-fw-float, fsmc-fw-q16): the flight controller as the project's
// own CAN node (node::FcNode: ATTITUDE + RATES in, MOMENT_CMD out, docs/can-protocol.md) at the
// paper's 1 kHz, one tick per sensor pair. What main.cpp needs of a protocol, and all it may know
// of one: the compiled-in configuration, the node it composes (a node::FlightControllerNode),
// and what FSMC-READY and FSMC-STATS add. CMake picks protocols/<protocol>.hpp for each image
// (FSMC_BOARD_PROTOCOL), as the preset picks boards/<board>.hpp; protocols/dronecan.hpp is the
// other one.
#pragma once

#include "../board_config.hpp"
#include "../board_support.hpp"

#include "fsmc/can/protocol.hpp"
#include "fsmc/hal/can.hpp"
#include "fsmc/hal/clock.hpp"
#include "fsmc/node/fc_config.hpp"
#include "fsmc/node/fc_node.hpp"
#include "fsmc/node/param_service.hpp"

#include <array>
#include <cstddef>

/// FSMC-READY's words after the numeric: none ("FSMC-READY q16").
#define FSMC_FW_PROTOCOL_WORDS ""

namespace fsmc::board::protocol {
namespace {  // NOLINT(cert-dcl59-cpp,google-build-namespaces): one translation unit (main.cpp)

/// The compiled-in configuration: board::kFcConfig as it is (1 kHz).
constexpr const node::FcConfig& kFcConfig = board::kFcConfig;

template <class Controller>
using FcNode = node::FcNode<Controller>;

/// The frames the node takes: the list every link installs (bxCAN's filter banks).
inline constexpr auto& kFilters = can::kFcNodeFilters;
/// One interface: the fsmc protocol has no redundant transport.
/// The SLCAN line's clock moves one period per tick only (TickClock): the fsmc node has no
/// timer of its own (its status frames go out with the ticks).
inline constexpr bool kClockRunsWhileSilent = false;
inline constexpr std::size_t kMaxInterfaces = 1;

/// The flight node on the link's bus (built in place: `static FcNode<C> fc = makeNode(...)`) from
/// kFcConfig (the node derives its settings itself: node::fcNodeConfig(kFcConfig), the superloop's
/// `settings` too). Its parameters (a ground station's) are checked by the table's ranges; the
/// board has no parameter storage: a save answers false.
template <class Controller>
FcNode<Controller> makeNode(const node::FcNodeConfig& /*settings*/, std::array<hal::CanBus*, 1> buses,
                            const hal::Clock& clock, Controller& ctl) noexcept {
    static node::RangeCheckHooks<control::kKindOf<Controller>> hooks;
    return FcNode<Controller>(kFcConfig, *buses[0], clock, ctl, hooks);
}

/// Right before the measured tick. No instruction: a scheduling barrier. It keeps the call's
/// set-up (this into r0) after the first SysTick read, inside the measured window, where GCC put
/// it before the loop slept in WFI: the counts stay comparable with the recorded ones
/// (pil.instructions, docs/dronecan.md). The DroneCAN images' GCC schedule needs none.
inline void beforeMeasuredTick() noexcept { asm volatile(""); }

/// The FSMC-STATS line's size (about 270 characters, 315 with the -imu images' estimator pairs).
constexpr std::size_t kStatsLineBytes = 384;

/// What this protocol adds to FSMC-STATS: nothing, and it measures nothing before the flight.
struct Stats {
    /// Measure before the flight (in `nodeStorage`, the flight node's, when it builds a node);
    /// true when the stack must be painted again after it.
    template <class Controller, std::size_t N>
    bool probe(std::byte (& /*nodeStorage*/)[N]) noexcept {
        return false;
    }
    template <class Node>
    char* append(char* p, const Node& /*fc*/) const noexcept {
        return p;
    }
};

}  // namespace
}  // namespace fsmc::board::protocol
