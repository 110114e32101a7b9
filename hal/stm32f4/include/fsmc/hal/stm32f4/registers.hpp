// STM32F405 peripheral register layouts (RM0090 rev 19, ARMv7-M ARM for SysTick/NVIC).
//
// Each struct mirrors one peripheral's register block, member by member, as volatile 32-bit words;
// static_asserts pin every offset to the reference manual. Bit positions are static constexpr
// members named as in RM0090 (they do not change the layout).
//
// Nothing in this header touches a real address: the drivers take a reference to a struct, so host
// tests hand them a plain struct in RAM. The board's instances are in board.hpp (ARM only).
#pragma once

#include <cstddef>
#include <cstdint>

namespace fsmc::hal::stm32f4 {

// --- read-modify-write helpers (C++20 deprecates compound assignment on volatile) ---------------
// Templates: a register is a volatile word, or on the host a CanReg (below).
template <class Reg>
inline void setBits(Reg& reg, std::uint32_t mask) noexcept { reg = reg | mask; }
template <class Reg>
inline void clearBits(Reg& reg, std::uint32_t mask) noexcept { reg = reg & ~mask; }
template <class Reg>
inline void modifyBits(Reg& reg, std::uint32_t clearMask, std::uint32_t setMask) noexcept {
    reg = (reg & ~clearMask) | setMask;
}

#if defined(__arm__)
/// A bxCAN register on the board: a volatile word at its address.
using CanReg = volatile std::uint32_t;
#else
class CanReg;
/// Who sees the driver's writes to a bxCAN register block on the host: the register-level model
/// of the peripheral (a plain register fake has none). `written` is called after every store
/// with the value the register held before it; the model then gives the register the value the
/// hardware would (rc_w1 bits cleared, TXRQ taken, RFOM releasing the output mailbox).
class CanRegisterObserver {
public:
    virtual void written(CanReg& reg, std::uint32_t previous) noexcept = 0;

protected:
    ~CanRegisterObserver() = default;
};

/// The register blocks that have an observer (a model attaches its block, and detaches it when it
/// goes): a store to a register inside [begin, end) is told to that block's observer. Host only,
/// one thread.
struct CanRegisterHookEntry {
    const void* begin = nullptr;
    const void* end = nullptr;
    CanRegisterObserver* observer = nullptr;
};
struct CanRegisterHooks {
    using Entry = CanRegisterHookEntry;
    static constexpr int kMax = 4;
    static inline Entry entries[kMax]{};  // NOLINT(cppcoreguidelines-avoid-c-arrays)
    static inline int count = 0;

