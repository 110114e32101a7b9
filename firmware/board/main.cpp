// The flight-controller firmware of the STM32 boards: the fuzzy sliding-mode attitude loop as a CAN
// node (fsmc::node::FcNode), its frames carried over USART1 in SLCAN (Lawicel) framing — the link
// of the processor-in-the-loop run in QEMU and of a USB-serial SLCAN adapter on the bench. The
// preset chooses the board (FSMC_BOARD: firmware/board/boards/<board>.hpp, its clock plan and
// QEMU machine; STM32F405 Cortex-M4F, STM32F205 Cortex-M3); this file is the same for all.
//
// The image is built twice: FSMC_FW_Q16=0 (float: on the FPU, or soft-float on the M3) and
// FSMC_FW_Q16=1 (Q16.16). It
// runs lock-step: one control tick per complete sensor sample (ATTITUDE + RATES). With
// FSMC_FW_DRONECAN=1 (fsmc-fw-dronecan-float, fsmc-fw-dronecan-q16) it is the DroneCAN node
// instead (node::DronecanFcNode, extended frames on the same SLCAN line, 500 Hz), one tick per
// ahrs.Solution. With
// FSMC_SEMIHOSTING it prints FSMC-READY at start and, when the host closes the SLCAN channel,
// FSMC-STATS with the SysTick cycles of each tick and of the bare control law, and the stack's
// high-water mark, then exits through semihosting.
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
#include "semihosting.hpp"
#include FSMC_BOARD_TRAITS  // boards/<FSMC_BOARD>.hpp

#include "fsmc/can/slcan.hpp"
#include "fsmc/control/controller_config.hpp"
#include "fsmc/hal/stm32f4/clock.hpp"
#include "fsmc/hal/stm32f4/board.hpp"
#include "fsmc/hal/stm32f4/cortex_m.hpp"
#include "fsmc/hal/stm32f4/iwdg.hpp"
#include "fsmc/hal/stm32f4/nvic.hpp"
#include "fsmc/hal/stm32f4/systick.hpp"
#include "fsmc/hal/stm32f4/usart.hpp"
#include "fsmc/math/q16.hpp"
#include "fsmc/node/fc_config.hpp"
#if FSMC_FW_DRONECAN
#include "fsmc/control/mixer.hpp"
#include "fsmc/dronecan/transport.hpp"
#include "fsmc/node/dronecan_fc_node.hpp"
#else
#include "fsmc/node/fc_node.hpp"
#endif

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
// FSMC_FW_DRONECAN=1: the DroneCAN (UAVCAN v0) flight-controller node (node::DronecanFcNode) on
// the same SLCAN line, extended frames ('T' records), at 500 Hz (board::kDronecanFcConfig).
#ifndef FSMC_FW_DRONECAN
#define FSMC_FW_DRONECAN 0
#endif
#if FSMC_FW_DRONECAN
#define FSMC_FW_PROTOCOL "dronecan"
#else
#define FSMC_FW_PROTOCOL "fsmc"
#endif

extern "C" std::uint32_t _sstack, _estack;

/// The QEMU machine of this board, as text in the image (linker: KEEP(.fsmc_board)): fsmc-pil
/// reads it to start the right machine.
[[gnu::used, gnu::section(".fsmc_board")]] extern const char kFsmcBoardTag[] =
    "FSMC-QEMU-MACHINE=" FSMC_BOARD_QEMU_MACHINE;

