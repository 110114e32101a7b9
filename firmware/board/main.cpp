// The flight-controller firmware of the STM32 boards: the fuzzy sliding-mode attitude loop as a CAN
// node. Three choices make an image, each one header picked by the build, and this file is the
// same for all: it names no board, no driver, no protocol and no link.
//  - the board (the preset's FSMC_BOARD: firmware/board/boards/<board>.hpp, its drivers as
//    hal::drivers, clock plan and QEMU machine; STM32F405 Cortex-M4F, STM32F205 Cortex-M3);
//  - the protocol (FSMC_BOARD_PROTOCOL: firmware/board/protocols/<protocol>.hpp, its configuration,
//    its node and receive filters: node::FcNode for the fsmc protocol, node::DronecanFcNode for
//    DroneCAN);
//  - the link (FSMC_BOARD_LINK: firmware/board/links/<link>.hpp): SLCAN (Lawicel) text on USART1,
//    the link of the processor-in-the-loop run in QEMU and of a USB-serial SLCAN adapter, or the
//    bxCAN controllers on a real bus (CAN1, and CAN2 for DroneCAN's redundant transport), which
//    QEMU does not model: sim_host/board/ flies that composition against a register-level model.
//
// Each protocol's image is built twice: FSMC_FW_Q16=0 (float: on the FPU, or soft-float on the
// M3) and FSMC_FW_Q16=1 (Q16.16), and again for each with FSMC_FW_SENSORS_IMU=1 (the -imu images:
// raw samples and the FC's own estimator, board_config.hpp). It ticks once per complete sensor
// sample (the fsmc protocol's ATTITUDE + RATES pair, DroneCAN's ahrs.Solution; with -imu the
// IMU_GYRO + IMU_ACCEL pair, ahrs.RawIMU), and once per control period without one
// (TickSchedule: the tick that finds the sensor timed out and commands the fail-safe) on the
// node's clock, which the link chooses: on the SLCAN line it moves one period per tick (the PIL's
// lock-step, so only samples tick), on bxCAN it runs free on SysTick. With FSMC_SEMIHOSTING it
// prints FSMC-READY at start and, when the host closes the SLCAN channel, FSMC-STATS with the
// SysTick cycles of each tick and of the bare control law, the stack's high-water mark, the
// estimator's state (-imu images: est_aligned, est_faults) and what the protocol adds, then exits
// through semihosting.
//
// Beside the link, every image has a ground station's line: MAVLink 2 on USART2 (telemetry.hpp:
// PA2/PA3, board::kTelemetryBaud, a telemetry radio's 57600 by default), node::GcsEndpoint on the
// flight node (docs/mavlink.md): its poll() after the node's (the ground station's parameter
// writes, commands and targets fly from the next tick), its sendDue() after the measured tick (and,
// without a tick, once a period of the node's clock where that clock runs on), never inside the
// measured window. The line never blocks: the TXE interrupt (and, in QEMU, whose USART raises
// none, the superloop with interrupts masked) drains its transmit ring.
//
// The independent watchdog runs from the start of the loop (board_config.hpp: 50 ms) and is
// reloaded only from the top of the superloop, at most once per millisecond of SysTick time: a
// tick or a receive that hangs stops the reloads and the IWDG resets the board. (QEMU does not
// model the IWDG: there the writes are only logged, see tests/board/watchdog_kicks.sh.)
//
// The link receives by interrupt into its driver's ring. With nothing to do the superloop sleeps in
// WFI until a byte or a frame comes or SysTick wraps (every 2^18 cycles: board::kSysTickReload), so a silent
// host still sees the watchdog reloaded, and QEMU is not kept busy by a polled status register.
// The interrupts are masked except while the loop kicks the watchdog and polls: never inside the
// measured tick.
#include "board_config.hpp"
#include "board_support.hpp"
#include "semihosting.hpp"
#include FSMC_BOARD_TRAITS    // boards/<FSMC_BOARD>.hpp: its drivers (hal::drivers), clock plan, QEMU machine
#include FSMC_BOARD_PROTOCOL  // protocols/<protocol>.hpp
#include FSMC_BOARD_LINK      // links/<link>.hpp: SLCAN on USART1, or the bxCAN controllers
#include "telemetry.hpp"      // the MAVLink telemetry line on USART2, every image

