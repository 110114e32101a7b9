// Fuzzy upper bound of the lumped uncertainty, eq. (15): one Mamdani-style mechanism per axis with
// inputs S_i and Sdot_i, three input sets N/Z/P on [-8, 8], nine output singletons PH..NH and
// centre-of-area defuzzification, eta_i = | sum_j mu_ij c_ij / sum_j mu_ij |.
#pragma once

#include "fsmc/math/scalar.hpp"

#include <array>
#include <cstddef>
#include <cstdint>

namespace fsmc::control {

using math::Vec3;

enum class Conjunction : std::uint8_t { Product, Min };

/// Output set order of `centres` (the paper's order PH ... NH).
enum class OutputSet : std::uint8_t { PH, PB, PM, PS, ZE, NS, NM, NB, NH };
inline constexpr std::size_t kRuleCount = 9;

/// Rule table of the paper: rows S = P, Z, N; columns Sdot = P, Z, N.
///            Sdot: P   Z   N
///   S = P        PH  PB  PM
///   S = Z        PS  ZE  NS
///   S = N        NM  NB  NH
/// Rule index j = 3 * row(S) + column(Sdot), which is also the output set's index.
[[nodiscard]] constexpr std::size_t ruleIndex(std::size_t rowS, std::size_t colSdot) noexcept {
    return 3 * rowS + colSdot;
}

template <class T>
struct FuzzyParams {
    Vec3<T> sGain;                      ///< input scaling of S_i into the universe [-8, 8] [1/(rad/s)]
    Vec3<T> sdotGain;                   ///< input scaling of Sdot_i [1/(rad/s^2)]
    std::array<T, kRuleCount> centres;  ///< output centres PH..NH [rad/s^2], shared by the three axes
    Conjunction conjunction = Conjunction::Product;
};

/// Triangular partition of [-8, 8] at x in the universe: N, Z, P memberships (they sum to one).
template <class T>
struct Memberships {
    T n, z, p;
};

template <class T>
[[nodiscard]] Memberships<T> triangularMemberships(T x) noexcept {
    using std::abs;
    using math::mulUnchecked;
    using math::subUnchecked;
    constexpr T zero(0), one(1), eighth(0.125f);  // constant-folded: no run-time conversion
    const T ax = abs(x);
    // Unchecked: |x / 8| <= 4096 for every representable x, and 1 - |x| / 8 is taken only for
    // |x| < 8 (in (0, 1]): always in range (docs/q-format.md, range analysis).
    return {math::clamp(mulUnchecked(T(-x), eighth), zero, one),
            (ax < T(8)) ? subUnchecked(one, mulUnchecked(ax, eighth)) : zero,
            math::clamp(mulUnchecked(x, eighth), zero, one)};
}

/// The result of one axis: the bound and, for inspection, the normalised firing strengths xi_j.
template <class T>
struct FuzzyAxisResult {
    T eta;
    std::array<T, kRuleCount> xi;
};

/// The input x / 8 in the unit universe, x = g * v limited to [-8, 8] first: with the gain's
/// eighth g / 8 folded in, one multiplication, u = min(|(g / 8) v|, 1) and its sign.
template <class T>
struct UnitInput {
    T u;       ///< |x| / 8 in [0, 1]: the membership of P (x >= 0) or N (x < 0)
    bool neg;  ///< x < 0
};

template <class T>
[[nodiscard]] UnitInput<T> unitInput(T gainEighth, T v) noexcept {
    using math::subUnchecked;
    constexpr T zero(0), one(1);
    const T x = gainEighth * v;  // checked: a rate times a gain
    const bool neg = x < zero;
    // -x for x in [-1, 0) is exact and in range (docs/q-format.md, range analysis).
    const T u = neg ? (x < T(-one) ? one : subUnchecked(zero, x)) : (one < x ? one : x);
    return {u, neg};
}

template <class T>
class FuzzyBound {
public:
    using Scalar = T;
    explicit FuzzyBound(const FuzzyParams<T>& p) noexcept
        : p_(p), sGainEighth_(eighthOf(p.sGain)), sdotGainEighth_(eighthOf(p.sdotGain)) {}

    /// eta_i >= 0 for axis i (0..2) from S_i and Sdot_i, and every rule's normalised strength.
    /// Memberships in the unit universe (x / 8, the gain's eighth folded in); eta bit for bit
    /// evaluateEta below (the product conjunction's sum factored by rows, in the same order).
    [[nodiscard]] FuzzyAxisResult<T> evaluateAxis(std::size_t axis, T s, T sdot) const noexcept {
        using math::addUnchecked;
        using math::mulUnchecked;
        using math::subUnchecked;
        const auto ax = static_cast<Eigen::Index>(axis);
        constexpr T zero(0), one(1);
        const UnitInput<T> is = unitInput(sGainEighth_(ax), s);
        const UnitInput<T> id = unitInput(sdotGainEighth_(ax), sdot);
        // Rows S = P, Z, N; columns Sdot = P, Z, N.
        const std::array<T, 3> rowS{is.neg ? zero : is.u, subUnchecked(one, is.u), is.neg ? is.u : zero};
        const std::array<T, 3> colD{id.neg ? zero : id.u, subUnchecked(one, id.u), id.neg ? id.u : zero};

        FuzzyAxisResult<T> r{};
        T sum(0), weighted(0);
        for (std::size_t i = 0; i < 3; ++i) {
            // A partition fires at most two sets per input: skip the rules of a silent row/column
            // (their strength is 0 under both conjunctions), four rules instead of nine.
            if (!(zero < rowS[i])) continue;
            T row(0);
            for (std::size_t j = 0; j < 3; ++j) {
                if (!(zero < colD[j])) continue;
                const std::size_t k = ruleIndex(i, j);
                // Unchecked: memberships are in [0, 1], so mu is in [0, 1], |mu c| <= |c|, and the
                // strengths of at most 4 fired rules sum to at most 4. The sums of products with
                // the centres stay checked (the centres may be any representable value).
                const T mu = (p_.conjunction == Conjunction::Product)
                                 ? mulUnchecked(rowS[i], colD[j])
                                 : (rowS[i] < colD[j] ? rowS[i] : colD[j]);
                r.xi[k] = mu;
                sum = addUnchecked(sum, mu);
                if (p_.conjunction == Conjunction::Product) {
                    row += mulUnchecked(colD[j], p_.centres[k]);
                } else {
                    weighted += mulUnchecked(mu, p_.centres[k]);
                }
            }
            // Product: sum_ij r_i d_j c_ij = sum_i r_i (sum_j d_j c_ij), |r_i| <= 1.
            if (p_.conjunction == Conjunction::Product) weighted += mulUnchecked(rowS[i], row);
        }
        using std::abs;
        if (p_.conjunction == Conjunction::Product) {
            // Product of two partitions of unity: the strengths already sum to one.
            r.eta = abs(weighted);
        } else {
            // Min conjunction: at least one rule fires with strength >= 1/2, so sum > 0.
            for (T& x : r.xi) x = x / sum;
            r.eta = abs(T(weighted / sum));
        }
        return r;
    }