namespace {

using namespace fsmc;
namespace st = fsmc::hal::stm32f4;
/// The law the compiled-in configuration names (its `controller.kind`): one type per image.
using Controller = control::ControllerOf<Scalar, board::kFcConfig.controller.kind>;

/// The loop's clock: one control period per tick (the board runs lock-step on the sensor).
class TickClock final : public hal::Clock {
public:
    [[nodiscard]] std::uint64_t nowMicros() const noexcept override { return now_; }
    void advance(std::uint64_t us) noexcept { now_ += us; }

private:
    std::uint64_t now_ = 0;
};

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

#if FSMC_FW_DRONECAN
/// The node's unique ID for GetNodeInfo: the STM32F4's 96-bit device UID (RM0090 39.1, at
/// 0x1FFF7A10), 12 bytes, padded with zeros to DroneCAN's 16. Only with FSMC_BOARD_UID=1 (CMake
/// option FSMC_BOARD_UID): QEMU's netduinoplus2 maps nothing there, the read is a bus fault and
/// the core locks up, so the images for QEMU report zeros.
node::NodeIdentity boardIdentity() noexcept {
    node::NodeIdentity id;
#if FSMC_BOARD_UID
    const volatile std::uint8_t* uid = reinterpret_cast<const volatile std::uint8_t*>(0x1FFF7A10u);
    for (std::size_t i = 0; i < 12; ++i) id.uniqueId[i] = uid[i];
#endif
    return id;
}
#endif

#if FSMC_FW_DRONECAN && FSMC_SEMIHOSTING
/// The node probe's bus: frames push()ed are received in order; what the node sends is counted
/// and dropped (the link's cost is not the node's).
class RamBus final : public hal::CanBus {
public:
    bool push(const hal::CanFrame& f) noexcept {
        if (n_ == q_.size()) return false;
        q_[(head_ + n_++) % q_.size()] = f;
        return true;
    }
    hal::IoResult send(const hal::CanFrame&) noexcept override {
        ++counters_.txFrames;
        return hal::IoResult::Done;
    }
    hal::IoResult receive(hal::CanFrame& f) noexcept override {
        if (n_ == 0) return hal::IoResult::WouldBlock;
        f = q_[head_];
        head_ = (head_ + 1) % q_.size();
        --n_;
        ++counters_.rxFrames;
        return hal::IoResult::Done;
    }
    [[nodiscard]] const hal::BusCounters& counters() const noexcept override { return counters_; }

private:
    std::array<hal::CanFrame, 8> q_{};
    std::size_t head_ = 0, n_ = 0;
    hal::BusCounters counters_{};
};
#endif

#if FSMC_SEMIHOSTING  // the FSMC-STATS line's helpers (a flight build has no console)
/// Decimal text of an unsigned value into `out` (no printf on the board).
char* appendUint(char* out, std::uint64_t v) noexcept {
    char tmp[24];
    int n = 0;
    do {
        tmp[n++] = static_cast<char>('0' + v % 10);
        v /= 10;
    } while (v != 0);
    while (n > 0) *out++ = tmp[--n];
    return out;
}
char* appendText(char* out, const char* s) noexcept {
    while (*s != '\0') *out++ = *s++;
    return out;
}
#endif

struct CycleStats {
    std::uint64_t n = 0, sum = 0;
    std::uint32_t min = 0xFFFFFFFFu, max = 0;
    void add(std::uint32_t c) noexcept {
        ++n;
        sum += c;
        if (c < min) min = c;
        if (c > max) max = c;
    }
};

constexpr std::uint32_t kStackPaint = 0xA5A5A5A5u;

/// Fill the unused part of the stack with a pattern (from its bottom to just below the caller's
/// frame), so its high-water mark can be read at the end.
[[gnu::noinline]] void paintStack() noexcept {
    std::uint32_t* p = &_sstack;
    std::uint32_t* const limit = reinterpret_cast<std::uint32_t*>(__builtin_frame_address(0)) - 64;
    while (p < limit) *p++ = kStackPaint;
}

#if FSMC_SEMIHOSTING
std::uint32_t stackHighWater() noexcept {
    const std::uint32_t* p = &_sstack;
    while (p < &_estack && *p == kStackPaint) ++p;
    return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(&_estack) - reinterpret_cast<std::uintptr_t>(p));
}
#endif

#if FSMC_FW_DRONECAN && FSMC_SEMIHOSTING
struct NodeProbe {
    CycleStats rx, tick, mix;
    std::uint64_t samples = 0, framesSent = 0;
};

