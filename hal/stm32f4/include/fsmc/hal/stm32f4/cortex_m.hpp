// The three core instructions the board's superloop needs around its interrupts (ARMv7-M ARM
// B5.2): PRIMASK set/clear (CPSID i / CPSIE i) and WFI. Off ARM (the host tests) they do nothing.
//
// Sleeping without losing a wake-up: with PRIMASK set, check the condition, then WFI. WFI still
// wakes on an interrupt that PRIMASK keeps from being taken (B1.5.19); it is taken when PRIMASK
// is cleared again. An interrupt between the check and the WFI therefore ends the WFI at once.
#pragma once

namespace fsmc::hal::stm32f4 {

/// CPSID i: no interrupt is taken until unmaskInterrupts() (they stay pending).
inline void maskInterrupts() noexcept {
#if defined(__arm__)
    asm volatile("cpsid i" ::: "memory");
#endif
}

/// CPSIE i: pending interrupts are taken from the next instruction on.
inline void unmaskInterrupts() noexcept {
#if defined(__arm__)
    asm volatile("cpsie i" ::: "memory");
#endif
}

/// WFI: the core sleeps until an interrupt is pending (taken or, with PRIMASK set, not).
inline void waitForInterrupt() noexcept {
#if defined(__arm__)
    asm volatile("dsb\n\twfi" ::: "memory");
#endif
}

}  // namespace fsmc::hal::stm32f4
