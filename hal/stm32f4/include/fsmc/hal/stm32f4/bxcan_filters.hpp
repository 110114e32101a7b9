// bxCAN acceptance filters from a node's receive list (RM0090 §32.7.4): a constexpr planner that
// puts a std::span<const hal::IdFilter> (can::kFcNodeFilters, dronecan::kDronecanFilters, ...)
// into filter banks, so a board can static_assert that its list fits its controller's banks and
// the driver writes exactly the plan.
//
// Layout, in bank order (all banks to FIFO 0, data frames only: every entry requires RTR = 0 and
// the filter's IDE):
//   1. exact standard filters (mask 0x7FF)      16-bit identifier list, 4 per bank
//   2. exact extended filters (mask 0x1FFFFFFF) 32-bit identifier list, 2 per bank
//   3. masked standard filters                   16-bit identifier/mask, 2 per bank
//   4. masked extended filters                   32-bit identifier/mask, 1 per bank
// A bank's unused slots repeat its last entry (a list slot always matches something; the repeat
// matches nothing new). An empty list accepts every frame: one 32-bit mask bank with mask 0.
//
// Filter match index (RDTR.FMI, RM0090 §32.7.4 "Filter match index"): the filters of the banks
// assigned to a FIFO are numbered in bank order, 4 per 16-bit list bank (FR1[15:0], FR1[31:16],
// FR2[15:0], FR2[31:16]), 2 per 32-bit list or 16-bit mask bank (FR1, FR2), 1 per 32-bit mask
// bank. `BxCanFilterPlan::filterForFmi` maps a number back to the index in the node's list (for
// CAN1, whose banks start at 0; the unused banks of a controller's range follow its plan's banks,
// so they shift no number).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "fsmc/hal/can.hpp"

namespace fsmc::hal::stm32f4 {

/// Filter banks of the two controllers together (CAN1 owns banks 0..CAN2SB-1, CAN2 the rest).
inline constexpr std::size_t kBxCanFilterBanks = 28;

/// Banks of CAN1 and of CAN2 for a given FMR.CAN2SB (reset value 14: 14 each), for a board's
/// static_assert(bxcanBanksFor(list) <= bxcanCan1Banks()).
[[nodiscard]] constexpr std::size_t bxcanCan1Banks(std::size_t can2StartBank = 14) noexcept {
    return can2StartBank < kBxCanFilterBanks ? can2StartBank : kBxCanFilterBanks;
}
[[nodiscard]] constexpr std::size_t bxcanCan2Banks(std::size_t can2StartBank = 14) noexcept {
    return kBxCanFilterBanks - bxcanCan1Banks(can2StartBank);
}

enum class BxCanBankMode : std::uint8_t {
    List16,  ///< FM1R = 1 (list), FS1R = 0 (dual 16-bit): four identifiers
    List32,  ///< FM1R = 1, FS1R = 1 (single 32-bit): two identifiers
    Mask16,  ///< FM1R = 0 (mask), FS1R = 0: two identifier/mask pairs
    Mask32,  ///< FM1R = 0, FS1R = 1: one identifier/mask pair
};

[[nodiscard]] constexpr std::size_t bxcanSlotsPerBank(BxCanBankMode m) noexcept {
    return m == BxCanBankMode::List16 ? 4 : (m == BxCanBankMode::Mask32 ? 1 : 2);
}

/// One bank as the plan writes it.
struct BxCanBank {
    BxCanBankMode mode = BxCanBankMode::Mask32;
    std::uint32_t fr1 = 0;
    std::uint32_t fr2 = 0;
    /// Index in the node's list of the filter in each FMI slot (slots beyond bxcanSlotsPerBank unused).
    std::array<std::uint8_t, 4> filterOfSlot{};

