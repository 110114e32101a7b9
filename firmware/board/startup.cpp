// Start-up code of the STM32 boards: the vector table, Reset_Handler (the FPU on where the core
// has one: __ARM_FP, the Cortex-M4F; the Cortex-M3 has none; .data copied, .bss zeroed,
// constructors run, main) and fault handlers that record what faulted.
#include <cstddef>
#include <cstdint>

extern "C" {
extern std::uint32_t _estack, _sidata, _sdata, _edata, _sbss, _ebss;
extern void (*__preinit_array_start[])();
extern void (*__preinit_array_end[])();
extern void (*__init_array_start[])();
extern void (*__init_array_end[])();
int appMain();  // firmware/board/main.cpp
[[noreturn]] void Reset_Handler();
void Default_Handler() noexcept;
void HardFault_Handler() noexcept;
}

namespace {

/// What the last fault was; survives a reset (.noinit) so the next boot can report it.
struct FaultRecord {
    std::uint32_t magic, vector, cfsr, hfsr, mmfar, bfar, pc, lr;
};
[[gnu::section(".noinit")]] volatile FaultRecord gFault;
constexpr std::uint32_t kFaultMagic = 0xFA017u;

#if defined(__ARM_FP)
/// CPACR: full access to CP10/CP11. In a function of its own that uses no float, so that no FP
/// register is touched (for instance saved in a prologue) before the FPU is on.
[[gnu::noinline]] void enableFpu() {
    volatile std::uint32_t& cpacr = *reinterpret_cast<volatile std::uint32_t*>(0xE000ED88u);
    cpacr = cpacr | (0xFu << 20);
    asm volatile("dsb\n isb" ::: "memory");
}
#endif

}  // namespace

extern "C" [[noreturn]] void Reset_Handler() {
#if defined(__ARM_FP)
    enableFpu();
#endif
    for (std::uint32_t *src = &_sidata, *dst = &_sdata; dst < &_edata;) *dst++ = *src++;
    for (std::uint32_t* dst = &_sbss; dst < &_ebss;) *dst++ = 0;
    for (auto f = __preinit_array_start; f < __preinit_array_end; ++f) (*f)();
    for (auto f = __init_array_start; f < __init_array_end; ++f) (*f)();
    (void)appMain();
    for (;;) {
    }
}

/// Any fault: record the vector and the fault status registers, then stop (the watchdog resets
/// the board; the emulator shows the PC).
extern "C" [[noreturn]] void recordFault(std::uint32_t vector, const std::uint32_t* frame) {
    gFault.magic = kFaultMagic;
    gFault.vector = vector;
    gFault.cfsr = *reinterpret_cast<volatile std::uint32_t*>(0xE000ED28u);
    gFault.hfsr = *reinterpret_cast<volatile std::uint32_t*>(0xE000ED2Cu);
    gFault.mmfar = *reinterpret_cast<volatile std::uint32_t*>(0xE000ED34u);
    gFault.bfar = *reinterpret_cast<volatile std::uint32_t*>(0xE000ED38u);
    gFault.pc = frame != nullptr ? frame[6] : 0;
    gFault.lr = frame != nullptr ? frame[5] : 0;
    for (;;) {
        asm volatile("bkpt 0x01");
    }
}

extern "C" [[gnu::naked]] void HardFault_Handler() noexcept {
    asm volatile(
        "tst lr, #4\n"
        "ite eq\n"
        "mrseq r1, msp\n"
        "mrsne r1, psp\n"
        "mov r0, #3\n"
        "b recordFault\n");
}

extern "C" void Default_Handler() noexcept {
    std::uint32_t ipsr = 0;
    asm volatile("mrs %0, ipsr" : "=r"(ipsr));
    recordFault(ipsr & 0x1FFu, nullptr);
}