/// The DroneCAN node's own cost, without the SLCAN link (the in-flight tick figure includes the
/// link's text and UART writes, and the receive is spread over the polls that read the UART): a
/// second DronecanFcNode with motors configured (the mixer and esc.RawCommand every tick,
/// ArrayCommand at 100 Hz, NodeStatus once a second) on a RAM bus, 600 ticks (1.2 s) of
/// ahrs.Solution transfers (kProbeSolution, five frames, a new transfer ID each).
///   rx:   poll() for one ahrs.Solution: reassembly with the transfer CRC, the DSDL decode
///         (float16), the quaternion to Euler angles, the sample handed to the loop;
///   tick: tick(): the law, the mixer, the commands encoded and framed, NodeStatus when due;
///   mix:  Mixer::mix() alone, on 200 moment vectors.
/// It runs before the flight; the stack is painted again after it. gnu::cold keeps
/// its own body small; poll(), tick() and mix() stay the out-of-line functions the flight calls.
/// The probe's ahrs.Solution from node 20 (the vehicle's AHRS), framed at compile time (the
/// encoder is the vehicle's, not the FC's: it stays out of the image). 20 deg roll, -10 deg pitch,
/// 5 deg yaw, rates (0.1, -0.2, 0.3) rad/s; five frames.
constexpr std::array<hal::CanFrame, 5> kProbeSolution = [] {
    dronecan::AhrsSolution s{};
    s.orientation_xyzw = {0.1736f, -0.0749f, 0.0580f, 0.9801f};
    s.angular_velocity = {0.1f, -0.2f, 0.3f};
    dronecan::Payload<dronecan::AhrsSolution> p;
    (void)dronecan::encode(s, p);
    dronecan::TxTransfer t{};
    t.dataTypeId = dronecan::AhrsSolution::kDataTypeId;
    t.signature = dronecan::AhrsSolution::kSignature;
    t.source = 20;
    t.payload = p.view();
    std::array<hal::CanFrame, 5> frames{};
    (void)dronecan::encodeTransfer(t, frames);
    return frames;
}();

[[gnu::noinline, gnu::cold]] NodeProbe probeDronecanNode() noexcept {
    NodeProbe r;
    node::FcConfig cfg = board::kDronecanFcConfig;
    cfg.actuators = node::Actuators::Motors;
    // Static, not on the stack: the node is 3.5 KB, and with appMain's frame and the receive path
    // below it the stack would come within 0.5 KB of its 8 KB.
    static RamBus bus;
    static TickClock clock;
    static Controller ctl = control::makeController<Controller>(cfg.controller);
    static node::RangeCheckHooks<control::kKindOf<Controller>> hooks;
    static node::DronecanFcNode<Controller> fc(cfg, bus, clock, ctl, hooks);
    const auto periodUs = static_cast<std::uint32_t>(node::fcNodeConfig(cfg).periodNs / 1000u);
    for (std::uint32_t k = 0; k < 600; ++k) {
        for (hal::CanFrame f : kProbeSolution) {  // the transfer ID in the tail byte, as the vehicle counts
            f.data[f.dlc - 1] = static_cast<std::uint8_t>((f.data[f.dlc - 1] & ~0x1Fu) | (k & 0x1Fu));
            (void)bus.push(f);
        }
        const std::uint32_t t0 = st::sysTickNow(st::sysTick());
        r.samples += fc.poll();
        const std::uint32_t t1 = st::sysTickNow(st::sysTick());
        fc.tick();
        const std::uint32_t t2 = st::sysTickNow(st::sysTick());
        r.rx.add(st::elapsedTicks(t0, t1));
        r.tick.add(st::elapsedTicks(t1, t2));
        clock.advance(periodUs);
    }
    r.framesSent = bus.counters().txFrames;
    control::Mixer<Scalar> mixer = control::makeMixer<Scalar>(cfg.mixer);
    for (int k = 0; k < 200; ++k) {
        const math::Vec3<Scalar> m = control::toVec3<Scalar>({0.001 * k, -0.002 * k, 0.0005 * k});
        const std::uint32_t t0 = st::sysTickNow(st::sysTick());
        const auto& o = mixer.mix(m);
        const std::uint32_t t1 = st::sysTickNow(st::sysTick());
        asm volatile("" ::"r"(&o) : "memory");
        r.mix.add(st::elapsedTicks(t0, t1));
    }
    return r;
}
#endif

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