    [[nodiscard]] constexpr bool listMode() const noexcept {
        return mode == BxCanBankMode::List16 || mode == BxCanBankMode::List32;
    }
    [[nodiscard]] constexpr bool scale32() const noexcept {
        return mode == BxCanBankMode::List32 || mode == BxCanBankMode::Mask32;
    }
    friend constexpr bool operator==(const BxCanBank&, const BxCanBank&) noexcept = default;
};

namespace bxcan_detail {
inline constexpr std::uint32_t kMaxStdId = 0x7FFu;
inline constexpr std::uint32_t kMaxExtId = 0x1FFF'FFFFu;
inline constexpr std::uint32_t kRtr32 = 1u << 1, kIde32 = 1u << 2;  // 32-bit words: as TIxR/RIxR
inline constexpr std::uint32_t kRtr16 = 1u << 4, kIde16 = 1u << 3;  // 16-bit words: STID[10:0] RTR IDE EXID[17:15]

[[nodiscard]] constexpr bool exact(const IdFilter& f) noexcept {
    const std::uint32_t full = f.extended ? kMaxExtId : kMaxStdId;
    return (f.mask & full) == full;
}
/// 0 list16, 1 list32, 2 mask16, 3 mask32 (the plan's group order).
[[nodiscard]] constexpr std::size_t group(const IdFilter& f) noexcept {
    return (exact(f) ? 0u : 2u) + (f.extended ? 1u : 0u);
}
/// 16-bit word of a standard data frame: STID << 5, RTR = IDE = 0, EXID[17:15] = 0.
[[nodiscard]] constexpr std::uint32_t word16(std::uint32_t stdId) noexcept { return (stdId & kMaxStdId) << 5; }
/// 16-bit mask word: the identifier bits of `mask`, and RTR and IDE, which must match (0).
[[nodiscard]] constexpr std::uint32_t mask16(std::uint32_t mask) noexcept {
    return ((mask & kMaxStdId) << 5) | kRtr16 | kIde16;
}
/// 32-bit word of an extended data frame: EXID << 3, IDE = 1, RTR = 0.
[[nodiscard]] constexpr std::uint32_t word32(std::uint32_t extId) noexcept { return ((extId & kMaxExtId) << 3) | kIde32; }
/// 32-bit mask word: the identifier bits of `mask`, and IDE and RTR.
[[nodiscard]] constexpr std::uint32_t mask32(std::uint32_t mask) noexcept {
    return ((mask & kMaxExtId) << 3) | kIde32 | kRtr32;
}
}  // namespace bxcan_detail

/// True when every filter's identifier fits its format (11 or 29 bits) and the list has at most 255 entries.
[[nodiscard]] constexpr bool bxcanFiltersValid(std::span<const IdFilter> filters) noexcept {
    if (filters.size() > 255) return false;
    for (const IdFilter& f : filters) {
        if (f.id > (f.extended ? bxcan_detail::kMaxExtId : bxcan_detail::kMaxStdId)) return false;
    }
    return true;
}

/// Filter banks `filters` needs (1 for the empty list, which accepts everything).
[[nodiscard]] constexpr std::size_t bxcanBanksFor(std::span<const IdFilter> filters) noexcept {
    std::array<std::size_t, 4> n{};
    for (const IdFilter& f : filters) ++n[bxcan_detail::group(f)];
    const std::size_t banks = (n[0] + 3) / 4 + (n[1] + 1) / 2 + (n[2] + 1) / 2 + n[3];
    return banks == 0 ? 1 : banks;
}

/// The banks for a list, in order. `banks` may exceed kBxCanFilterBanks (then only the first
/// kBxCanFilterBanks are filled and the list cannot be installed).
struct BxCanFilterPlan {
    bool valid = false;        ///< bxcanFiltersValid(list)
    std::size_t banks = 0;     ///< bxcanBanksFor(list)
    std::size_t listSize = 0;  ///< filters in the list (0: the accept-all bank)
    std::array<BxCanBank, kBxCanFilterBanks> bank{};

    /// The index in the node's list of filter number `fmi` (counted from the plan's first bank);
    /// -1 if the plan has no such number. The empty list's accept-all bank maps to -1.
    [[nodiscard]] constexpr int filterForFmi(std::uint32_t fmi) const noexcept {
        if (listSize == 0) return -1;
        for (std::size_t b = 0; b < banks && b < kBxCanFilterBanks; ++b) {
            const std::size_t slots = bxcanSlotsPerBank(bank[b].mode);
            if (fmi < slots) return bank[b].filterOfSlot[fmi];
            fmi -= static_cast<std::uint32_t>(slots);
        }
        return -1;
    }
};

[[nodiscard]] constexpr BxCanFilterPlan planBxcanFilters(std::span<const IdFilter> filters) noexcept {
    using namespace bxcan_detail;
    BxCanFilterPlan plan;
    plan.valid = bxcanFiltersValid(filters);
    plan.banks = bxcanBanksFor(filters);
    plan.listSize = filters.size();
    if (!plan.valid) return plan;
    if (filters.empty()) {
        plan.bank[0] = BxCanBank{BxCanBankMode::Mask32, 0u, 0u, {}};  // mask 0: everything
        return plan;
    }
    std::size_t b = 0;
    constexpr std::array<BxCanBankMode, 4> kModes{BxCanBankMode::List16, BxCanBankMode::List32,
                                                  BxCanBankMode::Mask16, BxCanBankMode::Mask32};
    for (std::size_t g = 0; g < 4; ++g) {
        const std::size_t slots = bxcanSlotsPerBank(kModes[g]);
        std::array<std::uint32_t, 4> word{};
        std::array<std::uint8_t, 4> index{};
        std::size_t used = 0;
        const auto flush = [&]() noexcept {
            if (used == 0 || b >= kBxCanFilterBanks) {
                used = 0;
                return;
            }
            for (std::size_t k = used; k < slots; ++k) {  // pad with the bank's last entry
                word[k] = word[used - 1];
                index[k] = index[used - 1];
            }
            BxCanBank& out = plan.bank[b];
            out.mode = kModes[g];
            out.filterOfSlot = index;
            if (kModes[g] == BxCanBankMode::List16) {  // two 16-bit words per register
                out.fr1 = (word[1] << 16) | word[0];
                out.fr2 = (word[3] << 16) | word[2];
            } else {  // List32: one word each; Mask16: mask << 16 | id each; Mask32: id, mask
                out.fr1 = word[0];
                out.fr2 = word[1];
            }
            ++b;
            used = 0;
        };
        for (std::size_t i = 0; i < filters.size(); ++i) {
            const IdFilter& f = filters[i];
            if (group(f) != g) continue;
            const std::uint32_t id = exact(f) ? f.id : (f.id & f.mask);
            index[used] = static_cast<std::uint8_t>(i);
            switch (kModes[g]) {
                case BxCanBankMode::List16: word[used] = word16(id); break;
                case BxCanBankMode::List32: word[used] = word32(id); break;
                case BxCanBankMode::Mask16: word[used] = (mask16(f.mask) << 16) | word16(id); break;
                case BxCanBankMode::Mask32:
                    word[0] = word32(id);
                    word[1] = mask32(f.mask);
                    used = 1;
                    flush();
                    continue;
            }
            if (++used == slots) flush();
        }
        flush();
    }
    return plan;
}

}  // namespace fsmc::hal::stm32f4