    static bool attach(const void* begin, const void* end, CanRegisterObserver* o) noexcept {
        if (count == kMax) return false;
        entries[count++] = Entry{begin, end, o};
        return true;
    }
    static void detach(CanRegisterObserver* o) noexcept {
        int k = 0;
        for (int i = 0; i < count; ++i) {
            if (entries[i].observer != o) entries[k++] = entries[i];
        }
        count = k;
    }
    static CanRegisterObserver* find(const void* p) noexcept {
        for (int i = 0; i < count; ++i) {
            if (p >= entries[i].begin && p < entries[i].end) return entries[i].observer;
        }
        return nullptr;
    }
};

/// A bxCAN register on the host: a 32-bit word (the layout stays RM0090's) whose stores are told
/// to the observer of its block (CanRegisterHooks), so that a model behind the same struct reacts
/// to the driver's writes as the peripheral does. Reads are plain (bxCAN has no read side
/// effects). The driver's source is the same on the board and here.
class CanReg {
public:
    constexpr CanReg() noexcept = default;
    constexpr CanReg(const CanReg& other) noexcept = default;
    CanReg& operator=(const CanReg& other) noexcept { return *this = other.value_; }  // NOLINT(cert-oop54-cpp)
    CanReg& operator=(std::uint32_t v) noexcept {
        const std::uint32_t previous = value_;
        value_ = v;
        if (CanRegisterHooks::count != 0) {
            if (CanRegisterObserver* o = CanRegisterHooks::find(this)) o->written(*this, previous);
        }
        return *this;
    }
    constexpr operator std::uint32_t() const noexcept { return value_; }  // NOLINT(google-explicit-constructor)
    /// The model's own store: no observer call.
    constexpr void set(std::uint32_t v) noexcept { value_ = v; }

private:
    std::uint32_t value_ = 0;
};
static_assert(sizeof(CanReg) == 4);
#endif

/// Base addresses (RM0090 table 1, ARMv7-M ARM B3.2/B3.3).
namespace addr {
inline constexpr std::uintptr_t kRcc = 0x4002'3800u;
inline constexpr std::uintptr_t kFlash = 0x4002'3C00u;
inline constexpr std::uintptr_t kUsart1 = 0x4001'1000u;
inline constexpr std::uintptr_t kUsart2 = 0x4000'4400u;
inline constexpr std::uintptr_t kCan1 = 0x4000'6400u;
inline constexpr std::uintptr_t kCan2 = 0x4000'6800u;
inline constexpr std::uintptr_t kIwdg = 0x4000'3000u;
inline constexpr std::uintptr_t kGpioA = 0x4002'0000u;
inline constexpr std::uintptr_t kGpioB = 0x4002'0400u;
inline constexpr std::uintptr_t kSysTick = 0xE000'E010u;
inline constexpr std::uintptr_t kNvic = 0xE000'E100u;
}  // namespace addr

// ------------------------------------------------------------------------------------------------
/// Reset and clock control (RM0090 §7.3).
struct RccRegs {
    volatile std::uint32_t CR;            // 0x00
    volatile std::uint32_t PLLCFGR;       // 0x04
    volatile std::uint32_t CFGR;          // 0x08
    volatile std::uint32_t CIR;           // 0x0C
    volatile std::uint32_t AHB1RSTR;      // 0x10
    volatile std::uint32_t AHB2RSTR;      // 0x14
    volatile std::uint32_t AHB3RSTR;      // 0x18
    volatile std::uint32_t reserved0;     // 0x1C
    volatile std::uint32_t APB1RSTR;      // 0x20
    volatile std::uint32_t APB2RSTR;      // 0x24
    volatile std::uint32_t reserved1[2];  // 0x28
    volatile std::uint32_t AHB1ENR;       // 0x30
    volatile std::uint32_t AHB2ENR;       // 0x34
    volatile std::uint32_t AHB3ENR;       // 0x38
    volatile std::uint32_t reserved2;     // 0x3C
    volatile std::uint32_t APB1ENR;       // 0x40
    volatile std::uint32_t APB2ENR;       // 0x44
    volatile std::uint32_t reserved3[2];  // 0x48
    volatile std::uint32_t AHB1LPENR;     // 0x50
    volatile std::uint32_t AHB2LPENR;     // 0x54
    volatile std::uint32_t AHB3LPENR;     // 0x58
    volatile std::uint32_t reserved4;     // 0x5C
    volatile std::uint32_t APB1LPENR;     // 0x60
    volatile std::uint32_t APB2LPENR;     // 0x64
    volatile std::uint32_t reserved5[2];  // 0x68
    volatile std::uint32_t BDCR;          // 0x70
    volatile std::uint32_t CSR;           // 0x74
    volatile std::uint32_t reserved6[2];  // 0x78
    volatile std::uint32_t SSCGR;         // 0x80
    volatile std::uint32_t PLLI2SCFGR;    // 0x84

