// The flight-controller firmware of the STM32 boards: the fuzzy sliding-mode attitude loop as a CAN
// node, its frames carried over USART1 in SLCAN (Lawicel) framing — the link of the
// processor-in-the-loop run in QEMU and of a USB-serial SLCAN adapter on the bench. The preset
// chooses the board (FSMC_BOARD: firmware/board/boards/<board>.hpp, its clock plan and QEMU
// machine; STM32F405 Cortex-M4F, STM32F205 Cortex-M3), CMake the protocol of each image
// (FSMC_BOARD_PROTOCOL: firmware/board/protocols/<protocol>.hpp, its configuration and its node,
// node::FcNode for the fsmc protocol, node::DronecanFcNode for DroneCAN); this file is the same
// for all and names neither a board, nor its drivers (the board header includes them:
// hal::drivers), nor a protocol.
//
// Each protocol's image is built twice: FSMC_FW_Q16=0 (float: on the FPU, or soft-float on the
// M3) and FSMC_FW_Q16=1 (Q16.16). It runs lock-step: one control tick per complete sensor sample
// (the fsmc protocol's ATTITUDE + RATES pair, DroneCAN's ahrs.Solution). With FSMC_SEMIHOSTING it
// prints FSMC-READY at start and, when the host closes the SLCAN channel, FSMC-STATS with the
// SysTick cycles of each tick and of the bare control law, the stack's high-water mark and what
// the protocol adds, then exits through semihosting.
//
// The independent watchdog runs from the start of the loop (board_config.hpp: 50 ms) and is
// reloaded only from the top of the superloop, at most once per millisecond of SysTick time: a
// tick or a receive that hangs stops the reloads and the IWDG resets the board. (QEMU does not
// model the IWDG: there the writes are only logged, see tests/board/watchdog_kicks.sh.)
//
// USART1 receives by interrupt into the driver's ring. With nothing to do the superloop sleeps in
// WFI until a byte comes or SysTick wraps (every 2^18 cycles: board::kSysTickReload), so a silent
// host still sees the watchdog reloaded, and QEMU is not kept busy by a polled status register.
// The interrupts are masked except while the loop kicks the watchdog and polls: never inside the
// measured tick.
#include "board_config.hpp"
#include "board_support.hpp"
#include "semihosting.hpp"
#include FSMC_BOARD_TRAITS    // boards/<FSMC_BOARD>.hpp: its drivers (hal::drivers), clock plan, QEMU machine
#include FSMC_BOARD_PROTOCOL  // protocols/<protocol>.hpp

#include "fsmc/can/slcan.hpp"
#include "fsmc/control/controller_config.hpp"
#include "fsmc/math/q16.hpp"
#include "fsmc/node/fc_config.hpp"
#include "fsmc/node/fc_node_concept.hpp"

#include <array>
#include <cstddef>
#include <cstdint>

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

namespace {

using namespace fsmc;
using namespace fsmc::board;
namespace st = fsmc::hal::drivers;  // the board header's HAL
/// The law the compiled-in configuration names (its `controller.kind`): one type per image.
using Controller = control::ControllerOf<Scalar, protocol::kFcConfig.controller.kind>;
/// The flight node the protocol composes.
using FlightNode = protocol::FcNode<Controller>;
static_assert(node::FlightControllerNode<FlightNode>);

/// A CanBus over SLCAN text on a USART: frames `tIIILDD..\r`, and the few commands a host
/// (slcand, python-can, fsmc-pil) sends: V (version), O (open), C (close), S (bit rate), F, and
/// fsmc's Y1 / Y0: the host's frames as compact binary records from then on, or text again
/// (can/slcan.hpp; fsmc-pil asks for them, the replies and this image's frames stay text).
class SlcanUsartBus final : public hal::CanBus {
public:
    explicit SlcanUsartBus(st::Usart& u) noexcept : u_(u) {}

    hal::IoResult send(const hal::CanFrame& f) noexcept override {
        if (!open_) return hal::IoResult::WouldBlock;  // nobody listening yet
        char line[32];
        const std::size_t n = can::formatSlcanFrame(f, line, sizeof line);
        if (n == 0) {
            ++counters_.txErrors;
            return hal::IoResult::Error;
        }
        u_.writeBlocking(reinterpret_cast<const std::uint8_t*>(line), n);
        ++counters_.txFrames;
        return hal::IoResult::Done;
    }

    hal::IoResult receive(hal::CanFrame& f) noexcept override {
        std::uint8_t b = 0;
        while (u_.readByte(b)) {
            switch (parser_.feed(static_cast<char>(b))) {
                case can::SlcanParser::Event::Frame:
                    if (!open_) break;
                    f = parser_.frame();
                    ++counters_.rxFrames;
                    return hal::IoResult::Done;
                case can::SlcanParser::Event::Command:
                    command(parser_.command());
                    break;
                case can::SlcanParser::Event::Error:
                    ++counters_.rxErrors;
                    reply("\a");
                    break;
                default:
                    break;
            }
        }
        return hal::IoResult::WouldBlock;
    }

