// STM32F4 drivers against register fakes: plain structs in RAM with the real layout. A fake has
// no hardware behind it, so a flag the driver waits for is either pre-set by the test or never set;
// every expected register value below is written out in full, as RM0090 defines it.
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <initializer_list>
#include <utility>
#include <vector>

#include "fsmc/hal/stm32f2/clock_plan.hpp"
#include "fsmc/hal/stm32f4/clock.hpp"
#include "fsmc/hal/stm32f4/gpio.hpp"
#include "fsmc/hal/stm32f4/iwdg.hpp"
#include "fsmc/hal/stm32f4/nvic.hpp"
#include "fsmc/hal/stm32f4/registers.hpp"
#include "fsmc/hal/stm32f4/systick.hpp"
#include "fsmc/hal/stm32f4/usart.hpp"
#include "fsmc/hal/stm32f4/usart_link.hpp"

#include "../../firmware/board/board_config.hpp"  // the telemetry line's baud rate and rings

namespace {

using namespace fsmc::hal::stm32f4;

// ============================================================================ clock
RccRegs rccAtReset() {
    RccRegs r{};
    r.CR = 0x0000'0083u;  // HSION | HSIRDY | HSITRIM = 16
    r.PLLCFGR = RccRegs::PLLCFGR_RESET;
    return r;
}

TEST(Clock, HseAndPllReadyGive168MHzWithExactRegisterValues) {
    RccRegs rcc = rccAtReset();
    rcc.CR = rcc.CR | RccRegs::CR_HSERDY | RccRegs::CR_PLLRDY;  // the "hardware" is ready at once
    rcc.CFGR = RccRegs::CFGR_SWS_PLL;                           // and reports the switch
    FlashRegs flash{};

    const ClockResult r = configureClocks(rcc, flash);

    EXPECT_TRUE(r.fromHse);
    EXPECT_EQ(r.fault, ClockFault::None);
    EXPECT_EQ(r.sysclkHz, 168'000'000u);
    EXPECT_EQ(r.hclkHz, 168'000'000u);
    EXPECT_EQ(r.pclk1Hz, 42'000'000u);
    EXPECT_EQ(r.pclk2Hz, 84'000'000u);
    EXPECT_EQ(r.spins, 3u);  // HSERDY, PLLRDY, SWS: each seen on the first poll
    // PLLM = 8, PLLN = 336 (<< 6), PLLP = /2 (00), PLLSRC = HSE (bit 22), PLLQ = 7 (<< 24);
    // reserved bit 29 of the reset value 0x24003010 kept.
    EXPECT_EQ(rcc.PLLCFGR, 0x2740'5408u);
    // SW = PLL (10), HPRE = /1, PPRE1 = /4 (101 << 10), PPRE2 = /2 (100 << 13); SWS as the fake set it.
    EXPECT_EQ(rcc.CFGR, 0x0000'940Au);
    // 5 wait states | PRFTEN | ICEN | DCEN.
    EXPECT_EQ(flash.ACR, 0x0000'0705u);
    // HSEON | PLLON added to the reset HSI bits and the pre-set ready flags.
    EXPECT_EQ(rcc.CR, 0x0303'0083u);
}

TEST(Clock, Stm32f205PlanGives120MHzWithExactRegisterValues) {
    RccRegs rcc = rccAtReset();
    rcc.CR = rcc.CR | RccRegs::CR_HSERDY | RccRegs::CR_PLLRDY;
    rcc.CFGR = RccRegs::CFGR_SWS_PLL;
    FlashRegs flash{};
    const ClockResult r = configureClocks(rcc, flash, 8'000'000, 100000, fsmc::hal::stm32f2::kStm32f205Plan);
    EXPECT_TRUE(r.fromHse);
    EXPECT_EQ(r.sysclkHz, 120'000'000u);
    EXPECT_EQ(r.hclkHz, 120'000'000u);
    EXPECT_EQ(r.pclk1Hz, 30'000'000u);
    EXPECT_EQ(r.pclk2Hz, 60'000'000u);
    // PLLM = 8, PLLN = 240 (<< 6), PLLP = /2, PLLSRC = HSE, PLLQ = 5 (<< 24); reserved bit 29 kept.
    EXPECT_EQ(rcc.PLLCFGR, 0x2540'3C08u);
    EXPECT_EQ(rcc.CFGR, 0x0000'940Au);  // the same prescalers as the F405: APB1 /4, APB2 /2
    EXPECT_EQ(flash.ACR, 0x0000'0703u);  // 3 wait states | PRFTEN | ICEN | DCEN
}

TEST(Clock, OtherCrystalChangesOnlyPllm) {
    RccRegs rcc = rccAtReset();
    rcc.CR = rcc.CR | RccRegs::CR_HSERDY | RccRegs::CR_PLLRDY;
    rcc.CFGR = RccRegs::CFGR_SWS_PLL;
    FlashRegs flash{};
    const ClockResult r = configureClocks(rcc, flash, 12'000'000);
    EXPECT_TRUE(r.fromHse);
    EXPECT_EQ(rcc.PLLCFGR, 0x2740'540Cu);
    EXPECT_EQ(pllcfgrFor(25'000'000, RccRegs::PLLCFGR_RESET), 0x2740'5419u);
    EXPECT_EQ(pllcfgrFor(25'000'000, 0), 0x0740'5419u);
}

TEST(Clock, FallsBackToHsiWithinSpinLimitWhenNoFlagIsEverSet) {
    RccRegs rcc = rccAtReset();
    rcc.CR = 0;  // like QEMU's netduinoplus2: RCC reads as zero
    FlashRegs flash{};

    const ClockResult r = configureClocks(rcc, flash, 8'000'000, 1000);

    EXPECT_FALSE(r.fromHse);
    EXPECT_EQ(r.fault, ClockFault::HseTimeout);
    EXPECT_EQ(r.sysclkHz, 16'000'000u);
    EXPECT_EQ(r.hclkHz, 16'000'000u);
    EXPECT_EQ(r.pclk1Hz, 16'000'000u);
    EXPECT_EQ(r.pclk2Hz, 16'000'000u);
    EXPECT_EQ(r.spins, 1001u);  // 1000 polls of HSERDY, then SWS = HSI confirmed on the first poll
    EXPECT_EQ(rcc.CR, RccRegs::CR_HSION);             // HSEON switched off again, PLL never on
    EXPECT_EQ(rcc.PLLCFGR, RccRegs::PLLCFGR_RESET);   // untouched
    EXPECT_EQ(rcc.CFGR, 0u);                          // SW = HSI, all prescalers /1
    EXPECT_EQ(flash.ACR, 0x0000'0700u);               // 0 wait states at 16 MHz, caches and prefetch on
}

TEST(Clock, DefaultSpinLimitIsTheBound) {
    RccRegs rcc{};
    FlashRegs flash{};
    const ClockResult r = configureClocks(rcc, flash);
    EXPECT_EQ(r.fault, ClockFault::HseTimeout);
    EXPECT_EQ(r.spins, 100'001u);
}

TEST(Clock, PllTimeoutTurnsHseAndPllOffAgain) {
    RccRegs rcc = rccAtReset();
    rcc.CR = RccRegs::CR_HSERDY;
    FlashRegs flash{};
    const ClockResult r = configureClocks(rcc, flash, 8'000'000, 500);
    EXPECT_EQ(r.fault, ClockFault::PllTimeout);
    EXPECT_FALSE(r.fromHse);
    EXPECT_EQ(r.sysclkHz, 16'000'000u);
    EXPECT_EQ(r.spins, 1u + 500u + 1u);
    EXPECT_EQ(rcc.CR, RccRegs::CR_HSERDY | RccRegs::CR_HSION);  // HSEON, PLLON cleared
    EXPECT_EQ(rcc.PLLCFGR, 0x2740'5408u);                          // was programmed
    EXPECT_EQ(flash.ACR, 0x0000'0700u);
}

TEST(Clock, SwitchTimeoutReturnsToHsiWithUndividedBuses) {
    RccRegs rcc = rccAtReset();
    rcc.CR = RccRegs::CR_HSERDY | RccRegs::CR_PLLRDY;  // SWS stays 00 (HSI)
    FlashRegs flash{};
    const ClockResult r = configureClocks(rcc, flash, 8'000'000, 200);
    EXPECT_EQ(r.fault, ClockFault::SwitchTimeout);
    EXPECT_EQ(r.spins, 1u + 1u + 200u + 1u);
    EXPECT_EQ(rcc.CFGR, 0u);
    EXPECT_EQ(rcc.CR, RccRegs::CR_HSERDY | RccRegs::CR_PLLRDY | RccRegs::CR_HSION);
    EXPECT_EQ(flash.ACR, 0x0000'0700u);
}

TEST(Clock, RejectsCrystalThatIsNotWholeMHz) {
    RccRegs rcc = rccAtReset();
    FlashRegs flash{};
    const ClockResult r = configureClocks(rcc, flash, 8'500'000);
    EXPECT_EQ(r.fault, ClockFault::BadHse);
    EXPECT_EQ(r.spins, 1u);
    EXPECT_EQ(rcc.CR & RccRegs::CR_HSEON, 0u);
    EXPECT_EQ(pllcfgrFor(3'000'000, 0), 0u);
    EXPECT_EQ(pllcfgrFor(27'000'000, 0), 0u);
}

TEST(Clock, EnableClockSetsOnlyTheGateBit) {
    RccRegs rcc{};
    rcc.APB1ENR = 0x0000'0001u;
    enableClock(rcc, Peripheral::Can1);
    enableClock(rcc, Peripheral::Usart2);
    enableClock(rcc, Peripheral::Usart1);
    enableClock(rcc, Peripheral::GpioA);
    enableClock(rcc, Peripheral::GpioB);
    EXPECT_EQ(rcc.APB1ENR, 0x0202'0001u);  // CAN1EN bit 25, USART2EN bit 17
    EXPECT_EQ(rcc.APB2ENR, 0x0000'0010u);  // USART1EN bit 4
    EXPECT_EQ(rcc.AHB1ENR, 0x0000'0003u);  // GPIOAEN, GPIOBEN
}

// ============================================================================ SysTick
TEST(SysTick, FreeRunningCounterAtCoreClock) {
    SysTickRegs st{};
    st.VAL = 1234;
    startSysTickFreeRunning(st);
    EXPECT_EQ(st.LOAD, 0x00FF'FFFFu);
    EXPECT_EQ(st.VAL, 0u);
    EXPECT_EQ(st.CTRL, 0x5u);  // CLKSOURCE (processor) | ENABLE, no interrupt
}

TEST(SysTick, PeriodicTickReloadIsClockOverRateMinusOne) {
    SysTickRegs st{};
    ASSERT_TRUE(startSysTickPeriodic(st, 168'000'000, 1000));
    EXPECT_EQ(st.LOAD, 167'999u);
    EXPECT_EQ(st.CTRL, 0x7u);  // CLKSOURCE | TICKINT | ENABLE
    ASSERT_TRUE(startSysTickPeriodic(st, 16'000'000, 1000));
    EXPECT_EQ(st.LOAD, 15'999u);

    SysTickRegs untouched{};
    EXPECT_FALSE(startSysTickPeriodic(untouched, 168'000'000, 1));  // 168e6 - 1 > 2^24 - 1
    EXPECT_FALSE(startSysTickPeriodic(untouched, 168'000'000, 0));
    EXPECT_EQ(untouched.CTRL, 0u);
    EXPECT_EQ(untouched.LOAD, 0u);
}

TEST(SysTick, ElapsedTicksHandlesTheWrap) {
    EXPECT_EQ(elapsedTicks(1000, 400), 600u);
    EXPECT_EQ(elapsedTicks(500, 500), 0u);
    EXPECT_EQ(elapsedTicks(100, 0x00FF'FF00u), 356u);   // 100 down to 0, reload, 0xFFFFFF down to 0xFFFF00
    EXPECT_EQ(elapsedTicks(10, 167'990, 167'999), 20u);  // periodic: period 168000
    EXPECT_EQ(elapsedTicks(0, 0x00FF'FFFFu), 1u);
}

TEST(SysTick, ClockCountsTicksPlusTheCurrentPeriod) {
    SysTickRegs st{};
    SysTickClock clock(st, 168'000'000, 1000);
    ASSERT_TRUE(clock.start());
    EXPECT_EQ(st.LOAD, 167'999u);
    st.VAL = 167'999;  // start of a period
    EXPECT_EQ(clock.nowMicros(), 0u);
    clock.onTick();
    clock.onTick();
    clock.onTick();
    st.VAL = 167'999 - 84'000;  // half-way through the fourth millisecond
    EXPECT_EQ(clock.ticks(), 3u);
    EXPECT_EQ(clock.nowMicros(), 3'500u);

    SysTickRegs st2{};
    SysTickClock odd(st2, 16'000'000, 3000);  // 333.33 us per tick: the exact (64-bit) path
    ASSERT_TRUE(odd.start());
    EXPECT_EQ(st2.LOAD, 5332u);
    for (int i = 0; i < 3000; ++i) odd.onTick();
    st2.VAL = 5332;
    EXPECT_EQ(odd.nowMicros(), 1'000'000u);
}

TEST(SysTick, CyclesCountPeriodsOfAPowerOfTwo) {
    SysTickRegs st{};
    st.CTRL = SysTickRegs::CTRL_ENABLE;
    SysTickCycles<(1u << 18) - 1u> cycles(st);
    cycles.start();
    EXPECT_EQ(st.LOAD, 262'143u);
    EXPECT_EQ(st.CTRL, SysTickRegs::CTRL_CLKSOURCE | SysTickRegs::CTRL_TICKINT | SysTickRegs::CTRL_ENABLE);
    st.VAL = 262'143;  // start of a period
    EXPECT_EQ(cycles.now(), 0u);
    st.VAL = 262'143 - 1000;
    EXPECT_EQ(cycles.now(), 1000u);
    cycles.onWrap();
    cycles.onWrap();
    st.VAL = 5;  // near the end of the third period
    EXPECT_EQ(cycles.wraps(), 2u);
    EXPECT_EQ(cycles.now(), 2u * 262'144u + 262'138u);
    // The tick's count: elapsedTicks with the same reload, across one wrap.
    EXPECT_EQ(elapsedTicks(10, 262'140, decltype(cycles)::kReload), 14u);
    // Modulo 2^32: a difference across the wrap of the count is still right.
    for (std::uint32_t i = 2; i < 16'384; ++i) cycles.onWrap();  // 2^14 periods of 2^18 = 2^32
    st.VAL = 262'143;
    EXPECT_EQ(cycles.now(), 0u);
    EXPECT_EQ(cycles.now() - (0xFFFF'FFFFu - 99u), 100u);
}

// ============================================================================ USART
TEST(Usart, BrrRoundsPclkOverBaud) {
    EXPECT_EQ(Usart::brrFor(84'000'000, 115'200), 0x2D9u);  // 729.17 -> 729: mantissa 45, fraction 9
    EXPECT_EQ(Usart::brrFor(84'000'000, 2'000'000), 0x2Au);  // 42: mantissa 2, fraction 10, exact
    EXPECT_EQ(Usart::brrFor(42'000'000, 115'200), 0x16Du);  // 364.58 -> 365 (rounded up)
    EXPECT_EQ(Usart::brrFor(16'000'000, 115'200), 0x8Bu);  // 138.89 -> 139
}

TEST(Usart, InitProgramsBrrAnd8N1WithTeReUe) {
    UsartRegs regs{};
    regs.CR2 = 0x3000u;  // 2 stop bits left over: init must reset them
    Usart uart(regs, 84'000'000, 115'200);
    ASSERT_TRUE(uart.init());
    EXPECT_EQ(regs.BRR, 0x2D9u);
    EXPECT_EQ(regs.CR1, 0x200Cu);  // UE (13) | TE (3) | RE (2); M = 0, PCE = 0, OVER8 = 0
    EXPECT_EQ(regs.CR2, 0u);
    EXPECT_EQ(regs.CR3, 0u);

    UsartRegs fast{};
    Usart uart2(fast, 84'000'000, 2'000'000);
    ASSERT_TRUE(uart2.init(true));
    EXPECT_EQ(fast.BRR, 0x2Au);
    EXPECT_EQ(fast.CR1, 0x202Cu);  // ... | RXNEIE (5)
}

TEST(Usart, UnreachableBaudLeavesUsartDisabled) {
    UsartRegs regs{};
    regs.CR1 = 0x200Cu;
    Usart uart(regs, 84'000'000, 6'000'000);  // BRR 14 < 16: above pclk / 16
    EXPECT_FALSE(uart.init());
    EXPECT_EQ(regs.CR1, 0u);
    EXPECT_EQ(regs.BRR, 0u);
}

TEST(Usart, WriteByteOnlyWhenTxeIsSet) {
    UsartRegs regs{};
    Usart uart(regs, 84'000'000, 115'200);
    ASSERT_TRUE(uart.init());
    regs.DR = 0xDEADu;
    regs.SR = 0;  // TXE clear
    EXPECT_FALSE(uart.writeByte(0x5A));
    EXPECT_EQ(regs.DR, 0xDEADu);
    regs.SR = UsartRegs::SR_TXE;
    EXPECT_TRUE(uart.writeByte(0x5A));
    EXPECT_EQ(regs.DR, 0x5Au);
    EXPECT_EQ(uart.counters().txBytes, 1u);
}

TEST(Usart, WriteBlockingIsBoundedPerByte) {
    UsartRegs regs{};
    Usart uart(regs, 84'000'000, 115'200);
    ASSERT_TRUE(uart.init());
    const std::array<std::uint8_t, 3> bytes{0x10, 0x20, 0x30};
    regs.SR = 0;
    EXPECT_EQ(uart.writeBlocking(bytes.data(), bytes.size(), 50), 0u);
    EXPECT_EQ(uart.counters().txTimeouts, 1u);
    regs.SR = UsartRegs::SR_TXE;
    EXPECT_EQ(uart.writeBlocking(bytes.data(), bytes.size()), 3u);
    EXPECT_EQ(regs.DR, 0x30u);
    EXPECT_EQ(uart.writeBlocking("ok\n"), 3u);
    EXPECT_EQ(regs.DR, static_cast<std::uint32_t>('\n'));
    EXPECT_EQ(uart.counters().txBytes, 6u);
    EXPECT_FALSE(uart.waitTransmitComplete(10));
    regs.SR = UsartRegs::SR_TXE | UsartRegs::SR_TC;
    EXPECT_TRUE(uart.waitTransmitComplete(10));
}

// The fakes are plain memory: reading DR does not clear SR.RXNE, so the tests that hand the
// driver one byte per interrupt entry pass maxBytes = 1.
TEST(Usart, RxInterruptFillsRingAndCountsOverrun) {
    UsartRegs regs{};
    Usart uart(regs, 84'000'000, 115'200);
    ASSERT_TRUE(uart.init(true));
    regs.SR = UsartRegs::SR_RXNE;
    regs.DR = 'A';
    uart.onRxInterrupt(1);
    regs.SR = UsartRegs::SR_RXNE | UsartRegs::SR_ORE;  // 'B' arrived, the byte after it was lost
    regs.DR = 'B';
    uart.onRxInterrupt(1);
    regs.SR = 0;  // spurious entry: nothing read
    regs.DR = 'X';
    uart.onRxInterrupt(1);
    EXPECT_EQ(uart.rxPending(), 2u);

    std::uint8_t b = 0;
    ASSERT_TRUE(uart.readByte(b));
    EXPECT_EQ(b, 'A');
    ASSERT_TRUE(uart.readByte(b));
    EXPECT_EQ(b, 'B');
    EXPECT_FALSE(uart.readByte(b));
    const UsartCounters c = uart.counters();
    EXPECT_EQ(c.rxBytes, 2u);
    EXPECT_EQ(c.rxOverruns, 1u);
    EXPECT_EQ(c.rxRingOverflows, 0u);
}

TEST(Usart, FramingErrorDropsTheByteNoiseKeepsIt) {
    UsartRegs regs{};
    Usart uart(regs, 84'000'000, 115'200);
    ASSERT_TRUE(uart.init(true));
    regs.SR = UsartRegs::SR_RXNE | UsartRegs::SR_FE;
    regs.DR = 0xFF;
    uart.onRxInterrupt(1);
    regs.SR = UsartRegs::SR_RXNE | UsartRegs::SR_NF;
    regs.DR = 0x42;
    uart.onRxInterrupt(1);
    std::uint8_t b = 0;
    ASSERT_TRUE(uart.readByte(b));
    EXPECT_EQ(b, 0x42);
    EXPECT_FALSE(uart.readByte(b));
    EXPECT_EQ(uart.counters().framingErrors, 1u);
    EXPECT_EQ(uart.counters().noiseErrors, 1u);
}

TEST(Usart, FullRingCountsOverflowAndKeepsTheOldest) {
    UsartRegs regs{};
    Usart uart(regs, 84'000'000, 115'200);
    ASSERT_TRUE(uart.init(true));
    regs.SR = UsartRegs::SR_RXNE;
    for (std::uint32_t i = 0; i < Usart::kRxRingSize + 3; ++i) {
        regs.DR = i & 0xFFu;
        uart.onRxInterrupt(1);
    }
    EXPECT_EQ(uart.rxPending(), Usart::kRxRingSize);
    EXPECT_EQ(uart.counters().rxRingOverflows, 3u);
    std::uint8_t b = 0xEE;
    ASSERT_TRUE(uart.readByte(b));
    EXPECT_EQ(b, 0u);
}

TEST(Usart, RxInterruptTakesEveryWaitingByteUpToItsBound) {
    UsartRegs regs{};
    Usart uart(regs, 84'000'000, 115'200);
    ASSERT_TRUE(uart.init(true));
    regs.SR = 0;  // nothing waiting: SR read once, DR not touched
    regs.DR = 'X';
    EXPECT_EQ(uart.onRxInterrupt(), 0u);
    EXPECT_EQ(uart.rxPending(), 0u);

    // RXNE still set after each DR read (the next byte was already there): SR, DR again, until
    // the bound. On the board RXNE clears once DR is read and nothing new has come.
    regs.SR = UsartRegs::SR_RXNE;
    regs.DR = 'a';
    EXPECT_EQ(uart.onRxInterrupt(5), 5u);
    EXPECT_EQ(uart.rxPending(), 5u);

    // A byte with a framing error is taken from DR (and counted) but not kept; the loop goes on.
    regs.SR = UsartRegs::SR_RXNE | UsartRegs::SR_FE;
    EXPECT_EQ(uart.onRxInterrupt(3), 3u);
    EXPECT_EQ(uart.rxPending(), 5u);
    EXPECT_EQ(uart.counters().framingErrors, 3u);

    // The default bound is one ring: a stuck RXNE fills it, then counts what does not fit.
    regs.SR = UsartRegs::SR_RXNE;
    EXPECT_EQ(uart.onRxInterrupt(), static_cast<std::uint32_t>(Usart::kRxRingSize));
    EXPECT_EQ(uart.rxPending(), Usart::kRxRingSize);
    EXPECT_EQ(uart.counters().rxRingOverflows, 5u);
    std::uint8_t b = 0;
    ASSERT_TRUE(uart.readByte(b));
    EXPECT_EQ(b, 'a');
    EXPECT_EQ(uart.counters().rxBytes, 1u);
}

TEST(Usart, PolledReadTakesDrOnlyWithRxne) {
    UsartRegs regs{};
    Usart uart(regs, 84'000'000, 115'200);
    ASSERT_TRUE(uart.init(false));
    regs.DR = 0x41;
    std::uint8_t b = 0;
    regs.SR = 0;
    EXPECT_FALSE(uart.readByte(b));
    regs.SR = UsartRegs::SR_RXNE;
    ASSERT_TRUE(uart.readByte(b));
    EXPECT_EQ(b, 0x41);
}

// ============================================================================ USART2: telemetry
// The MAVLink telemetry line (firmware/board/telemetry.hpp): USART2 on PA2/PA3 with a receive and
// a transmit ring, as the board builds it.
using TelemetryUsart = BasicUsart<fsmc::board::kTelemetryRxRingBytes, fsmc::board::kTelemetryTxRingBytes>;
using TelemetryLink = UsartByteLink<fsmc::board::kTelemetryRxRingBytes, fsmc::board::kTelemetryTxRingBytes>;

TEST(Usart2Telemetry, DefaultsAreARadiosLine) {
    EXPECT_EQ(fsmc::board::kTelemetryBaud, 57'600u);
    EXPECT_EQ(TelemetryUsart::kRxRingSize, 256u);
    EXPECT_EQ(TelemetryUsart::kTxRingSize, 1024u);
    EXPECT_EQ(addr::kUsart2, 0x4000'4400u);  // RM0090 table 1: APB1
    EXPECT_EQ(irqn::kUsart2, 38u);           // RM0090 table 61: USART2 global interrupt, vector 0x0000'00D8
}

TEST(Usart2Telemetry, StartOnTheF405GatesClocksPinsAndProgramsBrrFromPclk1) {
    RccRegs rcc = rccAtReset();
    rcc.AHB1ENR = 0x0010'0000u;  // CCMDATARAMEN, on at reset: kept
    GpioRegs a{};
    a.MODER = 0xA800'0000u;  // GPIOA reset: PA13/14/15 in AF (SWD/JTAG)
    a.OSPEEDR = 0x0C00'0000u;
    a.PUPDR = 0x6400'0000u;
    UsartRegs regs{};
    TelemetryUsart u(regs, kStm32f405Plan.pclk1Hz, fsmc::board::kTelemetryBaud);
    ASSERT_TRUE(startUsart2OnPa2Pa3(rcc, a, u));
    EXPECT_EQ(rcc.AHB1ENR, 0x0010'0001u);  // GPIOAEN (bit 0)
    EXPECT_EQ(rcc.APB1ENR, 0x0002'0000u);  // USART2EN (bit 17), nothing else
    EXPECT_EQ(rcc.APB2ENR, 0u);            // USART1 untouched
    EXPECT_EQ(a.MODER, 0xA800'00A0u);      // PA2, PA3: 10 (alternate function)
    EXPECT_EQ(a.AFR[0], 0x0000'7700u);     // AF7 (USART1..3) on pins 2 and 3
    EXPECT_EQ(a.AFR[1], 0u);
    EXPECT_EQ(a.OSPEEDR, 0x0C00'00F0u);    // very high speed on 2, 3
    EXPECT_EQ(a.PUPDR, 0x6400'0040u);      // pull-up on PA3 (RX): an unplugged radio reads idle
    EXPECT_EQ(a.OTYPER, 0u);               // push-pull
    // 42 MHz / 57600 = 729.17 -> 729 = 0x2D9 (mantissa 45, fraction 9): 57,613 Bd, +0.02 %.
    EXPECT_EQ(regs.BRR, 0x2D9u);
    EXPECT_EQ(TelemetryUsart::baudOf(kStm32f405Plan.pclk1Hz, regs.BRR), 57'613u);
    EXPECT_EQ(regs.CR1, 0x202Cu);  // UE | TE | RE | RXNEIE; TXEIE off until a packet is queued
    EXPECT_EQ(regs.CR2, 0u);
    EXPECT_EQ(regs.CR3, 0u);
}

TEST(Usart2Telemetry, BrrAtTheF205sApb1AndAt115200) {
    // The F205's APB1 is 30 MHz: 520.83 -> 521 = 0x209 (mantissa 32, fraction 9): 57,581 Bd, -0.03 %.
    RccRegs rcc = rccAtReset();
    GpioRegs a{};
    UsartRegs regs{};
    TelemetryUsart f2(regs, fsmc::hal::stm32f2::kStm32f205Plan.pclk1Hz, 57'600);
    ASSERT_TRUE(startUsart2OnPa2Pa3(rcc, a, f2));
    EXPECT_EQ(regs.BRR, 0x209u);
    EXPECT_EQ(TelemetryUsart::baudOf(30'000'000, 0x209u), 57'581u);
    // The other compiled-in rate: 115200 from 42 MHz, 364.58 -> 365 = 0x16D (115,068 Bd, -0.11 %);
    // from 30 MHz, 260.42 -> 260 = 0x104 (115,384 Bd, +0.16 %).
    EXPECT_EQ(TelemetryUsart::brrFor(42'000'000, 115'200), 0x16Du);
    EXPECT_EQ(TelemetryUsart::brrFor(30'000'000, 115'200), 0x104u);
    EXPECT_EQ(TelemetryUsart::baudOf(30'000'000, 0x104u), 115'384u);
    // On the HSI fallback (16 MHz on every bus): 277.78 -> 278 = 0x116.
    EXPECT_EQ(TelemetryUsart::brrFor(kHsiHz, 57'600), 0x116u);
}

TEST(Usart2Telemetry, NvicLine38AtTheLowestPriority) {
    NvicRegs n{};
    enableIrq(n, irqn::kUsart2, 15);
    EXPECT_EQ(n.ISER[0], 0u);
    EXPECT_EQ(n.ISER[1], 1u << 6);  // IRQ 38 = 32 + 6
    EXPECT_EQ(n.IP[38], 0xF0u);
    EXPECT_EQ(n.IP[37], 0u);        // USART1's byte untouched
}

TEST(Usart2Telemetry, APacketIsQueuedWholeAndTheTxeInterruptSendsItInOrder) {
    UsartRegs regs{};
    TelemetryUsart u(regs, 42'000'000, 57'600);
    ASSERT_TRUE(u.init(true));
    const std::array<std::uint8_t, 4> packet{0xFD, 0x09, 0x00, 0x00};
    ASSERT_TRUE(u.writePacket(packet.data(), packet.size()));
    EXPECT_EQ(u.txPending(), 4u);
    EXPECT_EQ(regs.CR1, 0x20ACu);  // ... | TXEIE (7): the interrupt will send it
    EXPECT_TRUE(u.txInterruptArmed());
    // TXE clear (the shift register busy): the handler writes nothing, TXEIE stays on.
    regs.SR = 0;
    regs.DR = 0x1234u;
    EXPECT_EQ(u.onInterrupt(), 0u);
    EXPECT_EQ(regs.DR, 0x1234u);
    EXPECT_EQ(u.txPending(), 4u);
    EXPECT_EQ(regs.CR1, 0x20ACu);
    // One byte per TXE (the fake's TXE does not clear on a write: pumpTx(1) stands for the line).
    regs.SR = UsartRegs::SR_TXE;
    for (std::uint8_t b : packet) {
        EXPECT_EQ(u.pumpTx(1), 1u);
        EXPECT_EQ(regs.DR, b);
    }
    EXPECT_EQ(u.txPending(), 0u);
    EXPECT_EQ(regs.CR1, 0x20ACu);  // still armed: the next TXE interrupt finds the ring empty ...
    EXPECT_EQ(u.onInterrupt(), 0u);
    EXPECT_EQ(regs.CR1, 0x202Cu);  // ... and turns TXEIE off (TXE stays set while the line idles)
    EXPECT_FALSE(u.txInterruptArmed());
    const UsartCounters c = u.counters();
    EXPECT_EQ(c.txBytes, 4u);
    EXPECT_EQ(c.txPackets, 1u);
    EXPECT_EQ(c.txDropped, 0u);
}

TEST(Usart2Telemetry, TheInterruptDrainsTheRingWhileTxeStaysSetAndTakesTheReceivedBytes) {
    // QEMU's model keeps TXE set: one handler entry (or the loop's pumpTx) sends every queued byte.
    UsartRegs regs{};
    TelemetryUsart u(regs, 42'000'000, 57'600);
    ASSERT_TRUE(u.init(true));
    std::array<std::uint8_t, 300> big{};
    for (std::size_t i = 0; i < big.size(); ++i) big[i] = static_cast<std::uint8_t>(i);
    ASSERT_TRUE(u.writePacket(big.data(), big.size()));
    ASSERT_TRUE(u.writePacket(big.data(), 21));
    regs.SR = UsartRegs::SR_TXE | UsartRegs::SR_RXNE;
    regs.DR = 0x55;
    // The fake's RXNE stays set too: the receive takes its bound (the RX ring) first, then the send.
    EXPECT_EQ(u.onInterrupt(), static_cast<std::uint32_t>(TelemetryUsart::kRxRingSize));
    EXPECT_EQ(u.txPending(), 0u);
    EXPECT_EQ(regs.DR, 20u);  // the last byte written: the second packet's last (big[20])
    EXPECT_FALSE(u.txInterruptArmed());
    EXPECT_EQ(u.counters().txBytes, 321u);
    EXPECT_EQ(u.rxPending(), TelemetryUsart::kRxRingSize);
}

TEST(Usart2Telemetry, APacketThatDoesNotFitIsRefusedWholeAndCounted) {
    UsartRegs regs{};
    TelemetryUsart u(regs, 42'000'000, 57'600);
    ASSERT_TRUE(u.init(true));
    std::array<std::uint8_t, 280> packet{};  // the largest MAVLink 2 packet (signed)
    packet.fill(0xAB);
    ASSERT_TRUE(u.writePacket(packet.data(), packet.size()));
    ASSERT_TRUE(u.writePacket(packet.data(), packet.size()));
    ASSERT_TRUE(u.writePacket(packet.data(), packet.size()));
    EXPECT_EQ(u.txPending(), 840u);
    // 184 bytes left: a 280-byte packet takes none of them.
    EXPECT_FALSE(u.writePacket(packet.data(), packet.size()));
    EXPECT_EQ(u.txPending(), 840u);
    // One that fits exactly still goes.
    EXPECT_TRUE(u.writePacket(packet.data(), 184));
    EXPECT_EQ(u.txPending(), 1024u);
    EXPECT_FALSE(u.writePacket(packet.data(), 1));
    EXPECT_FALSE(u.writePacket(nullptr, 3));
    const UsartCounters c = u.counters();
    EXPECT_EQ(c.txDropped, 280u + 1u + 3u);
    EXPECT_EQ(c.txPackets, 4u);
    EXPECT_EQ(c.txBytes, 0u);  // nothing reached DR yet
    EXPECT_TRUE(u.writePacket(packet.data(), 0));  // an empty packet: nothing to do, not a drop
    EXPECT_EQ(u.counters().txDropped, 284u);
}

TEST(Usart2Telemetry, TheByteLinkReadsTheRingAndMapsTheCounters) {
    UsartRegs regs{};
    TelemetryUsart u(regs, 42'000'000, 57'600);
    ASSERT_TRUE(u.init(true));
    TelemetryLink link(u);
    fsmc::hal::ByteLink& l = link;
    std::array<std::uint8_t, 8> got{};
    EXPECT_EQ(l.read(got.data(), got.size()), 0u);
    // Three bytes in (one per interrupt entry: the fake's RXNE does not clear), one with a framing
    // error (dropped), one behind an overrun.
    regs.SR = UsartRegs::SR_RXNE;
    regs.DR = 0xFD;
    u.onRxInterrupt(1);
    regs.DR = 0x01;
    u.onRxInterrupt(1);
    regs.SR = UsartRegs::SR_RXNE | UsartRegs::SR_FE;
    regs.DR = 0xEE;
    u.onRxInterrupt(1);
    regs.SR = UsartRegs::SR_RXNE | UsartRegs::SR_ORE;
    regs.DR = 0x02;
    u.onRxInterrupt(1);
    EXPECT_EQ(l.read(got.data(), 2), 2u);
    EXPECT_EQ(got[0], 0xFD);
    EXPECT_EQ(got[1], 0x01);
    EXPECT_EQ(l.read(got.data(), got.size()), 1u);
    EXPECT_EQ(got[0], 0x02);
    EXPECT_EQ(l.read(nullptr, 4), 0u);
    // write: whole or nothing.
    const std::array<std::uint8_t, 5> p{1, 2, 3, 4, 5};
    EXPECT_EQ(l.write(p.data(), p.size()), 5u);
    std::array<std::uint8_t, 1020> fill{};
    EXPECT_EQ(l.write(fill.data(), fill.size()), 0u);  // 1019 left
    regs.SR = UsartRegs::SR_TXE;
    EXPECT_EQ(u.pumpTx(), 5u);
    EXPECT_EQ(regs.DR, 5u);
    const fsmc::hal::ByteLinkCounters c = l.counters();
    EXPECT_EQ(c.rxBytes, 3u);
    EXPECT_EQ(c.txBytes, 5u);
    EXPECT_EQ(c.txDropped, 1020u);
    EXPECT_EQ(c.rxDropped, 1u);  // the overrun: at least one byte lost
    EXPECT_EQ(c.errors, 1u);     // the framing error
}

TEST(Usart2Telemetry, TheSlcanLinesUsartKeepsItsPolledTransmit) {
    // Usart (USART1, the SLCAN line) has no transmit ring: nothing changes for it.
    static_assert(!Usart::kHasTxRing);
    static_assert(Usart::kRxRingSize == 1024);
    static_assert(TelemetryUsart::kHasTxRing);
    UsartRegs regs{};
    Usart uart(regs, 84'000'000, 115'200);
    ASSERT_TRUE(uart.init(true));
    EXPECT_EQ(regs.CR1, 0x202Cu);
    EXPECT_EQ(uart.counters().txDropped, 0u);
}

// ============================================================================ IWDG
struct WriteLog {
    std::vector<std::pair<char, std::uint32_t>> writes;
};
struct LoggedReg {
    WriteLog* log;
    char name;
    std::uint32_t value = 0;
    LoggedReg& operator=(std::uint32_t v) {
        value = v;
        log->writes.emplace_back(name, v);
        return *this;
    }
    operator std::uint32_t() const { return value; }
};
struct RecordingIwdgRegs {
    explicit RecordingIwdgRegs(WriteLog& log) : KR{&log, 'K'}, PR{&log, 'P'}, RLR{&log, 'R'}, SR{&log, 'S'} {}
    LoggedReg KR, PR, RLR, SR;
};

TEST(Iwdg, KeySequenceStartUnlockPrescalerReloadThenRefresh) {
    WriteLog log;
    RecordingIwdgRegs regs(log);
    BasicIwdg<RecordingIwdgRegs> dog(regs);
    ASSERT_TRUE(dog.start(50));
    const std::vector<std::pair<char, std::uint32_t>> expected{
        {'K', 0xCCCCu}, {'K', 0x5555u}, {'P', 0u}, {'R', 399u}, {'K', 0xAAAAu}};
    EXPECT_EQ(log.writes, expected);
    dog.kick();
    EXPECT_EQ(log.writes.back(), (std::pair<char, std::uint32_t>{'K', 0xAAAAu}));
    EXPECT_EQ(log.writes.size(), 6u);
}

TEST(Iwdg, RealLayoutAndBoundedWaitOnUpdateFlags) {
    IwdgRegs regs{};
    Iwdg dog(regs);
    ASSERT_TRUE(dog.start(50));
    EXPECT_EQ(regs.KR, 0xAAAAu);
    EXPECT_EQ(regs.PR, 0u);
    EXPECT_EQ(regs.RLR, 399u);

    IwdgRegs stuck{};
    stuck.SR = IwdgRegs::SR_PVU | IwdgRegs::SR_RVU;  // update never completes
    Iwdg dog2(stuck);
    EXPECT_FALSE(dog2.start(iwdgTimingFor(1000), 1000));
    EXPECT_EQ(stuck.KR, 0xAAAAu);
    EXPECT_EQ(stuck.PR, 1u);
    EXPECT_EQ(stuck.RLR, 3999u);
}

TEST(Iwdg, TimingPicksTheFinestPrescaler) {
    const IwdgTiming t1000 = iwdgTimingFor(1000);
    EXPECT_EQ(t1000.prescalerCode, 1u);  // /8: 4000 counts
    EXPECT_EQ(t1000.reload, 3999u);
    EXPECT_EQ(t1000.timeoutUs, 1'000'000u);
    const IwdgTiming tMax = iwdgTimingFor(32'768);
    EXPECT_EQ(tMax.prescalerCode, 6u);
    EXPECT_EQ(tMax.reload, 4095u);
    EXPECT_TRUE(tMax.exact);
    const IwdgTiming tooLong = iwdgTimingFor(40'000);
    EXPECT_EQ(tooLong.prescalerCode, 6u);
    EXPECT_EQ(tooLong.reload, 4095u);
    EXPECT_FALSE(tooLong.exact);
    const IwdgTiming tooShort = iwdgTimingFor(0);
    EXPECT_EQ(tooShort.prescalerCode, 0u);
    EXPECT_EQ(tooShort.reload, 0u);
    EXPECT_EQ(tooShort.timeoutUs, 125u);
    EXPECT_FALSE(tooShort.exact);
    EXPECT_EQ(iwdgTimingFor(50, 40'000).reload, 499u);  // a measured LSI frequency
}

// ============================================================================ GPIO / NVIC
TEST(Gpio, Usart1OnPa9Pa10KeepsTheDebugPins) {
    GpioRegs a{};
    a.MODER = 0xA800'0000u;  // GPIOA reset: PA13/14/15 in AF (SWD/JTAG)
    a.OSPEEDR = 0x0C00'0000u;
    a.PUPDR = 0x6400'0000u;
    configureUsart1PinsPA9PA10(a);
    EXPECT_EQ(a.MODER, 0xA828'0000u);    // pins 9, 10: 10 (AF)
    EXPECT_EQ(a.AFR[1], 0x0000'0770u);   // AF7 for pins 9 and 10
    EXPECT_EQ(a.AFR[0], 0u);
    EXPECT_EQ(a.OSPEEDR, 0x0C3C'0000u);  // very high speed on 9, 10
    EXPECT_EQ(a.PUPDR, 0x6410'0000u);    // pull-up on PA10 (RX)
    EXPECT_EQ(a.OTYPER, 0u);             // push-pull
}

TEST(Gpio, Can1OnPb8Pb9) {
    GpioRegs b{};
    b.MODER = 0x0000'0280u;  // GPIOB reset: PB3/PB4 in AF
    b.OSPEEDR = 0x0000'00C0u;
    b.PUPDR = 0x0000'0100u;
    configureCan1PinsPB8PB9(b);
    EXPECT_EQ(b.MODER, 0x000A'0280u);
    EXPECT_EQ(b.AFR[1], 0x0000'0099u);  // AF9 for pins 8 and 9
    EXPECT_EQ(b.OSPEEDR, 0x000F'00C0u);
    EXPECT_EQ(b.PUPDR, 0x0001'0100u);   // pull-up on PB8 (RX)

    GpioRegs a{};
    configureCan1PinsPA11PA12(a);
    EXPECT_EQ(a.MODER, 0x0280'0000u);
    EXPECT_EQ(a.AFR[1], 0x0009'9000u);
}

TEST(Nvic, EnableSetsPriorityByteAndTheIserBit) {
    NvicRegs n{};
    enableIrq(n, irqn::kCan1Rx0, 5);
    enableIrq(n, irqn::kUsart1, 15);
    EXPECT_EQ(n.ISER[0], 1u << 20);
    EXPECT_EQ(n.ISER[1], 1u << 5);  // IRQ 37
    EXPECT_EQ(n.IP[20], 0x50u);
    EXPECT_EQ(n.IP[37], 0xF0u);
    disableIrq(n, irqn::kCan1Sce);
    EXPECT_EQ(n.ICER[0], 1u << 22);
}

}  // namespace