    // CR
    static constexpr std::uint32_t CR_HSION = 1u << 0;
    static constexpr std::uint32_t CR_HSIRDY = 1u << 1;
    static constexpr std::uint32_t CR_HSEON = 1u << 16;
    static constexpr std::uint32_t CR_HSERDY = 1u << 17;
    static constexpr std::uint32_t CR_HSEBYP = 1u << 18;
    static constexpr std::uint32_t CR_CSSON = 1u << 19;
    static constexpr std::uint32_t CR_PLLON = 1u << 24;
    static constexpr std::uint32_t CR_PLLRDY = 1u << 25;
    // PLLCFGR: M[5:0], N[14:6], P[17:16] (00 = /2), SRC bit 22 (1 = HSE), Q[27:24]
    static constexpr unsigned PLLCFGR_PLLM_Pos = 0;
    static constexpr unsigned PLLCFGR_PLLN_Pos = 6;
    static constexpr unsigned PLLCFGR_PLLP_Pos = 16;
    static constexpr unsigned PLLCFGR_PLLQ_Pos = 24;
    static constexpr std::uint32_t PLLCFGR_PLLM_Msk = 0x3Fu << PLLCFGR_PLLM_Pos;
    static constexpr std::uint32_t PLLCFGR_PLLN_Msk = 0x1FFu << PLLCFGR_PLLN_Pos;
    static constexpr std::uint32_t PLLCFGR_PLLP_Msk = 0x3u << PLLCFGR_PLLP_Pos;
    static constexpr std::uint32_t PLLCFGR_PLLSRC_HSE = 1u << 22;
    static constexpr std::uint32_t PLLCFGR_PLLQ_Msk = 0xFu << PLLCFGR_PLLQ_Pos;
    static constexpr std::uint32_t PLLCFGR_RESET = 0x2400'3010u;
    // CFGR: SW[1:0], SWS[3:2], HPRE[7:4], PPRE1[12:10], PPRE2[15:13]
    static constexpr std::uint32_t CFGR_SW_Msk = 0x3u << 0;
    static constexpr std::uint32_t CFGR_SW_HSI = 0x0u << 0;
    static constexpr std::uint32_t CFGR_SW_HSE = 0x1u << 0;
    static constexpr std::uint32_t CFGR_SW_PLL = 0x2u << 0;
    static constexpr std::uint32_t CFGR_SWS_Msk = 0x3u << 2;
    static constexpr std::uint32_t CFGR_SWS_HSI = 0x0u << 2;
    static constexpr std::uint32_t CFGR_SWS_HSE = 0x1u << 2;
    static constexpr std::uint32_t CFGR_SWS_PLL = 0x2u << 2;
    static constexpr std::uint32_t CFGR_HPRE_Msk = 0xFu << 4;
    static constexpr std::uint32_t CFGR_HPRE_DIV1 = 0x0u << 4;
    static constexpr std::uint32_t CFGR_PPRE1_Msk = 0x7u << 10;
    static constexpr std::uint32_t CFGR_PPRE1_DIV1 = 0x0u << 10;
    static constexpr std::uint32_t CFGR_PPRE1_DIV2 = 0x4u << 10;
    static constexpr std::uint32_t CFGR_PPRE1_DIV4 = 0x5u << 10;
    static constexpr std::uint32_t CFGR_PPRE2_Msk = 0x7u << 13;
    static constexpr std::uint32_t CFGR_PPRE2_DIV1 = 0x0u << 13;
    static constexpr std::uint32_t CFGR_PPRE2_DIV2 = 0x4u << 13;
    // Clock enables
    static constexpr std::uint32_t AHB1ENR_GPIOAEN = 1u << 0;
    static constexpr std::uint32_t AHB1ENR_GPIOBEN = 1u << 1;
    static constexpr std::uint32_t APB1ENR_USART2EN = 1u << 17;
    static constexpr std::uint32_t APB1ENR_CAN1EN = 1u << 25;
    static constexpr std::uint32_t APB1ENR_CAN2EN = 1u << 26;
    static constexpr std::uint32_t APB1ENR_PWREN = 1u << 28;
    static constexpr std::uint32_t APB2ENR_USART1EN = 1u << 4;
    // CSR
    static constexpr std::uint32_t CSR_LSION = 1u << 0;
    static constexpr std::uint32_t CSR_LSIRDY = 1u << 1;
};
static_assert(offsetof(RccRegs, CR) == 0x00);
static_assert(offsetof(RccRegs, PLLCFGR) == 0x04);
static_assert(offsetof(RccRegs, CFGR) == 0x08);
static_assert(offsetof(RccRegs, CIR) == 0x0C);
static_assert(offsetof(RccRegs, APB1RSTR) == 0x20);
static_assert(offsetof(RccRegs, AHB1ENR) == 0x30);
static_assert(offsetof(RccRegs, APB1ENR) == 0x40);
static_assert(offsetof(RccRegs, APB2ENR) == 0x44);
static_assert(offsetof(RccRegs, AHB1LPENR) == 0x50);
static_assert(offsetof(RccRegs, APB1LPENR) == 0x60);
static_assert(offsetof(RccRegs, BDCR) == 0x70);
static_assert(offsetof(RccRegs, CSR) == 0x74);
static_assert(offsetof(RccRegs, SSCGR) == 0x80);
static_assert(offsetof(RccRegs, PLLI2SCFGR) == 0x84);

// ------------------------------------------------------------------------------------------------
/// Flash interface (RM0090 §3.9).
struct FlashRegs {
    volatile std::uint32_t ACR;      // 0x00
    volatile std::uint32_t KEYR;     // 0x04
    volatile std::uint32_t OPTKEYR;  // 0x08
    volatile std::uint32_t SR;       // 0x0C
    volatile std::uint32_t CR;       // 0x10
    volatile std::uint32_t OPTCR;    // 0x14