#include "fsmc/control/controller_config.hpp"
#include "fsmc/math/q16.hpp"
#include "fsmc/node/estimated_attitude.hpp"
#include "fsmc/node/fc_config.hpp"
#include "fsmc/node/fc_node_concept.hpp"
#include "fsmc/node/gcs_endpoint.hpp"

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <new>

#if FSMC_FW_Q16
using Scalar = fsmc::fixed::Q16;
#define FSMC_FW_NAME "q16"
#else
using Scalar = float;
#define FSMC_FW_NAME "float"
#endif

/// The QEMU machine of this board, as text in the image (linker: KEEP(.fsmc_board)): fsmc-pil
/// reads it to start the right machine.
[[gnu::used, gnu::section(".fsmc_board")]] extern const char kFsmcBoardTag[] =
    "FSMC-QEMU-MACHINE=" FSMC_BOARD_QEMU_MACHINE;
/// What the image flies on (config.json's `sensors`: "state" or "imu", board_config.hpp), as text
/// in the image: fsmc-pil refuses a configuration whose sensor source is not the image's.
[[gnu::used, gnu::section(".fsmc_board")]] extern const char kFsmcSensorsTag[] = "FSMC-SENSORS=" FSMC_FW_SENSORS_NAME;

namespace {

using namespace fsmc;
using namespace fsmc::board;
namespace st = fsmc::hal::drivers;  // the board header's HAL
/// The law the compiled-in configuration names (its `controller.kind`): one type per image.
using Controller = control::ControllerOf<Scalar, protocol::kFcConfig.controller.kind>;
/// The flight node the protocol composes.
using FlightNode = protocol::FcNode<Controller>;
static_assert(node::FlightControllerNode<FlightNode>);
/// The link's interfaces: as many as the protocol flies on (DroneCAN's redundant transport: two)
/// and the link has (an SLCAN line is one).
using BoardLink = link::Link<std::min(protocol::kMaxInterfaces, link::kMaxInterfaces)>;
/// The ground station's MAVLink endpoint over the telemetry line, on the flight node.
using Gcs = node::GcsEndpoint<FlightNode>;

/// SYS_STATUS.load: the measured tick's share of the control period [permille, at most 1000].
/// 32-bit: a tick is shorter than one SysTick period (2^18 counts), so cycles x 1000 < 2^28.
constexpr std::uint16_t loadPermille(std::uint32_t tickCycles, std::uint32_t periodCycles) noexcept {
    if (periodCycles == 0) return 1000u;
    const std::uint32_t p = tickCycles * 1000u / periodCycles;
    return static_cast<std::uint16_t>(p > 1000u ? 1000u : p);
}
static_assert(loadPermille(16'800, 168'000) == 100 && loadPermille(200'000, 168'000) == 1000);

/// SysTick from the superloop on: the same down counter as before, wrapping every
/// board::kSysTickReload + 1 cycles with an interrupt (the idle loop's wake-up).
using LoopCycles = st::SysTickCycles<board::kSysTickReload>;

/// What SysTick's handler acts on, set in appMain before its interrupt is enabled.
LoopCycles* gLoopCycles = nullptr;

}  // namespace

/// SysTick: one period has passed (and a WFI ends).
extern "C" void SysTick_Handler() noexcept {
    if (gLoopCycles != nullptr) gLoopCycles->onWrap();
}

