// STM32F4 drivers against register fakes: plain structs in RAM with the real layout. A fake has
// no hardware behind it, so a flag the driver waits for is either pre-set by the test or never set;
// every expected register value below is written out in full, as RM0090 defines it.
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <initializer_list>
#include <utility>
#include <vector>

#include "fsmc/can/protocol.hpp"
#include "fsmc/hal/stm32f4/bxcan.hpp"
#include "fsmc/hal/stm32f2/clock_plan.hpp"
#include "fsmc/hal/stm32f4/clock.hpp"
#include "fsmc/hal/stm32f4/gpio.hpp"
#include "fsmc/hal/stm32f4/iwdg.hpp"
#include "fsmc/hal/stm32f4/nvic.hpp"
#include "fsmc/hal/stm32f4/registers.hpp"
#include "fsmc/hal/stm32f4/systick.hpp"
#include "fsmc/hal/stm32f4/usart.hpp"

namespace {

using namespace fsmc::hal::stm32f4;
using fsmc::hal::CanFrame;
using fsmc::hal::IoResult;

// The flight controller's receive identifiers (docs/can-protocol.md): ARM_CMD, ATTITUDE, RATES, SETPOINT.
constexpr std::array<std::uint32_t, 4> kFcRxIds{0x080, 0x110, 0x111, 0x120};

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

// ============================================================================ bxCAN
CanRegs canAtReset() {
    CanRegs c{};
    c.MCR = CanRegs::MCR_RESET_VALUE;  // SLEEP | DBF
    c.MSR = 0x0000'0C02u;              // SLAK, SAMP, RX
    c.TSR = 0x1C00'0000u;              // three empty mailboxes
    c.BTR = 0x0123'0000u;
    c.FMR = CanRegs::FMR_RESET_VALUE;
    return c;
}

BxCanConfig fcConfig() {
    BxCanConfig cfg;
    cfg.acceptIds = kFcRxIds;
    return cfg;
}

TEST(BxCan, InitEntersInitModeSetsMcrAndExactBtrThenStartLeaves) {
    CanRegs regs = canAtReset();
    regs.MSR = CanRegs::MSR_INAK;  // the controller acknowledges initialisation mode
    BxCan can(regs);
    ASSERT_EQ(can.init(fcConfig()), CanInitResult::Ok);
    // SLEEP cleared; INRQ | ABOM (6) | DBF (16); TXFP = NART = RFLM = TTCM = AWUM = 0.
    EXPECT_EQ(regs.MCR, 0x0001'0041u);
    // SJW = 1 (00 << 24), TS2 = 2 (001 << 20), TS1 = 11 (1010 << 16), BRP = 3 (2): 1 Mbit/s at 42 MHz.
    EXPECT_EQ(regs.BTR, 0x001A'0002u);
    EXPECT_EQ(regs.IER, 0u);

    regs.MSR = 0;  // INAK cleared: 11 recessive bits seen, normal mode
    ASSERT_EQ(can.start(), CanInitResult::Ok);
    EXPECT_EQ(regs.MCR, 0x0001'0040u);  // INRQ cleared
    // FMPIE0 (1) | FOVIE0 (3) | EWGIE (8) | EPVIE (9) | BOFIE (10) | ERRIE (15).
    EXPECT_EQ(regs.IER, 0x0000'870Au);
}

TEST(BxCan, TestModesAndTransmitOrder) {
    CanRegs regs = canAtReset();
    regs.MSR = CanRegs::MSR_INAK;
    BxCan can(regs);
    BxCanConfig cfg = fcConfig();
    cfg.loopback = true;
    cfg.silent = true;
    cfg.transmitInRequestOrder = true;
    ASSERT_EQ(can.init(cfg), CanInitResult::Ok);
    EXPECT_EQ(regs.BTR, 0xC01A'0002u);
    EXPECT_EQ(regs.MCR, 0x0001'0045u);  // ... | TXFP (2)
}

TEST(BxCan, EnterInitTimesOutWhenInakNeverComes) {
    CanRegs regs = canAtReset();
    regs.MSR = 0;
    BxCan can(regs);
    BxCanConfig cfg = fcConfig();
    cfg.spinLimit = 100;
    EXPECT_EQ(can.init(cfg), CanInitResult::EnterInitTimeout);
    EXPECT_EQ(regs.MCR, 0x0001'0001u);  // INRQ requested, SLEEP cleared; nothing else written
    EXPECT_EQ(regs.BTR, 0x0123'0000u);
    EXPECT_EQ(regs.FMR, CanRegs::FMR_RESET_VALUE);

    regs.MSR = CanRegs::MSR_INAK | CanRegs::MSR_SLAK;  // still asleep: not yet in init mode
    EXPECT_EQ(can.init(cfg), CanInitResult::EnterInitTimeout);
}

TEST(BxCan, StartTimesOutWhenInakStaysSet) {
    CanRegs regs = canAtReset();
    regs.MSR = CanRegs::MSR_INAK;
    BxCan can(regs);
    ASSERT_EQ(can.init(fcConfig()), CanInitResult::Ok);
    EXPECT_EQ(can.start(1000), CanInitResult::LeaveInitTimeout);  // e.g. RX held dominant
    EXPECT_EQ(regs.IER, 0u);
}

TEST(BxCan, RejectsBadConfigurationBeforeTouchingHardware) {
    CanRegs regs = canAtReset();
    regs.MSR = CanRegs::MSR_INAK;
    BxCan can(regs);
    BxCanConfig cfg;
    cfg.timing = BxCanBitTiming{3, 11, 2, 3};  // SJW > TS2
    EXPECT_EQ(can.init(cfg), CanInitResult::InvalidTiming);
    const std::array<std::uint32_t, 2> badId{0x100, 0x800};
    cfg = BxCanConfig{};
    cfg.acceptIds = badId;
    EXPECT_EQ(can.init(cfg), CanInitResult::InvalidFilterId);
    std::array<std::uint32_t, 57> many{};  // 15 banks of four
    for (std::size_t i = 0; i < many.size(); ++i) many[i] = static_cast<std::uint32_t>(i);
    cfg.acceptIds = many;
    EXPECT_EQ(can.init(cfg), CanInitResult::TooManyFilters);
    EXPECT_EQ(regs.MCR, CanRegs::MCR_RESET_VALUE);
    std::array<std::uint32_t, 56> fits{};
    cfg.acceptIds = fits;
    EXPECT_EQ(can.init(cfg), CanInitResult::Ok);
    EXPECT_EQ(regs.FA1R, 0x3FFFu);
}

TEST(BxCan, ProtocolIdsIn16BitListModeFillOneBank) {
    CanRegs regs = canAtReset();
    regs.MSR = CanRegs::MSR_INAK;
    regs.FS1R = 0x0FFF'FFFFu;   // left-over configuration the driver must override for bank 0
    regs.FFA1R = 0x0FFF'FFFFu;
    regs.FA1R = 0x0FFF'FFFFu;   // CAN1's banks 0..13 are deactivated; CAN2's 14..27 untouched
    BxCan can(regs);
    ASSERT_EQ(can.init(fcConfig()), CanInitResult::Ok);
    // 16-bit words: STID << 5, RTR = IDE = 0. Filter n in FR1[15:0], n+1 in FR1[31:16],
    // n+2 in FR2[15:0], n+3 in FR2[31:16] (RM0090 figure 342).
    EXPECT_EQ(regs.filter[0].FR1, 0x2200'1000u);  // 0x110 << 5 | 0x080 << 5
    EXPECT_EQ(regs.filter[0].FR2, 0x2400'2220u);  // 0x120 << 5 | 0x111 << 5
    EXPECT_EQ(regs.FM1R, 0x0000'0001u);   // bank 0: identifier list
    EXPECT_EQ(regs.FS1R, 0x0FFF'FFFEu);   // bank 0: dual 16-bit
    EXPECT_EQ(regs.FFA1R, 0x0FFF'FFFEu);  // bank 0: FIFO 0
    EXPECT_EQ(regs.FA1R, 0x0FFF'C001u);   // only bank 0 of CAN1 active
    EXPECT_EQ(regs.FMR, 0x2A1C'0E00u);    // FINIT cleared, CAN2SB = 14 kept
}

TEST(BxCan, ProtocolIdsIn32BitListModeUseTwoBanks) {
    CanRegs regs = canAtReset();
    regs.MSR = CanRegs::MSR_INAK;
    BxCan can(regs);
    BxCanConfig cfg = fcConfig();
    cfg.scale = FilterScale::List32;
    ASSERT_EQ(can.init(cfg), CanInitResult::Ok);
    EXPECT_EQ(regs.filter[0].FR1, 0x1000'0000u);  // 0x080 << 21
    EXPECT_EQ(regs.filter[0].FR2, 0x2200'0000u);  // 0x110 << 21
    EXPECT_EQ(regs.filter[1].FR1, 0x2220'0000u);  // 0x111 << 21
    EXPECT_EQ(regs.filter[1].FR2, 0x2400'0000u);  // 0x120 << 21
    EXPECT_EQ(regs.FS1R, 0x3u);
    EXPECT_EQ(regs.FM1R, 0x3u);
    EXPECT_EQ(regs.FFA1R, 0x0u);
    EXPECT_EQ(regs.FA1R, 0x3u);
}

TEST(BxCan, OddListIsPaddedAndMasksFollow) {
    CanRegs regs = canAtReset();
    regs.MSR = CanRegs::MSR_INAK;
    BxCan can(regs);
    const std::array<std::uint32_t, 5> ids{0x080, 0x110, 0x111, 0x120, 0x7FF};
    const std::array<fsmc::hal::IdFilter, 1> masks{{{0x300, 0x7F0, false}}};  // 0x300..0x30F
    BxCanConfig cfg;
    cfg.acceptIds = ids;
    cfg.acceptFilters = masks;
    ASSERT_EQ(can.init(cfg), CanInitResult::Ok);
    EXPECT_EQ(regs.filter[1].FR1, 0xFFE0'FFE0u);  // 0x7FF << 5 in all four slots
    EXPECT_EQ(regs.filter[1].FR2, 0xFFE0'FFE0u);
    // Mask bank: mask = (0x7F0 << 5) | RTR | IDE = 0xFE18, id = 0x300 << 5 = 0x6000.
    EXPECT_EQ(regs.filter[2].FR1, 0xFE18'6000u);
    EXPECT_EQ(regs.filter[2].FR2, 0xFE18'6000u);
    EXPECT_EQ(regs.FM1R, 0x3u);  // banks 0, 1 list; bank 2 mask
    EXPECT_EQ(regs.FS1R, 0x0u);
    EXPECT_EQ(regs.FA1R, 0x7u);
}

CanFrame frame(std::uint32_t id, std::uint8_t dlc, std::initializer_list<std::uint8_t> bytes, bool extended = false);

/// What the filter banks the driver programmed accept, as the hardware evaluates them (RM0090
/// §32.7.4): for each active bank of CAN1, its two 16-bit or one 32-bit identifier/mask or list
/// entries against the frame's identifier register image (STID/EXID, IDE, RTR = 0: data frames).
bool banksAccept(const CanRegs& regs, const CanFrame& f) {
    const std::uint32_t img32 = f.extended ? ((f.id << 3) | 0x4u) : (f.id << 21);
    const std::uint32_t img16 = f.extended ? (((f.id >> 18) << 5) | 0x8u | ((f.id >> 15) & 0x7u)) : (f.id << 5);
    for (std::uint32_t bank = 0; bank < 14; ++bank) {
        const std::uint32_t bit = 1u << bank;
        if ((regs.FA1R & bit) == 0) continue;
        const bool list = (regs.FM1R & bit) != 0, wide = (regs.FS1R & bit) != 0;
        const std::uint32_t r1 = regs.filter[bank].FR1, r2 = regs.filter[bank].FR2;
        if (wide) {
            if (list ? (img32 == r1 || img32 == r2) : ((img32 & r2) == (r1 & r2))) return true;
        } else if (list) {
            for (const std::uint32_t w : {r1 & 0xFFFFu, r1 >> 16, r2 & 0xFFFFu, r2 >> 16}) {
                if (img16 == w) return true;
            }
        } else {
            for (const std::uint32_t r : {r1, r2}) {
                const std::uint32_t id = r & 0xFFFFu, mask = r >> 16;
                if ((img16 & mask) == (id & mask)) return true;
            }
        }
    }
    return false;
}

TEST(BxCan, EachNodesFiltersFromTheProtocolTakeExactlyItsFrames) {
    // The receive lists every backend installs (fsmc/can/protocol.hpp), in the driver's banks:
    // every standard ID and a sample of extended ones are accepted exactly when the list says.
    for (const auto filters : {std::span<const fsmc::hal::IdFilter>(fsmc::can::kFcNodeFilters),
                               std::span<const fsmc::hal::IdFilter>(fsmc::can::kVehicleNodeFilters)}) {
        CanRegs regs = canAtReset();
        regs.MSR = CanRegs::MSR_INAK;
        BxCan can(regs);
        BxCanConfig cfg;
        cfg.acceptFilters = filters;
        ASSERT_EQ(can.init(cfg), CanInitResult::Ok);
        EXPECT_EQ(regs.FA1R & 0x3FFFu, 0x3u);  // three standard filters: two banks of two
        int accepted = 0;
        for (std::uint32_t id = 0; id <= 0x7FF; ++id) {
            const CanFrame f = frame(id, 8, {});
            ASSERT_EQ(banksAccept(regs, f), fsmc::hal::accepted(filters, f)) << std::hex << id;
            accepted += banksAccept(regs, f) ? 1 : 0;
        }
        EXPECT_EQ(accepted, filters.data() == fsmc::can::kFcNodeFilters.data() ? 4 : 16 + 1 + 16);
        for (const std::uint32_t id : {0x110u, 0x100u, 0x1ABCDEu, 0x1FFFFFFFu}) {
            EXPECT_FALSE(banksAccept(regs, frame(id, 8, {}, true))) << std::hex << id;  // no extended frame
        }
    }
    // The FC's list: exactly ARM_CMD, ATTITUDE, RATES, SETPOINT.
    for (const std::uint32_t id : kFcRxIds) {
        EXPECT_TRUE(fsmc::hal::accepted(fsmc::can::kFcNodeFilters, frame(id, 8, {}))) << std::hex << id;
    }
}

TEST(BxCan, ExtendedFiltersTakeA32BitMaskBankEach) {
    CanRegs regs = canAtReset();
    regs.MSR = CanRegs::MSR_INAK;
    BxCan can(regs);
    const std::array<fsmc::hal::IdFilter, 3> filters{{{0x155, 0x7FF, false}, {0x1234500, 0x1FFFFF00, true},
                                                      {0x0FFFFFFF, 0x1FFFFFFF, true}}};
    BxCanConfig cfg;
    cfg.acceptFilters = filters;
    ASSERT_EQ(can.init(cfg), CanInitResult::Ok);
    // Bank 0: the standard filter twice (16-bit mask mode); banks 1, 2: 32-bit mask, EXID << 3 | IDE.
    EXPECT_EQ(regs.filter[1].FR1, (0x1234500u << 3) | 0x4u);
    EXPECT_EQ(regs.filter[1].FR2, (0x1FFFFF00u << 3) | 0x6u);
    EXPECT_EQ(regs.FS1R & 0x7u, 0x6u);
    EXPECT_EQ(regs.FM1R & 0x7u, 0x0u);
    EXPECT_EQ(regs.FA1R & 0x3FFFu, 0x7u);
    EXPECT_TRUE(banksAccept(regs, frame(0x12345AB, 8, {}, true)));
    EXPECT_FALSE(banksAccept(regs, frame(0x12346AB, 8, {}, true)));
    EXPECT_TRUE(banksAccept(regs, frame(0x0FFFFFFF, 8, {}, true)));
    EXPECT_FALSE(banksAccept(regs, frame(0x155, 8, {}, true)));  // an extended 0x155 is not the standard one
    EXPECT_TRUE(banksAccept(regs, frame(0x155, 8, {})));
    const std::array<fsmc::hal::IdFilter, 1> tooBig{{{0x20000000, 0x1FFFFFFF, true}}};
    cfg.acceptFilters = tooBig;
    EXPECT_EQ(can.init(cfg), CanInitResult::InvalidFilterId);
}

TEST(BxCan, EmptyListAcceptsEverything) {
    CanRegs regs = canAtReset();
    regs.MSR = CanRegs::MSR_INAK;
    regs.filter[0].FR1 = 0x1234u;
    regs.FM1R = 0x1u;
    BxCan can(regs);
    ASSERT_EQ(can.init(BxCanConfig{}), CanInitResult::Ok);
    EXPECT_EQ(regs.filter[0].FR1, 0u);
    EXPECT_EQ(regs.filter[0].FR2, 0u);
    EXPECT_EQ(regs.FS1R, 0x1u);  // 32-bit
    EXPECT_EQ(regs.FM1R, 0x0u);  // mask mode, mask 0
    EXPECT_EQ(regs.FA1R, 0x1u);
}

CanFrame frame(std::uint32_t id, std::uint8_t dlc, std::initializer_list<std::uint8_t> bytes, bool extended) {
    CanFrame f;
    f.id = id;
    f.extended = extended;
    f.dlc = dlc;
    std::size_t i = 0;
    for (const std::uint8_t b : bytes) f.data[i++] = b;
    return f;
}

TEST(BxCan, SendFillsTheFirstEmptyMailboxAndSetsTxrq) {
    CanRegs regs = canAtReset();
    regs.TSR = CanRegs::TSR_TME1 | CanRegs::TSR_TME2;  // mailbox 0 busy
    BxCan can(regs);
    const CanFrame f = frame(0x100, 8, {0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77, 0x88});
    ASSERT_EQ(can.send(f), IoResult::Done);
    EXPECT_EQ(regs.tx[1].TIR, 0x2000'0001u);   // STID 0x100 << 21, IDE = RTR = 0, TXRQ
    EXPECT_EQ(regs.tx[1].TDTR, 0x0000'0008u);  // DLC 8, TGT 0
    EXPECT_EQ(regs.tx[1].TDLR, 0x4433'2211u);  // byte 0 in bits 7:0
    EXPECT_EQ(regs.tx[1].TDHR, 0x8877'6655u);
    EXPECT_EQ(regs.tx[0].TIR, 0u);
    EXPECT_EQ(regs.tx[2].TIR, 0u);

    regs.TSR = CanRegs::TSR_TME2;
    const CanFrame ext = frame(0x1ABC'DE12, 3, {0xA1, 0xB2, 0xC3}, true);
    ASSERT_EQ(can.send(ext), IoResult::Done);
    EXPECT_EQ(regs.tx[2].TIR, 0xD5E6'F095u);  // EXID << 3 | IDE | TXRQ
    EXPECT_EQ(regs.tx[2].TDTR, 3u);
    EXPECT_EQ(regs.tx[2].TDLR, 0x00C3'B2A1u);
    EXPECT_EQ(regs.tx[2].TDHR, 0u);
    EXPECT_EQ(can.counters().txFrames, 2u);
}

TEST(BxCan, WouldBlockWithAllThreeMailboxesBusy) {
    CanRegs regs = canAtReset();
    regs.TSR = 0;
    BxCan can(regs);
    EXPECT_EQ(can.send(frame(0x100, 1, {1})), IoResult::WouldBlock);
    EXPECT_EQ(regs.tx[0].TIR, 0u);
    EXPECT_EQ(regs.tx[1].TIR, 0u);
    EXPECT_EQ(regs.tx[2].TIR, 0u);
    EXPECT_EQ(can.counters().txWouldBlock, 1u);
    EXPECT_EQ(can.counters().txFrames, 0u);
}

TEST(BxCan, InvalidFrameIsAnError) {
    CanRegs regs = canAtReset();
    BxCan can(regs);
    EXPECT_EQ(can.send(frame(0x800, 1, {1})), IoResult::Error);
    EXPECT_EQ(can.send(frame(0x100, 9, {})), IoResult::Error);
    EXPECT_EQ(regs.tx[0].TIR, 0u);
    EXPECT_EQ(can.counters().txErrors, 2u);
}

TEST(BxCan, RxInterruptReadsFifoMailboxIntoRingAndReleasesIt) {
    CanRegs regs = canAtReset();
    BxCan can(regs);
    regs.rx[0].RIR = 0x2200'0000u;   // STID 0x110
    regs.rx[0].RDTR = 0x1234'0108u;  // TIME 0x1234, FMI 1, DLC 8
    regs.rx[0].RDLR = 0x0403'0201u;
    regs.rx[0].RDHR = 0x0807'0605u;
    regs.RF0R = 1;  // FMP0 = 1
    can.onRxFifo0Interrupt();
    EXPECT_EQ(regs.RF0R, 0x20u);  // RFOM0 written, nothing else

    CanFrame got;
    ASSERT_EQ(can.receive(got), IoResult::Done);
    EXPECT_EQ(got, frame(0x110, 8, {1, 2, 3, 4, 5, 6, 7, 8}));
    EXPECT_EQ(got.timestampUs, 0u);
    EXPECT_EQ(can.receive(got), IoResult::WouldBlock);
    EXPECT_EQ(can.counters().rxFrames, 1u);
}

TEST(BxCan, RxIgnoresBytesPastDlcAndClampsDlc) {
    CanRegs regs = canAtReset();
    BxCan can(regs);
    regs.rx[0].RIR = 0x1000'0000u;  // 0x080
    regs.rx[0].RDTR = 2;
    regs.rx[0].RDLR = 0xFFFF'0201u;
    regs.rx[0].RDHR = 0xFFFF'FFFFu;
    regs.RF0R = 1;
    can.onRxFifo0Interrupt();
    regs.rx[0].RDTR = 0xF;  // DLC 9..15 means 8 bytes on classic CAN
    regs.RF0R = 1;
    can.onRxFifo0Interrupt();
    CanFrame got;
    ASSERT_EQ(can.receive(got), IoResult::Done);
    EXPECT_EQ(got, frame(0x080, 2, {1, 2}));
    ASSERT_EQ(can.receive(got), IoResult::Done);
    EXPECT_EQ(got.dlc, 8);
    EXPECT_EQ(got.data[7], 0xFF);
}

TEST(BxCan, FramesRoundTripExactlyThroughTheMailboxLayout) {
    const std::array<CanFrame, 6> frames{
        frame(0x100, 8, {0x01, 0x80, 0xFF, 0x7F, 0x00, 0x55, 0xA5, 0x3C}),
        frame(0x110, 0, {}),
        frame(0x111, 5, {9, 8, 7, 6, 5}),
        frame(0x7FF, 1, {0xEE}),
        frame(0x000, 8, {1, 2, 3, 4, 5, 6, 7, 8}),
        frame(0x1FFF'FFFF, 4, {0xDE, 0xAD, 0xBE, 0xEF}, true),
    };
    CanRegs regs = canAtReset();
    BxCan can(regs);
    for (const CanFrame& f : frames) {
        regs.TSR = CanRegs::TSR_TME0;
        ASSERT_EQ(can.send(f), IoResult::Done);
        // The wire: RIxR has TIxR's layout without TXRQ; DLC/data registers likewise.
        regs.rx[0].RIR = regs.tx[0].TIR & ~CanRegs::TIR_TXRQ;
        regs.rx[0].RDTR = regs.tx[0].TDTR;
        regs.rx[0].RDLR = regs.tx[0].TDLR;
        regs.rx[0].RDHR = regs.tx[0].TDHR;
        regs.RF0R = 1;
        can.onRxFifo0Interrupt();
        CanFrame got;
        ASSERT_EQ(can.receive(got), IoResult::Done);
        EXPECT_EQ(got, f) << "id 0x" << std::hex << f.id;
        EXPECT_EQ(got.extended, f.extended);
    }
    EXPECT_EQ(can.counters().txFrames, frames.size());
    EXPECT_EQ(can.counters().rxFrames, frames.size());
}

TEST(BxCan, HardwareFifoOverrunIsCountedAndCleared) {
    CanRegs regs = canAtReset();
    BxCan can(regs);
    regs.rx[0].RIR = 0x2220'0000u;  // 0x111
    regs.rx[0].RDTR = 1;
    regs.RF0R = CanRegs::RFR_FOVR | CanRegs::RFR_FULL | 3u;
    can.onRxFifo0Interrupt();
    EXPECT_EQ(regs.RF0R, 0x20u);  // last write: RFOM0 (FOVR0 | FULL0 cleared by writing 1 before)
    EXPECT_EQ(can.rxPending(), 3u);  // FMP0 = 3: three releases
    EXPECT_EQ(can.status().fifoOverruns, 1u);
    EXPECT_EQ(can.counters().rxOverflows, 1u);
}

TEST(BxCan, FullRingCountsRxOverflows) {
    CanRegs regs = canAtReset();
    BxCan can(regs);
    regs.rx[0].RIR = 0x2200'0000u;
    regs.rx[0].RDTR = 0;
    for (int i = 0; i < 11; ++i) {  // 33 frames into a ring of 32
        regs.RF0R = 3;
        can.onRxFifo0Interrupt();
    }
    EXPECT_EQ(can.rxPending(), BxCan::kRxRingSize);
    EXPECT_EQ(can.counters().rxOverflows, 1u);
    EXPECT_EQ(can.status().ringOverflows, 1u);
    EXPECT_EQ(can.status().fifoOverruns, 0u);
}

TEST(BxCan, RemoteFramesAreDroppedAndCounted) {
    CanRegs regs = canAtReset();
    BxCan can(regs);
    regs.rx[0].RIR = 0x2200'0000u | CanRegs::IR_RTR;
    regs.RF0R = 1;
    can.onRxFifo0Interrupt();
    CanFrame got;
    EXPECT_EQ(can.receive(got), IoResult::WouldBlock);
    EXPECT_EQ(regs.RF0R, 0x20u);
    EXPECT_EQ(can.counters().rxErrors, 1u);
}

TEST(BxCan, TimestampsFromTheGivenClock) {
    struct FixedClock final : fsmc::hal::Clock {
        std::uint64_t nowMicros() const noexcept override { return 123'456; }
    } clock;
    CanRegs regs = canAtReset();
    BxCan can(regs, &clock);
    regs.rx[0].RIR = 0x2200'0000u;
    regs.RF0R = 1;
    can.onRxFifo0Interrupt();
    CanFrame got;
    ASSERT_EQ(can.receive(got), IoResult::Done);
    EXPECT_EQ(got.timestampUs, 123'456u);
}

TEST(BxCan, BusOffEntriesAreCountedOncePerEntry) {
    CanRegs regs = canAtReset();
    BxCan can(regs);
    const std::uint32_t warning = CanRegs::ESR_EWGF | (96u << 16);
    const std::uint32_t busOff = CanRegs::ESR_BOFF | CanRegs::ESR_EPVF | CanRegs::ESR_EWGF | (255u << 16) |
                                 (3u << CanRegs::ESR_LEC_Pos);

    regs.ESR = warning;
    regs.MSR = CanRegs::MSR_ERRI;
    can.onStatusChangeErrorInterrupt();
    EXPECT_EQ(can.status().busOffEvents, 0u);

    regs.ESR = busOff;
    regs.MSR = 0;
    can.onStatusChangeErrorInterrupt();
    EXPECT_EQ(regs.MSR, CanRegs::MSR_ERRI);  // ERRI written back (rc_w1)
    EXPECT_EQ(can.status().busOffEvents, 1u);
    EXPECT_TRUE(can.status().busOff());
    EXPECT_TRUE(can.status().errorPassive());
    EXPECT_EQ(can.status().transmitErrorCount(), 255u);
    EXPECT_EQ(can.status().lastErrorCode(), 3u);  // form error

    can.onStatusChangeErrorInterrupt();  // still bus-off: not a new entry
    EXPECT_EQ(can.status().busOffEvents, 1u);

    regs.ESR = warning;  // recovered (ABOM), errors again: warning first
    can.onStatusChangeErrorInterrupt();
    EXPECT_FALSE(can.status().busOff());
    regs.ESR = busOff;
    can.onStatusChangeErrorInterrupt();
    EXPECT_EQ(can.status().busOffEvents, 2u);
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