    static constexpr std::uint32_t ACR_LATENCY_Msk = 0x7u << 0;  // 3 bits on the F405/F407
    static constexpr std::uint32_t ACR_PRFTEN = 1u << 8;
    static constexpr std::uint32_t ACR_ICEN = 1u << 9;
    static constexpr std::uint32_t ACR_DCEN = 1u << 10;
    static constexpr std::uint32_t ACR_ICRST = 1u << 11;
    static constexpr std::uint32_t ACR_DCRST = 1u << 12;
};
static_assert(offsetof(FlashRegs, ACR) == 0x00);
static_assert(offsetof(FlashRegs, SR) == 0x0C);
static_assert(offsetof(FlashRegs, OPTCR) == 0x14);

// ------------------------------------------------------------------------------------------------
/// USART (RM0090 §30.6).
struct UsartRegs {
    volatile std::uint32_t SR;    // 0x00
    volatile std::uint32_t DR;    // 0x04
    volatile std::uint32_t BRR;   // 0x08
    volatile std::uint32_t CR1;   // 0x0C
    volatile std::uint32_t CR2;   // 0x10
    volatile std::uint32_t CR3;   // 0x14
    volatile std::uint32_t GTPR;  // 0x18

    static constexpr std::uint32_t SR_PE = 1u << 0;
    static constexpr std::uint32_t SR_FE = 1u << 1;
    static constexpr std::uint32_t SR_NF = 1u << 2;
    static constexpr std::uint32_t SR_ORE = 1u << 3;
    static constexpr std::uint32_t SR_IDLE = 1u << 4;
    static constexpr std::uint32_t SR_RXNE = 1u << 5;
    static constexpr std::uint32_t SR_TC = 1u << 6;
    static constexpr std::uint32_t SR_TXE = 1u << 7;
    static constexpr std::uint32_t CR1_RE = 1u << 2;
    static constexpr std::uint32_t CR1_TE = 1u << 3;
    static constexpr std::uint32_t CR1_IDLEIE = 1u << 4;
    static constexpr std::uint32_t CR1_RXNEIE = 1u << 5;
    static constexpr std::uint32_t CR1_TCIE = 1u << 6;
    static constexpr std::uint32_t CR1_TXEIE = 1u << 7;
    static constexpr std::uint32_t CR1_PCE = 1u << 10;
    static constexpr std::uint32_t CR1_M = 1u << 12;
    static constexpr std::uint32_t CR1_UE = 1u << 13;
    static constexpr std::uint32_t CR1_OVER8 = 1u << 15;
    static constexpr std::uint32_t CR2_STOP_Msk = 0x3u << 12;  // 00 = 1 stop bit
};
static_assert(offsetof(UsartRegs, SR) == 0x00);
static_assert(offsetof(UsartRegs, DR) == 0x04);
static_assert(offsetof(UsartRegs, BRR) == 0x08);
static_assert(offsetof(UsartRegs, CR1) == 0x0C);
static_assert(offsetof(UsartRegs, CR2) == 0x10);
static_assert(offsetof(UsartRegs, CR3) == 0x14);
static_assert(offsetof(UsartRegs, GTPR) == 0x18);

// ------------------------------------------------------------------------------------------------
/// bxCAN (RM0090 §32.9).
struct CanTxMailbox {
    CanReg TIR;   // identifier, IDE, RTR, TXRQ
    CanReg TDTR;  // DLC, TGT, TIME
    CanReg TDLR;  // data bytes 0..3 (byte 0 in bits 7:0)
    CanReg TDHR;  // data bytes 4..7
};
struct CanRxFifoMailbox {
    CanReg RIR;   // identifier, IDE, RTR
    CanReg RDTR;  // DLC, FMI, TIME
    CanReg RDLR;  // data bytes 0..3
    CanReg RDHR;  // data bytes 4..7
};
struct CanFilterBank {
    CanReg FR1;
    CanReg FR2;
};
static_assert(sizeof(CanTxMailbox) == 16 && sizeof(CanRxFifoMailbox) == 16 && sizeof(CanFilterBank) == 8);

struct CanRegs {
    CanReg MCR;             // 0x000
    CanReg MSR;             // 0x004
    CanReg TSR;             // 0x008
    CanReg RF0R;            // 0x00C
    CanReg RF1R;            // 0x010
    CanReg IER;             // 0x014
    CanReg ESR;             // 0x018
    CanReg BTR;             // 0x01C
    volatile std::uint32_t reserved0[88];   // 0x020..0x17F
    CanTxMailbox tx[3];                     // 0x180, 0x190, 0x1A0
    CanRxFifoMailbox rx[2];                 // 0x1B0 (FIFO0), 0x1C0 (FIFO1)
    volatile std::uint32_t reserved1[12];   // 0x1D0..0x1FF
    CanReg FMR;             // 0x200
    CanReg FM1R;            // 0x204
    volatile std::uint32_t reserved2;       // 0x208
    CanReg FS1R;            // 0x20C
    volatile std::uint32_t reserved3;       // 0x210
    CanReg FFA1R;           // 0x214
    volatile std::uint32_t reserved4;       // 0x218
    CanReg FA1R;            // 0x21C
    volatile std::uint32_t reserved5[8];    // 0x220..0x23F
    CanFilterBank filter[28];               // 0x240..0x31F (shared by CAN1 and CAN2)