#if FSMC_FW_DRONECAN
    const node::FcConfig& fcConfig = board::kDronecanFcConfig;
#else
    const node::FcConfig& fcConfig = board::kFcConfig;
#endif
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

#if FSMC_FW_DRONECAN && FSMC_SEMIHOSTING
    const NodeProbe probe = probeDronecanNode();
    const std::uint32_t probeStack = stackHighWater();
    paintStack();  // the flight's high-water mark is its own
#endif

    static TickClock clock;
    const node::FcNodeConfig nodeConfig = node::fcNodeConfig(fcConfig);
#if FSMC_FW_DRONECAN
    // The board has no parameter storage: SAVE and ERASE answer ok = false (docs/dronecan.md).
    static node::RangeCheckHooks<control::kKindOf<Controller>> hooks;
    static const node::NodeIdentity identity = boardIdentity();
    static node::DronecanFcNode<Controller> fc(fcConfig, bus, clock, ctl, hooks, identity);
#else
    static node::FcNode<Controller> fc(nodeConfig, bus, clock, ctl);
#endif

#if FSMC_SEMIHOSTING
#if FSMC_FW_DRONECAN
    fsmc::board::semihost::write0("FSMC-READY " FSMC_FW_NAME " " FSMC_FW_PROTOCOL "\n");
#else
    fsmc::board::semihost::write0("FSMC-READY " FSMC_FW_NAME "\n");
#endif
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
        const std::uint32_t samples = fc.poll();  // FcNode: a sensor pair; DronecanFcNode: an ahrs.Solution
        st::maskInterrupts();
        if (samples == 0) {
            // Nothing to do: sleep. With PRIMASK set the check and the WFI are one step: a byte
            // that comes in between ends the WFI at once; its interrupt is taken at the unmask.
            if (usart.rxPending() == 0) st::waitForInterrupt();
            continue;
        }
        const std::uint32_t t0 = st::sysTickNow(st::sysTick());
#if !FSMC_FW_DRONECAN
        // No instruction: a scheduling barrier. It keeps the call's set-up (this into r0) after
        // the first read, inside the measured window, where GCC put it before the loop slept in
        // WFI: the counts stay comparable with the recorded ones (pil.instructions,
        // docs/dronecan.md). The DroneCAN images' GCC schedule needs none.
        asm volatile("");
#endif
        fc.tick();
        const std::uint32_t t1 = st::sysTickNow(st::sysTick());
        tick.add(st::elapsedTicks(t0, t1, LoopCycles::kReload));
        clock.advance(nodeConfig.periodNs / 1000u);  // one control period per tick
    }
    st::unmaskInterrupts();

#if FSMC_SEMIHOSTING
#if FSMC_FW_DRONECAN
    char line[640];
#else
    char line[320];
#endif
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
#if FSMC_FW_DRONECAN
    p = appendText(p, " protocol=" FSMC_FW_PROTOCOL " samples=");
    p = appendUint(p, fc.counters().samples);
    p = appendText(p, " crc_mismatches=");
    p = appendUint(p, fc.rxCounters().crcMismatch);
    const auto stat = [&](const char* name, const CycleStats& c) noexcept {
        p = appendText(p, name);
        p = appendText(p, "_cycles_mean=");
        p = appendUint(p, c.n ? c.sum / c.n : 0);
        p = appendText(p, " ");
        p = appendText(p, name);
        p = appendText(p, "_cycles_max=");
        p = appendUint(p, c.max);
    };
    p = appendText(p, " probe_samples=");
    p = appendUint(p, probe.samples);
    p = appendText(p, " probe_frames_sent=");
    p = appendUint(p, probe.framesSent);
    p = appendText(p, " ");
    stat("probe_rx", probe.rx);
    p = appendText(p, " ");
    stat("probe_tick", probe.tick);
    p = appendText(p, " ");
    stat("mixer", probe.mix);
    p = appendText(p, " probe_stack_bytes=");
    p = appendUint(p, probeStack);
#endif
    p = appendText(p, "\n");
    *p = '\0';
    fsmc::board::semihost::write0(line);
    fsmc::board::semihost::exit(0);
#endif
    for (;;) {
    }
}
