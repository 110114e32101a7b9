// The bxCAN link (the images fsmc-fw-bxcan-<numeric> and fsmc-fw-bxcan-dronecan-<numeric>): the
// node on a real CAN bus through the STM32's bxCAN controllers and a transceiver, at 1 Mbit/s.
// CAN1 on PB8 (RX) / PB9 (TX); with a protocol of two interfaces (DroneCAN's redundant transport)
// CAN2 on PB12 (RX) / PB13 (TX) as well, AF9 on both boards (README, "On a real board"). The
// filter banks are the node's own receive list (the protocol header's kFilters, the list SocketCAN
// and the virtual bus install), planned at compile time; CAN1 has banks 0-13, CAN2 14-27.
//
// What main.cpp needs of a link (links/slcan.hpp is the other): `kMaxInterfaces`, `Link`
// (start, buses, enableInterrupts, idle, closed) and its interrupt handlers. The same header is
// compiled for the host against the register-level model of the peripheral
// (sim_host/board/: the board's composition flown on the virtual bus), where hal::drivers names
// the model's register blocks instead of the board's addresses.
#pragma once

#include "../board_support.hpp"

#include "fsmc/hal/can.hpp"
#include "fsmc/hal/clock.hpp"
#include "fsmc/hal/stm32f4/bxcan.hpp"
#include "fsmc/hal/stm32f4/bxcan_filters.hpp"
#include "fsmc/hal/stm32f4/bxcan_timing.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>

/// FSMC-READY's words for the link.
#define FSMC_FW_LINK_WORDS " bxcan"

namespace fsmc::board::link {
namespace {  // NOLINT(cert-dcl59-cpp,google-build-namespaces): one translation unit

namespace st = fsmc::hal::drivers;

/// Two controllers: CAN1 and CAN2.
inline constexpr std::size_t kMaxInterfaces = 2;

/// The bit rate on the bus [bit/s] (the DroneCAN specification's and the fsmc protocol's 1 Mbit/s).
inline constexpr std::uint32_t kBitRate = 1'000'000;
/// The bit timing from the board's APB1 clock (its clock plan), checked at compile time: on the
/// F405 (42 MHz) 14 quanta, sample point 85.7 %; on the F205 (30 MHz) 15 quanta, 86.7 % (the
/// nearest to the DroneCAN specification's 87.5 % the clocks allow; bxcan_timing.hpp).
inline constexpr hal::stm32f4::BxCanBitTiming kTiming = hal::stm32f4::bitTimingFor(target::kClockPlan, kBitRate);
static_assert(kTiming.valid() && kTiming.bitRate(target::kClockPlan.pclk1Hz) == kBitRate &&
                  target::kClockPlan.pclk1Hz % (kTiming.prescaler * kTiming.quantaPerBit()) == 0,
              "the board's APB1 clock gives 1 Mbit/s exactly");
/// The protocol's receive list fits each controller's filter banks (CAN1 0-13, CAN2 14-27).
static_assert(hal::stm32f4::bxcanFiltersValid(protocol::kFilters) &&
                  hal::stm32f4::bxcanBanksFor(protocol::kFilters) <= hal::stm32f4::bxcanCan1Banks() &&
                  hal::stm32f4::bxcanBanksFor(protocol::kFilters) <= hal::stm32f4::bxcanCan2Banks(),
              "the node's receive filters do not fit the bxCAN filter banks");

/// The controllers, for the interrupt handlers (set in Link::start, before the interrupts).
hal::stm32f4::BxCan* gCan[kMaxInterfaces] = {};  // NOLINT(cppcoreguidelines-avoid-c-arrays)

/// The node's clock on this link: free-running, from the superloop's cycle counter.
template <class Cycles>
class NodeClock final : public CycleClock<Cycles> {
public:
    using CycleClock<Cycles>::CycleClock;
};

template <std::size_t Interfaces>
class Link {
    static_assert(Interfaces >= 1 && Interfaces <= kMaxInterfaces, "CAN1, or CAN1 and CAN2");

public:
    static constexpr std::size_t kInterfaces = Interfaces;