    [[nodiscard]] const hal::BusCounters& counters() const noexcept override { return counters_; }
    [[nodiscard]] bool closedAfterOpen() const noexcept { return closed_; }

private:
    void reply(const char* s) noexcept {
        std::size_t n = 0;
        while (s[n] != '\0') ++n;
        u_.writeBlocking(reinterpret_cast<const std::uint8_t*>(s), n);
    }
    void command(char c) noexcept {
        switch (c) {
            case 'V': reply("V1013\r"); break;
            case 'N': reply("NFSMC\r"); break;
            case 'O': open_ = true; reply("\r"); break;
            case 'C':
                if (open_) closed_ = true;
                open_ = false;
                reply("\r");
                break;
            case 'F': reply("F00\r"); break;
            case 'Y': {
                const char* a = parser_.commandArgs();
                if (parser_.commandArgsLength() != 1 || (a[0] != '0' && a[0] != '1')) {
                    reply("\a");
                    break;
                }
                parser_.setCompact(a[0] == '1');
                reply(a[0] == '1' ? "Y1\r" : "Y0\r");
                break;
            }
            default: reply("\r"); break;  // S (bit rate), Z (time stamps), M/m: accepted, no effect
        }
    }

    st::Usart& u_;
    can::SlcanParser parser_{};
    hal::BusCounters counters_{};
    bool open_ = false;
    bool closed_ = false;
};

/// SysTick from the superloop on: the same down counter as before, wrapping every
/// board::kSysTickReload + 1 cycles with an interrupt (the idle loop's wake-up).
using LoopCycles = st::SysTickCycles<board::kSysTickReload>;

/// What the two interrupt handlers act on, set in appMain before their interrupts are enabled.
st::Usart* gUsart = nullptr;
LoopCycles* gLoopCycles = nullptr;

}  // namespace

/// USART1 (RXNE): every waiting byte into the driver's ring; the superloop reads the ring.
extern "C" void USART1_IRQHandler() noexcept {
    if (gUsart != nullptr) (void)gUsart->onRxInterrupt();
}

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
    static st::Usart usart(st::usart1(), clocks.pclk2Hz, 115200u);
    usart.init(true);  // RXNEIE; its NVIC line is enabled after the law's timing below
    gUsart = &usart;
    static SlcanUsartBus bus(usart);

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

#if FSMC_SEMIHOSTING
    // What the protocol measures before the flight (DroneCAN: its node probe, after which the
    // stack is painted again: the flight's high-water mark is its own).
    protocol::Stats protocolStats;
    if (protocolStats.probe<Controller>()) paintStack();
#endif

    static TickClock clock;
    const node::FcNodeConfig nodeConfig = node::fcNodeConfig(fcConfig);
    static FlightNode fc = protocol::makeNode(nodeConfig, bus, clock, ctl);

#if FSMC_SEMIHOSTING
    fsmc::board::semihost::write0("FSMC-READY " FSMC_FW_NAME FSMC_FW_PROTOCOL_WORDS "\n");
#endif
    CycleStats tick;
    // The superloop sleeps in WFI when there is nothing to do. Two interrupts end the sleep: a
    // byte on USART1 (the handler moves it into the ring) and SysTick's wrap every
    // kSysTickReload + 1 cycles (so the watchdog is still reloaded while the host is silent).
    // PRIMASK is set except around the kick and poll(): the interrupts are taken there, never
    // inside the measured tick, whose counts stay its instructions alone.
    static LoopCycles loopCycles(st::sysTick());
    gLoopCycles = &loopCycles;
    loopCycles.start();
    st::enableIrq(st::nvic(), st::irqn::kUsart1, 15u);
    static st::Iwdg watchdog(st::iwdg());
    (void)watchdog.start(board::kWatchdogMs);  // false: still running, with the reset values (512 ms)
    const std::uint32_t kickCycles = clocks.sysclkHz / 1000u;
    std::uint32_t lastKick = loopCycles.now();
    st::maskInterrupts();
    while (!bus.closedAfterOpen()) {
        st::unmaskInterrupts();
        const std::uint32_t now = loopCycles.now();
        if (now - lastKick >= kickCycles) {
            watchdog.kick();
            lastKick = now;
        }
        const std::uint32_t samples = fc.poll();  // a complete sensor sample (and the protocol's services)
        st::maskInterrupts();
        if (samples == 0) {
            // Nothing to do: sleep. With PRIMASK set the check and the WFI are one step: a byte
            // that comes in between ends the WFI at once; its interrupt is taken at the unmask.
            if (usart.rxPending() == 0) st::waitForInterrupt();
            continue;
        }
        const std::uint32_t t0 = st::sysTickNow(st::sysTick());
        protocol::beforeMeasuredTick();
        fc.tick();
        const std::uint32_t t1 = st::sysTickNow(st::sysTick());
        tick.add(st::elapsedTicks(t0, t1, LoopCycles::kReload));
        clock.advance(nodeConfig.periodNs / 1000u);  // one control period per tick
    }
    st::unmaskInterrupts();

#if FSMC_SEMIHOSTING
    char line[protocol::kStatsLineBytes];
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
    p = protocolStats.append(p, fc);
    p = appendText(p, "\n");
    *p = '\0';
    fsmc::board::semihost::write0(line);
    fsmc::board::semihost::exit(0);
#endif
    for (;;) {
    }
}
