// One bxCAN image's composition on the host (board_run.hpp): compiled once per image with the
// image's own defines, FSMC_BOARD_PROTOCOL (protocols/<protocol>.hpp), FSMC_BOARD_LINK
// (links/bxcan.hpp), FSMC_FW_Q16, and FSMC_BOARD_TRAITS = fsmc/sim/host_board.hpp (the host
// board: its register blocks, the CAN ones behind the model). FSMC_BOARD_RUN_FN names the entry.
#include "fsmc/sim/board_run_detail.hpp"

#include "fsmc/sim/host_board.hpp"

#include "board_config.hpp"
#include "board_support.hpp"
#include FSMC_BOARD_PROTOCOL
#include FSMC_BOARD_LINK

#include "fsmc/control/controller_config.hpp"
#include "fsmc/math/q16.hpp"
#include "fsmc/node/fc_config.hpp"
#include "fsmc/node/fc_node_concept.hpp"

#include <algorithm>
#include <array>
#include <cstddef>

namespace fsmc::sim::detail {
namespace {

#if FSMC_FW_Q16
using Scalar = fixed::Q16;
#else
using Scalar = float;
#endif
using Controller = control::ControllerOf<Scalar, board::protocol::kFcConfig.controller.kind>;
using FlightNode = board::protocol::FcNode<Controller>;
static_assert(node::FlightControllerNode<FlightNode>);
constexpr std::size_t kInterfaces = std::min(board::protocol::kMaxInterfaces, board::link::kMaxInterfaces);
using BoardLink = board::link::Link<kInterfaces>;

}  // namespace

BoardRunResult FSMC_BOARD_RUN_FN(const SilConfig& cfg, const BoardRunOptions& o, const RunTaps& taps) {
    requireImageConfig(cfg, board::protocol::kFcConfig, FSMC_FW_Q16 != 0);
    BoardHarness h(cfg, o, taps, kInterfaces, board::target::kClockPlan);
    // The composition, as main.cpp builds it: the link's controllers on the node's receive list,
    // the law of the compiled-in configuration, the protocol's node on the link's buses.
    BoardLink link;
    const bool up = link.start(h.clocks(), h.nodeClock(), board::protocol::kFilters);
    h.requireUp(up);
    Controller ctl = control::makeController<Controller>(board::protocol::kFcConfig.controller);
    const node::FcNodeConfig settings = node::fcNodeConfig(board::protocol::kFcConfig);
    FlightNode fc = board::protocol::makeNode(settings, link.buses(), h.nodeClock(), ctl);
    board::TickSchedule schedule;
    schedule.ticked(h.nodeClock().nowMicros());
    const std::uint64_t periodUs = settings.periodNs / 1000u;

    const auto irqs = [&](std::size_t i, std::uint32_t lines) {
        // The driver's handlers while the model's lines are pending (the NVIC's tail-chaining).
        if (i == 0) {
            if ((lines & BxCanIrq::kTx) != 0) board::link::can1Tx();
            if ((lines & BxCanIrq::kRx0) != 0) board::link::can1Rx0();
            if ((lines & BxCanIrq::kSce) != 0) board::link::can1Sce();
        } else {
            if ((lines & BxCanIrq::kTx) != 0) board::link::can2Tx();
            if ((lines & BxCanIrq::kRx0) != 0) board::link::can2Rx0();
            if ((lines & BxCanIrq::kSce) != 0) board::link::can2Sce();
        }
    };
    h.fly([&]() {
        // The superloop's turn at the step's time: poll, and tick as TickSchedule says.
        link.service();
        const std::uint32_t samples = fc.poll();
        const std::uint64_t now = h.nodeClock().nowMicros();
        if (!schedule.due(samples, now, periodUs)) return;
        fc.tick();
        h.noteTick(samples > 0, fc.mode() == can::FcMode::Failsafe);
#if FSMC_FW_SENSORS_IMU
        h.noteEstimate(fc.estimate());
#endif
        schedule.ticked(now);
    }, irqs, [&]() { return fc.loop().status(); },
    [&](std::size_t i) { return link.buses()[i]->counters(); });
    return h.finish();
}

}  // namespace fsmc::sim::detail
