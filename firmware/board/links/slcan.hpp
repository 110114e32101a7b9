// The SLCAN link (the images fsmc-fw-<numeric> and fsmc-fw-dronecan-<numeric>): the node's frames
// as SLCAN (Lawicel) text on USART1 at 115200 baud, the link of the processor-in-the-loop run in
// QEMU (which models the USART and not the bxCAN) and of a USB-serial SLCAN adapter on the bench.
// What main.cpp needs of a link, and all it may know of one (links/bxcan.hpp is the other):
// `kInterfaces`, `Link` (start, buses, enableInterrupts, idle, closed) and its interrupt handlers.
// CMake picks links/<link>.hpp for each image (FSMC_BOARD_LINK), as it picks the protocol.
#pragma once

#include "../board_support.hpp"
#include FSMC_BOARD_TRAITS  // boards/<FSMC_BOARD>.hpp: the drivers (hal::drivers)

#include "fsmc/can/slcan.hpp"
#include "fsmc/hal/can.hpp"
#include "fsmc/hal/clock.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <type_traits>

namespace fsmc::board::link {
namespace {  // NOLINT(cert-dcl59-cpp,google-build-namespaces): one translation unit (main.cpp)

namespace st = fsmc::hal::drivers;

/// FSMC-READY's words for the link: none (SLCAN is the images' default).
#define FSMC_FW_LINK_WORDS ""

/// One interface: the line.
inline constexpr std::size_t kMaxInterfaces = 1;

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

/// The line on USART1 and its interrupt.
st::Usart* gUsart = nullptr;

/// The node's clock on this link: one period per tick (lock-step on the sensor, as the PIL runs).
template <class Cycles>
class LockstepClock final : public TickClock {
public:
    LockstepClock(const Cycles& /*cycles*/, std::uint32_t /*sysclkHz*/) noexcept {}
};
/// A protocol whose node must run without sensor traffic (protocol::kClockRunsWhileSilent:
/// DroneCAN's) gets the lock-step clock that follows the cycle counter in a silence (SilenceClock);
/// the others the bare lock-step one.
template <class Cycles>
using NodeClock = std::conditional_t<protocol::kClockRunsWhileSilent, SilenceClock<Cycles>, LockstepClock<Cycles>>;

template <std::size_t Interfaces>
class Link {
    static_assert(Interfaces == 1, "an SLCAN line is one interface");

public:
    static constexpr std::size_t kInterfaces = 1;

    /// USART1 at 115200 baud from PCLK2, receive interrupt on (its NVIC line: enableInterrupts()),
    /// after its clock gates (GPIOA, USART1) and PA9 (TX) / PA10 (RX) on AF7: a USB-serial adapter
    /// on a real board needs them; QEMU models neither RCC nor GPIO (the writes are ignored).
    /// `filters` is the node's receive list: the line carries every frame, the node sorts them.
    bool start(const st::ClockResult& clocks, const hal::Clock& /*clock*/,
               std::span<const hal::IdFilter> /*filters*/) noexcept {
        st::enableClock(st::rcc(), st::Peripheral::GpioA);
        st::enableClock(st::rcc(), st::Peripheral::Usart1);
        st::configureUsart1PinsPA9PA10(st::gpioA());
        usart_.emplace(st::usart1(), clocks.pclk2Hz, 115200u);
        usart_->init(true);
        gUsart = &*usart_;
        bus_.emplace(*usart_);
        return true;
    }
    [[nodiscard]] std::array<hal::CanBus*, 1> buses() noexcept { return {&*bus_}; }
    void enableInterrupts() noexcept { st::enableIrq(st::nvic(), st::irqn::kUsart1, 15u); }
    /// Nothing waiting: the superloop may sleep (checked with interrupts masked).
    [[nodiscard]] bool idle() const noexcept { return usart_->rxPending() == 0; }
    /// Each turn of the superloop: nothing (a frame is written to the line when it is sent).
    static void service() noexcept {}
    /// The host closed the channel after opening it (fsmc-pil's end of the run).
    [[nodiscard]] bool closed() const noexcept { return bus_->closedAfterOpen(); }

private:
    std::optional<st::Usart> usart_;
    std::optional<SlcanUsartBus> bus_;
};

}  // namespace
}  // namespace fsmc::board::link

/// USART1 (RXNE): every waiting byte into the driver's ring; the superloop reads the ring.
extern "C" void USART1_IRQHandler() noexcept {
    if (fsmc::board::link::gUsart != nullptr) (void)fsmc::board::link::gUsart->onRxInterrupt();
}