extern "C" {
void NMI_Handler() noexcept __attribute__((weak, alias("Default_Handler")));
void MemManage_Handler() noexcept __attribute__((weak, alias("HardFault_Handler")));
void BusFault_Handler() noexcept __attribute__((weak, alias("HardFault_Handler")));
void UsageFault_Handler() noexcept __attribute__((weak, alias("HardFault_Handler")));
void SVC_Handler() noexcept __attribute__((weak, alias("Default_Handler")));
void DebugMon_Handler() noexcept __attribute__((weak, alias("Default_Handler")));
void PendSV_Handler() noexcept __attribute__((weak, alias("Default_Handler")));
void SysTick_Handler() noexcept __attribute__((weak, alias("Default_Handler")));
void CAN1_TX_IRQHandler() noexcept __attribute__((weak, alias("Default_Handler")));
void CAN1_RX0_IRQHandler() noexcept __attribute__((weak, alias("Default_Handler")));
void CAN1_SCE_IRQHandler() noexcept __attribute__((weak, alias("Default_Handler")));
void CAN2_TX_IRQHandler() noexcept __attribute__((weak, alias("Default_Handler")));
void CAN2_RX0_IRQHandler() noexcept __attribute__((weak, alias("Default_Handler")));
void CAN2_SCE_IRQHandler() noexcept __attribute__((weak, alias("Default_Handler")));
void USART1_IRQHandler() noexcept __attribute__((weak, alias("Default_Handler")));
void USART2_IRQHandler() noexcept __attribute__((weak, alias("Default_Handler")));
}

using Vector = void (*)();

/// 16 core vectors and the STM32F405's 82 interrupts; the ones the firmware uses are named.
[[gnu::section(".isr_vector"), gnu::used]] const Vector gVectors[16 + 82] = {
    reinterpret_cast<Vector>(&_estack),
    Reset_Handler,
    NMI_Handler,
    HardFault_Handler,
    MemManage_Handler,
    BusFault_Handler,
    UsageFault_Handler,
    nullptr, nullptr, nullptr, nullptr,
    SVC_Handler,
    DebugMon_Handler,
    nullptr,
    PendSV_Handler,
    SysTick_Handler,
    // IRQ 0..81
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,  // 0-4
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,  // 5-9
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,  // 10-14
    Default_Handler, Default_Handler, Default_Handler, Default_Handler,                   // 15-18
    CAN1_TX_IRQHandler,                                                                    // 19
    CAN1_RX0_IRQHandler,                                                                   // 20
    Default_Handler,                                                                       // 21 CAN1_RX1
    CAN1_SCE_IRQHandler,                                                                   // 22
    Default_Handler, Default_Handler, Default_Handler,                                     // 23-25
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,  // 26-30
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,  // 31-35
    Default_Handler,                                                                       // 36
    USART1_IRQHandler,                                                                     // 37
    USART2_IRQHandler,                                                                     // 38
    Default_Handler,                                                                       // 39
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,  // 40-44
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,  // 45-49
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,  // 50-54
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,  // 55-59
    Default_Handler, Default_Handler, Default_Handler,                                     // 60-62
    CAN2_TX_IRQHandler,                                                                    // 63
    CAN2_RX0_IRQHandler,                                                                   // 64
    Default_Handler,                                                                       // 65 CAN2_RX1
    CAN2_SCE_IRQHandler,                                                                   // 66
    Default_Handler, Default_Handler, Default_Handler,                                     // 67-69
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,  // 70-74
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,  // 75-79
    Default_Handler, Default_Handler,                                                      // 80-81
};

/// The firmware never returns from appMain, so destructors of static objects never run: nothing
/// is registered (newlib's atexit would allocate past 32 entries, and this image has no heap).
extern "C" int atexit(void (*)()) noexcept { return 0; }
extern "C" int __cxa_atexit(void (*)(void*), void*, void*) noexcept { return 0; }
void* __dso_handle = nullptr;

/// The HAL's interfaces have virtual destructors, whose "deleting" variants reference operator
/// delete. Nothing is ever allocated on this board (no operator new, no malloc: either fails the
/// link), so these never run; defining them keeps libstdc++'s versions, which call free(), out.
void operator delete(void*) noexcept {}
void operator delete(void*, std::size_t) noexcept {}