    // MCR
    static constexpr std::uint32_t MCR_INRQ = 1u << 0;
    static constexpr std::uint32_t MCR_SLEEP = 1u << 1;
    static constexpr std::uint32_t MCR_TXFP = 1u << 2;
    static constexpr std::uint32_t MCR_RFLM = 1u << 3;
    static constexpr std::uint32_t MCR_NART = 1u << 4;
    static constexpr std::uint32_t MCR_AWUM = 1u << 5;
    static constexpr std::uint32_t MCR_ABOM = 1u << 6;
    static constexpr std::uint32_t MCR_TTCM = 1u << 7;
    static constexpr std::uint32_t MCR_RESET = 1u << 15;
    static constexpr std::uint32_t MCR_DBF = 1u << 16;
    static constexpr std::uint32_t MCR_RESET_VALUE = 0x0001'0002u;
    // MSR
    static constexpr std::uint32_t MSR_INAK = 1u << 0;
    static constexpr std::uint32_t MSR_SLAK = 1u << 1;
    static constexpr std::uint32_t MSR_ERRI = 1u << 2;  // rc_w1
    static constexpr std::uint32_t MSR_WKUI = 1u << 3;  // rc_w1
    static constexpr std::uint32_t MSR_SLAKI = 1u << 4; // rc_w1
    static constexpr std::uint32_t MSR_TXM = 1u << 8;   // transmitting
    static constexpr std::uint32_t MSR_RXM = 1u << 9;   // receiving
    static constexpr std::uint32_t MSR_SAMP = 1u << 10; // last sample point
    static constexpr std::uint32_t MSR_RX = 1u << 11;   // CAN RX pin level
    // TSR
    static constexpr std::uint32_t TSR_RQCP0 = 1u << 0;
    static constexpr std::uint32_t TSR_TXOK0 = 1u << 1;
    static constexpr std::uint32_t TSR_ALST0 = 1u << 2;
    static constexpr std::uint32_t TSR_TERR0 = 1u << 3;
    static constexpr std::uint32_t TSR_ABRQ0 = 1u << 7;
    /// Mailbox k's RQCP/TXOK/ALST/TERR/ABRQ are mailbox 0's shifted by 8 k.
    static constexpr unsigned TSR_MAILBOX_STRIDE = 8;
    static constexpr unsigned TSR_CODE_Pos = 24;  // CODE[25:24]: the next empty mailbox
    static constexpr std::uint32_t TSR_CODE_Msk = 0x3u << 24;
    static constexpr unsigned TSR_LOW_Pos = 29;   // LOW0..2 = bits 29..31: lowest-priority mailbox
    static constexpr unsigned TSR_TME_Pos = 26;  // TME0..2 = bits 26..28
    static constexpr std::uint32_t TSR_TME0 = 1u << 26;
    static constexpr std::uint32_t TSR_TME1 = 1u << 27;
    static constexpr std::uint32_t TSR_TME2 = 1u << 28;
    // RF0R
    static constexpr std::uint32_t RFR_FMP_Msk = 0x3u << 0;
    static constexpr std::uint32_t RFR_FULL = 1u << 3;  // rc_w1
    static constexpr std::uint32_t RFR_FOVR = 1u << 4;  // rc_w1
    static constexpr std::uint32_t RFR_RFOM = 1u << 5;  // set to release the output mailbox
    // IER
    static constexpr std::uint32_t IER_TMEIE = 1u << 0;
    static constexpr std::uint32_t IER_FMPIE0 = 1u << 1;
    static constexpr std::uint32_t IER_FFIE0 = 1u << 2;
    static constexpr std::uint32_t IER_FOVIE0 = 1u << 3;
    static constexpr std::uint32_t IER_FMPIE1 = 1u << 4;
    static constexpr std::uint32_t IER_FFIE1 = 1u << 5;
    static constexpr std::uint32_t IER_FOVIE1 = 1u << 6;
    static constexpr std::uint32_t IER_EWGIE = 1u << 8;
    static constexpr std::uint32_t IER_EPVIE = 1u << 9;
    static constexpr std::uint32_t IER_BOFIE = 1u << 10;
    static constexpr std::uint32_t IER_LECIE = 1u << 11;
    static constexpr std::uint32_t IER_ERRIE = 1u << 15;
    static constexpr std::uint32_t IER_WKUIE = 1u << 16;
    static constexpr std::uint32_t IER_SLKIE = 1u << 17;
    // ESR
    static constexpr std::uint32_t ESR_EWGF = 1u << 0;
    static constexpr std::uint32_t ESR_EPVF = 1u << 1;
    static constexpr std::uint32_t ESR_BOFF = 1u << 2;
    static constexpr unsigned ESR_LEC_Pos = 4;
    static constexpr std::uint32_t ESR_LEC_Msk = 0x7u << 4;
    static constexpr unsigned ESR_TEC_Pos = 16;
    static constexpr unsigned ESR_REC_Pos = 24;
    // BTR: BRP[9:0], TS1[19:16], TS2[22:20], SJW[25:24], LBKM 30, SILM 31 (fields hold value - 1)
    static constexpr unsigned BTR_BRP_Pos = 0;
    static constexpr unsigned BTR_TS1_Pos = 16;
    static constexpr unsigned BTR_TS2_Pos = 20;
    static constexpr unsigned BTR_SJW_Pos = 24;
    static constexpr std::uint32_t BTR_LBKM = 1u << 30;
    static constexpr std::uint32_t BTR_SILM = 1u << 31;
    // TIxR / RIxR
    static constexpr std::uint32_t TIR_TXRQ = 1u << 0;
    static constexpr std::uint32_t IR_RTR = 1u << 1;
    static constexpr std::uint32_t IR_IDE = 1u << 2;
    static constexpr unsigned IR_EXID_Pos = 3;   // 29-bit identifier in bits 31:3
    static constexpr unsigned IR_STID_Pos = 21;  // 11-bit identifier in bits 31:21
    static constexpr std::uint32_t DTR_DLC_Msk = 0xFu;
    static constexpr unsigned RDTR_FMI_Pos = 8;  // filter match index, RDTR[15:8]
    static constexpr std::uint32_t RDTR_FMI_Msk = 0xFFu << 8;
    // FMR
    static constexpr std::uint32_t FMR_FINIT = 1u << 0;
    static constexpr unsigned FMR_CAN2SB_Pos = 8;
    static constexpr std::uint32_t FMR_CAN2SB_Msk = 0x3Fu << 8;
    static constexpr std::uint32_t FMR_RESET_VALUE = 0x2A1C'0E01u;
};
static_assert(offsetof(CanRegs, MCR) == 0x000);
static_assert(offsetof(CanRegs, MSR) == 0x004);
static_assert(offsetof(CanRegs, TSR) == 0x008);
static_assert(offsetof(CanRegs, RF0R) == 0x00C);
static_assert(offsetof(CanRegs, RF1R) == 0x010);
static_assert(offsetof(CanRegs, IER) == 0x014);
static_assert(offsetof(CanRegs, ESR) == 0x018);
static_assert(offsetof(CanRegs, BTR) == 0x01C);
static_assert(offsetof(CanRegs, tx) == 0x180);
static_assert(offsetof(CanRegs, tx) + sizeof(CanTxMailbox) * 2 == 0x1A0);
static_assert(offsetof(CanRegs, rx) == 0x1B0);
static_assert(offsetof(CanRegs, rx) + sizeof(CanRxFifoMailbox) == 0x1C0);
static_assert(offsetof(CanRegs, FMR) == 0x200);
static_assert(offsetof(CanRegs, FM1R) == 0x204);
static_assert(offsetof(CanRegs, FS1R) == 0x20C);
static_assert(offsetof(CanRegs, FFA1R) == 0x214);
static_assert(offsetof(CanRegs, FA1R) == 0x21C);
static_assert(offsetof(CanRegs, filter) == 0x240);
static_assert(sizeof(CanRegs) == 0x320);

// ------------------------------------------------------------------------------------------------
/// Independent watchdog (RM0090 §21.4).
struct IwdgRegs {
    volatile std::uint32_t KR;   // 0x00
    volatile std::uint32_t PR;   // 0x04
    volatile std::uint32_t RLR;  // 0x08
    volatile std::uint32_t SR;   // 0x0C