/// The firmware's entry, called by Reset_Handler (firmware/board/startup.cpp).
extern "C" int appMain() {
    paintStack();
    const st::ClockResult clocks = st::configureClocks(st::rcc(), st::flash(), 8'000'000u, 100000u,
                                                       board::target::kClockPlan);
    st::startSysTickFreeRunning(st::sysTick());
    // SysTick from the superloop on (started below, after the law's timing) and the node's clock
    // on it, as the link chooses (SLCAN: one period per tick; bxCAN: free-running).
    static LoopCycles loopCycles(st::sysTick());
    static link::NodeClock<LoopCycles> clock(loopCycles, clocks.sysclkHz);
    // The link's peripherals; their NVIC lines are enabled after the law's timing below. A link
    // that did not come up (a bxCAN controller that saw no bus) leaves the node without frames:
    // no sample, so it stays in its sensor-timeout fail-safe (zero moments).
    static BoardLink boardLink;
    (void)boardLink.start(clocks, clock, protocol::kFilters);
    // The ground station's line (USART2, board::kTelemetryBaud), beside the CAN link; its NVIC
    // line with the link's below. One that did not come up leaves the endpoint's packets counted
    // as dropped; the flight does not depend on it.
    static telemetry::TelemetryLine telemetryLine;
    (void)telemetryLine.start(clocks);

    const node::FcConfig& fcConfig = protocol::kFcConfig;
    static Controller ctl = control::makeController<Controller>(fcConfig.controller);

    // The bare control law, timed on a fixed state before the run (the same for both images).
    CycleStats law;
    {
        static Controller probe = control::makeController<Controller>(fcConfig.controller);
        for (int k = 0; k < 200; ++k) {
            const math::Vec3<Scalar> euler = control::toVec3<Scalar>({0.001 * k, 0.002 * k, 0.003 * k});
            const math::Vec3<Scalar> omega = control::toVec3<Scalar>({0.1, -0.2, 0.3});
            const std::uint32_t t0 = st::sysTickNow(st::sysTick());
            const auto& o = probe.update(euler, omega);
            const std::uint32_t t1 = st::sysTickNow(st::sysTick());
            asm volatile("" ::"r"(&o) : "memory");
            law.add(st::elapsedTicks(t0, t1));
        }
    }

    // The flight node's storage. DroneCAN's node probe builds its own node here first (FSMC-STATS'
    // probe_* figures), then the flight's node takes its place: one node's RAM, not two.
    alignas(FlightNode) static std::byte fcStorage[sizeof(FlightNode)];
#if FSMC_SEMIHOSTING
    // What the protocol measures before the flight (DroneCAN: its node probe, after which the
    // stack is painted again: the flight's high-water mark is its own).
    protocol::Stats protocolStats;
    if (protocolStats.probe<Controller>(fcStorage)) paintStack();
#endif

    // The superloop's SysTick (periodic, counting cycles), before the node reads its clock.
    gLoopCycles = &loopCycles;
    loopCycles.start();
    const node::FcNodeConfig nodeConfig = node::fcNodeConfig(fcConfig);
    FlightNode& fc = *::new (static_cast<void*>(fcStorage))
        FlightNode(protocol::makeNode(nodeConfig, boardLink.buses(), clock, ctl));  // built in place
    // The ground station's endpoint on the node and the telemetry line, on the node's clock: its
    // messages at their rates of that clock, within the line's bytes per second.
    static Gcs gcs(telemetry::kGcsConfig, fc, telemetryLine.link(), clock);

#if FSMC_SEMIHOSTING
    fsmc::board::semihost::write0("FSMC-READY " FSMC_FW_NAME FSMC_FW_PROTOCOL_WORDS FSMC_FW_LINK_WORDS
                                  FSMC_FW_SENSORS_WORDS "\n");
#endif
    CycleStats tick;
    // The superloop sleeps in WFI when there is nothing to do. Two interrupts end the sleep: a
    // byte or frame on the link (its handler moves it into the ring) and SysTick's wrap every
    // kSysTickReload + 1 cycles (so the watchdog is still reloaded while the host is silent).
    // PRIMASK is set except around the kick and poll(): the interrupts are taken there, never
    // inside the measured tick, whose counts stay its instructions alone.
    boardLink.enableInterrupts();
    telemetryLine.enableInterrupts();
    static st::Iwdg watchdog(st::iwdg());
    (void)watchdog.start(board::kWatchdogMs);  // false: still running, with the reset values (512 ms)
    const std::uint32_t kickCycles = clocks.sysclkHz / 1000u;
    std::uint32_t lastKick = loopCycles.now();
    const std::uint64_t periodUs = nodeConfig.periodNs / 1000u;
    // The control period in SysTick counts (the core clock as configured), for SYS_STATUS.load.
    const auto periodCycles = static_cast<std::uint32_t>(clocks.sysclkHz / 1'000'000u * periodUs);
    std::uint64_t lastGcsUs = clock.nowMicros();  // the node's time of the last gcs.sendDue()
    TickSchedule schedule;
    schedule.ticked(clock.scheduleMicros());
    st::maskInterrupts();
    while (!boardLink.closed()) {
        st::unmaskInterrupts();
        const std::uint32_t now = loopCycles.now();
        if (now - lastKick >= kickCycles) {
            watchdog.kick();
            lastKick = now;
        }
        boardLink.service();
        const std::uint32_t samples = fc.poll();  // a complete sensor sample (and the protocol's services)
        gcs.poll();  // the ground station's requests (parameters, commands, a target): before the tick flies them
        st::maskInterrupts();
        if (!schedule.due(samples, clock.scheduleMicros(), periodUs)) {
            // Without a tick the ground station's messages go on where the node's clock does (a
            // silent bus: DroneCAN's SilenceClock, bxCAN's free-running one), once a period.
            if (clock.nowMicros() - lastGcsUs >= periodUs) {
                gcs.sendDue();
                lastGcsUs = clock.nowMicros();
            }
            telemetryLine.service();  // the telemetry ring into USART2 where TXE raises no interrupt (QEMU)
            // Nothing to do: sleep. With PRIMASK set the check and the WFI are one step: a byte
            // or frame that comes in between ends the WFI at once; its interrupt is taken at the unmask.
            if (boardLink.idle() && telemetryLine.idle()) st::waitForInterrupt();
            continue;
        }
        const std::uint32_t t0 = st::sysTickNow(st::sysTick());
        protocol::beforeMeasuredTick();
        fc.tick();
        const std::uint32_t t1 = st::sysTickNow(st::sysTick());
        const std::uint32_t tickCycles = st::elapsedTicks(t0, t1, LoopCycles::kReload);
        tick.add(tickCycles);
        clock.ticked(periodUs);  // SLCAN: one control period per tick
        schedule.ticked(clock.scheduleMicros());
        // After the measured tick, never inside it: the ground station's messages that are due.
        gcs.noteLoad(loadPermille(tickCycles, periodCycles));
        gcs.sendDue();
        lastGcsUs = clock.nowMicros();
        telemetryLine.service();
    }
    st::unmaskInterrupts();

#if FSMC_SEMIHOSTING
    char line[protocol::kStatsLineBytes + telemetry::kStatsLineBytes];
    char* p = appendText(line, "FSMC-STATS image=" FSMC_FW_NAME " ticks=");
    p = appendUint(p, tick.n);
    p = appendText(p, " tick_cycles_min=");
    p = appendUint(p, tick.n ? tick.min : 0);
    p = appendText(p, " tick_cycles_max=");
    p = appendUint(p, tick.max);
    p = appendText(p, " tick_cycles_mean=");
    p = appendUint(p, tick.n ? tick.sum / tick.n : 0);
    p = appendText(p, " law_cycles_min=");
    p = appendUint(p, law.min);
    p = appendText(p, " law_cycles_max=");
    p = appendUint(p, law.max);
    p = appendText(p, " law_cycles_mean=");
    p = appendUint(p, law.n ? law.sum / law.n : 0);
    p = appendText(p, " stack_bytes=");
    p = appendUint(p, stackHighWater());
    p = appendText(p, " sysclk_hz=");
    p = appendUint(p, clocks.sysclkHz);
    p = appendText(p, " overflows=");
    p = appendUint(p, fc.loop().status().arithmeticOverflows);
#if FSMC_FW_SENSORS_IMU
    // The estimator as the flight ends (sensors imu): aligned, and its estimation::kEst* bits.
    const node::EstimateReport est = fc.estimate();
    p = appendText(p, " sensors=imu est_aligned=");
    p = appendUint(p, est.aligned ? 1u : 0u);
    p = appendText(p, " est_faults=");
    p = appendUint(p, est.faults);
#endif
    p = protocolStats.append(p, fc);
    p = telemetry::appendStats(p, telemetryLine, gcs);
    p = appendText(p, "\n");
    *p = '\0';
    fsmc::board::semihost::write0(line);
    fsmc::board::semihost::exit(0);
#endif
    for (;;) {
    }
}