    /// eta alone, bit for bit evaluateAxis(axis, s, sdot).eta, with the work of the rules that can
    /// fire only: on the unit universe a triangular partition fires the pair (P, Z) for x >= 0 and
    /// (Z, N) for x < 0, with memberships u = |x| / 8 (P or N) and 1 - u (Z). With the product
    /// conjunction the sum is factored by rows, eta = |r1 (d1 c11 + d2 c12) + r2 (d1 c21 + d2 c22)|:
    /// six multiplications and three additions for the four rules. A rule that evaluateAxis skips
    /// (strength 0) adds exactly 0 here, so the sums are the same.
    [[nodiscard]] T evaluateEta(std::size_t axis, T s, T sdot) const noexcept {
        using std::abs;
        using math::addUnchecked;
        using math::mulUnchecked;
        using math::subUnchecked;
        const auto ax = static_cast<Eigen::Index>(axis);
        constexpr T one(1);
        const UnitInput<T> is = unitInput(sGainEighth_(ax), s);
        const UnitInput<T> id = unitInput(sdotGainEighth_(ax), sdot);
        // Rows S = P, Z, N (0, 1, 2) and columns Sdot = P, Z, N: the fired pair's first index and
        // the memberships of the pair in index order. u in [0, 1], 1 - u in [0, 1].
        const std::size_t i0 = is.neg ? 1 : 0;
        const std::size_t j0 = id.neg ? 1 : 0;
        const T zs = subUnchecked(one, is.u);
        const T zd = subUnchecked(one, id.u);
        const std::array<T, 2> rowS{is.neg ? zs : is.u, is.neg ? is.u : zs};
        const std::array<T, 2> colD{id.neg ? zd : id.u, id.neg ? id.u : zd};
        const std::size_t k0 = ruleIndex(i0, j0);
        const auto& c = p_.centres;
        if (p_.conjunction == Conjunction::Product) {
            // Unchecked: |d c| <= |c| and |r x| <= |x| (memberships in [0, 1]); the sums checked.
            const T row0 = mulUnchecked(colD[0], c[k0]) + mulUnchecked(colD[1], c[k0 + 1]);
            const T row1 = mulUnchecked(colD[0], c[k0 + 3]) + mulUnchecked(colD[1], c[k0 + 4]);
            return abs(T(mulUnchecked(rowS[0], row0) + mulUnchecked(rowS[1], row1)));
        }
        T sum(0), weighted(0);
        for (std::size_t i = 0; i < 2; ++i) {
            for (std::size_t j = 0; j < 2; ++j) {
                const T mu = rowS[i] < colD[j] ? rowS[i] : colD[j];
                sum = addUnchecked(sum, mu);
                weighted += mulUnchecked(mu, c[k0 + ruleIndex(i, j)]);
            }
        }
        return abs(T(weighted / sum));
    }

    /// eta for the three axes.
    [[nodiscard]] Vec3<T> operator()(const Vec3<T>& s, const Vec3<T>& sdot) const noexcept {
        return Vec3<T>(evaluateEta(0, s(0), sdot(0)), evaluateEta(1, s(1), sdot(1)),
                       evaluateEta(2, s(2), sdot(2)));
    }

    [[nodiscard]] const FuzzyParams<T>& params() const noexcept { return p_; }

private:
    /// g / 8 for each axis (exact in binary floating point; rounded once in Q16: |g / 8| <= 4096).
    static Vec3<T> eighthOf(const Vec3<T>& g) noexcept {
        using math::mulUnchecked;
        constexpr T eighth(0.125f);
        return Vec3<T>(mulUnchecked(g(0), eighth), mulUnchecked(g(1), eighth), mulUnchecked(g(2), eighth));
    }

    FuzzyParams<T> p_;
    Vec3<T> sGainEighth_;
    Vec3<T> sdotGainEighth_;
};

/// The comparison controller's bound: a constant eta_i (the paper uses 0.05).
template <class T>
class ConstantBound {
public:
    using Scalar = T;
    explicit ConstantBound(const Vec3<T>& eta) noexcept : eta_(eta) {}
    [[nodiscard]] Vec3<T> operator()(const Vec3<T>& /*s*/, const Vec3<T>& /*sdot*/) const noexcept {
        return eta_;
    }

private:
    Vec3<T> eta_;
};

}  // namespace fsmc::control