    static constexpr std::uint32_t KR_RELOAD = 0xAAAAu;
    static constexpr std::uint32_t KR_UNLOCK = 0x5555u;
    static constexpr std::uint32_t KR_START = 0xCCCCu;
    static constexpr std::uint32_t SR_PVU = 1u << 0;
    static constexpr std::uint32_t SR_RVU = 1u << 1;
    static constexpr std::uint32_t RLR_MAX = 0xFFFu;
};
static_assert(offsetof(IwdgRegs, KR) == 0x00);
static_assert(offsetof(IwdgRegs, PR) == 0x04);
static_assert(offsetof(IwdgRegs, RLR) == 0x08);
static_assert(offsetof(IwdgRegs, SR) == 0x0C);

// ------------------------------------------------------------------------------------------------
/// SysTick (ARMv7-M ARM B3.3; base 0xE000E010).
struct SysTickRegs {
    volatile std::uint32_t CTRL;   // 0x00 SYST_CSR
    volatile std::uint32_t LOAD;   // 0x04 SYST_RVR
    volatile std::uint32_t VAL;    // 0x08 SYST_CVR
    volatile std::uint32_t CALIB;  // 0x0C SYST_CALIB

    static constexpr std::uint32_t CTRL_ENABLE = 1u << 0;
    static constexpr std::uint32_t CTRL_TICKINT = 1u << 1;
    static constexpr std::uint32_t CTRL_CLKSOURCE = 1u << 2;  // 1 = processor clock
    static constexpr std::uint32_t CTRL_COUNTFLAG = 1u << 16;
    static constexpr std::uint32_t kMaxReload = 0x00FF'FFFFu;
};
static_assert(offsetof(SysTickRegs, CTRL) == 0x00);
static_assert(offsetof(SysTickRegs, LOAD) == 0x04);
static_assert(offsetof(SysTickRegs, VAL) == 0x08);
static_assert(offsetof(SysTickRegs, CALIB) == 0x0C);

// ------------------------------------------------------------------------------------------------
/// GPIO port (RM0090 §8.4).
struct GpioRegs {
    volatile std::uint32_t MODER;    // 0x00 2 bits per pin: 00 in, 01 out, 10 AF, 11 analog
    volatile std::uint32_t OTYPER;   // 0x04 1 bit per pin: 1 open drain
    volatile std::uint32_t OSPEEDR;  // 0x08 2 bits per pin
    volatile std::uint32_t PUPDR;    // 0x0C 2 bits per pin: 01 up, 10 down
    volatile std::uint32_t IDR;      // 0x10
    volatile std::uint32_t ODR;      // 0x14
    volatile std::uint32_t BSRR;     // 0x18
    volatile std::uint32_t LCKR;     // 0x1C
    volatile std::uint32_t AFR[2];   // 0x20 AFRL (pins 0-7), 0x24 AFRH (pins 8-15), 4 bits per pin
};
static_assert(offsetof(GpioRegs, MODER) == 0x00);
static_assert(offsetof(GpioRegs, PUPDR) == 0x0C);
static_assert(offsetof(GpioRegs, BSRR) == 0x18);
static_assert(offsetof(GpioRegs, AFR) == 0x20);
static_assert(sizeof(GpioRegs) == 0x28);

// ------------------------------------------------------------------------------------------------
/// NVIC (ARMv7-M ARM B3.4; base 0xE000E100).
struct NvicRegs {
    volatile std::uint32_t ISER[8];        // 0x000
    volatile std::uint32_t reserved0[24];
    volatile std::uint32_t ICER[8];        // 0x080
    volatile std::uint32_t reserved1[24];
    volatile std::uint32_t ISPR[8];        // 0x100
    volatile std::uint32_t reserved2[24];
    volatile std::uint32_t ICPR[8];        // 0x180
    volatile std::uint32_t reserved3[24];
    volatile std::uint32_t IABR[8];        // 0x200
    volatile std::uint32_t reserved4[56];
    volatile std::uint8_t IP[240];         // 0x300 (0xE000E400): one byte per IRQ, top 4 bits used
};
static_assert(offsetof(NvicRegs, ICER) == 0x080);
static_assert(offsetof(NvicRegs, ISPR) == 0x100);
static_assert(offsetof(NvicRegs, ICPR) == 0x180);
static_assert(offsetof(NvicRegs, IABR) == 0x200);
static_assert(offsetof(NvicRegs, IP) == 0x300);

/// STM32F405 interrupt numbers used by these drivers (RM0090 table 61).
namespace irqn {
inline constexpr std::uint32_t kCan1Tx = 19;
inline constexpr std::uint32_t kCan1Rx0 = 20;
inline constexpr std::uint32_t kCan1Rx1 = 21;
inline constexpr std::uint32_t kCan1Sce = 22;
inline constexpr std::uint32_t kCan2Tx = 63;
inline constexpr std::uint32_t kCan2Rx0 = 64;
inline constexpr std::uint32_t kCan2Rx1 = 65;
inline constexpr std::uint32_t kCan2Sce = 66;
inline constexpr std::uint32_t kUsart1 = 37;
inline constexpr std::uint32_t kUsart2 = 38;
}  // namespace irqn

}  // namespace fsmc::hal::stm32f4