    /// Clock gates, pins, bit timing and filters, then each controller onto the bus (it waits for
    /// 11 recessive bits, bounded). false: a controller did not start (no transceiver, the bus
    /// held dominant) or the APB1 clock is not the plan's (the clock fell back to the HSI: a
    /// wrong bit rate would only disturb the bus); the node then runs without a bus.
    bool start(const st::ClockResult& clocks, const hal::Clock& clock, std::span<const hal::IdFilter> filters) noexcept {
        st::enableClock(st::rcc(), st::Peripheral::GpioB);
        st::enableClock(st::rcc(), st::Peripheral::Can1);  // CAN2's filters are CAN1's: both gates
        st::configureCan1PinsPB8PB9(st::gpioB());
        if constexpr (Interfaces == 2) {
            st::enableClock(st::rcc(), st::Peripheral::Can2);
            st::configureCan2PinsPB12PB13(st::gpioB());
        }
        can1_.emplace(st::can1(), &clock);
        gCan[0] = &*can1_;
        if constexpr (Interfaces == 2) {
            can2_.emplace(st::can2(), &clock, &st::can1());  // CAN2's banks through CAN1's registers
            gCan[1] = &*can2_;
        }
        if (clocks.pclk1Hz != target::kClockPlan.pclk1Hz) return false;
        hal::stm32f4::BxCanConfig cfg;
        cfg.timing = kTiming;
        cfg.filters = filters;
        bool ok = can1_->init(cfg) == hal::stm32f4::CanInitResult::Ok &&
                  can1_->start() == hal::stm32f4::CanInitResult::Ok;
        if constexpr (Interfaces == 2) {
            ok = can2_->init(cfg) == hal::stm32f4::CanInitResult::Ok &&
                 can2_->start() == hal::stm32f4::CanInitResult::Ok && ok;
        }
        return ok;
    }
    [[nodiscard]] std::array<hal::CanBus*, Interfaces> buses() noexcept {
        if constexpr (Interfaces == 2) {
            return {&*can1_, &*can2_};
        } else {
            return {&*can1_};
        }
    }
    void enableInterrupts() noexcept {
        st::enableIrq(st::nvic(), st::irqn::kCan1Tx, 14u);
        st::enableIrq(st::nvic(), st::irqn::kCan1Rx0, 14u);
        st::enableIrq(st::nvic(), st::irqn::kCan1Sce, 14u);
        if constexpr (Interfaces == 2) {
            st::enableIrq(st::nvic(), st::irqn::kCan2Tx, 14u);
            st::enableIrq(st::nvic(), st::irqn::kCan2Rx0, 14u);
            st::enableIrq(st::nvic(), st::irqn::kCan2Sce, 14u);
        }
    }
    /// Nothing received waiting: the superloop may sleep (a frame's interrupt wakes it).
    [[nodiscard]] bool idle() const noexcept {
        for (std::size_t i = 0; i < Interfaces; ++i) {
            if (gCan[i]->rxPending() != 0) return false;
        }
        return true;
    }
    /// Each turn of the superloop: frames past their deadline leave the mailboxes and the queue
    /// (the TX interrupt refills the mailboxes; a frame waiting behind a silent bus is dropped here).
    void service() noexcept {
        can1_->pollTx();
        if constexpr (Interfaces == 2) can2_->pollTx();
    }
    /// A real bus is never closed: the flight runs until reset.
    [[nodiscard]] static constexpr bool closed() noexcept { return false; }

private:
    std::optional<hal::stm32f4::BxCan> can1_;
    std::optional<hal::stm32f4::BxCan> can2_;
};

/// The controllers' interrupt bodies (RM0090 §32.8): the driver's handlers.
void can1Tx() noexcept { gCan[0]->onTxInterrupt(); }
void can1Rx0() noexcept { gCan[0]->onRxFifo0Interrupt(); }
void can1Sce() noexcept { gCan[0]->onStatusChangeErrorInterrupt(); }
void can2Tx() noexcept {
    if (gCan[1] != nullptr) gCan[1]->onTxInterrupt();
}
void can2Rx0() noexcept {
    if (gCan[1] != nullptr) gCan[1]->onRxFifo0Interrupt();
}
void can2Sce() noexcept {
    if (gCan[1] != nullptr) gCan[1]->onStatusChangeErrorInterrupt();
}

}  // namespace
}  // namespace fsmc::board::link

#if defined(__arm__)
// The vector table's handlers (firmware/board/startup.cpp). On the host the board run calls the
// bodies above when the model raises the lines.
extern "C" void CAN1_TX_IRQHandler() noexcept { fsmc::board::link::can1Tx(); }
extern "C" void CAN1_RX0_IRQHandler() noexcept { fsmc::board::link::can1Rx0(); }
extern "C" void CAN1_SCE_IRQHandler() noexcept { fsmc::board::link::can1Sce(); }
extern "C" void CAN2_TX_IRQHandler() noexcept { fsmc::board::link::can2Tx(); }
extern "C" void CAN2_RX0_IRQHandler() noexcept { fsmc::board::link::can2Rx0(); }
extern "C" void CAN2_SCE_IRQHandler() noexcept { fsmc::board::link::can2Sce(); }
#endif
