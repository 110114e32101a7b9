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
