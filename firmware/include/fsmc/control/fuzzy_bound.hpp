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

template <class T>
class FuzzyBound {
public:
    using Scalar = T;
    explicit FuzzyBound(const FuzzyParams<T>& p) noexcept : p_(p) {}

    /// eta_i >= 0 for axis i (0..2) from S_i and Sdot_i.
    [[nodiscard]] FuzzyAxisResult<T> evaluateAxis(std::size_t axis, T s, T sdot) const noexcept {
        const T lim(8);
        const T xs = math::clamp(T(p_.sGain(static_cast<Eigen::Index>(axis)) * s), T(-lim), lim);
        const T xd = math::clamp(T(p_.sdotGain(static_cast<Eigen::Index>(axis)) * sdot), T(-lim), lim);
        const Memberships<T> ms = triangularMemberships(xs);
        const Memberships<T> md = triangularMemberships(xd);
        const std::array<T, 3> rowS{ms.p, ms.z, ms.n};
        const std::array<T, 3> colD{md.p, md.z, md.n};

        FuzzyAxisResult<T> r{};
        T sum(0), weighted(0);
        const T zero(0);
        for (std::size_t i = 0; i < 3; ++i) {
            // A partition fires at most two sets per input: skip the rules of a silent row/column
            // (their strength is 0 under both conjunctions), four rules instead of nine.
            if (!(zero < rowS[i])) continue;
            for (std::size_t j = 0; j < 3; ++j) {
                if (!(zero < colD[j])) continue;
                const std::size_t k = ruleIndex(i, j);
                // Unchecked: memberships are in [0, 1], so mu is in [0, 1], |mu c| <= |c|, and the
                // strengths of at most 4 fired rules sum to at most 4. The weighted sum stays
                // checked (the centres may be any representable value).
                using math::addUnchecked;
                using math::mulUnchecked;
                const T mu = (p_.conjunction == Conjunction::Product)
                                 ? mulUnchecked(rowS[i], colD[j])
                                 : (rowS[i] < colD[j] ? rowS[i] : colD[j]);
                r.xi[k] = mu;
                sum = addUnchecked(sum, mu);
                weighted += mulUnchecked(mu, p_.centres[k]);
            }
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
    /// fire only: on [-8, 8] a triangular partition fires the pair (P, Z) for x >= 0 and (Z, N)
    /// for x < 0, with memberships u = |x| / 8 (P or N) and 1 - u (Z), one multiplication per
    /// input. The four rules of the two pairs are visited in evaluateAxis's order; a rule that
    /// evaluateAxis skips (strength 0) adds exactly 0 here, so the sums are the same.
    [[nodiscard]] T evaluateEta(std::size_t axis, T s, T sdot) const noexcept {
        using std::abs;
        using math::addUnchecked;
        using math::mulUnchecked;
        using math::subUnchecked;
        const T lim(8);
        constexpr T zero(0), one(1), eighth(0.125f);
        const T xs = math::clamp(T(p_.sGain(static_cast<Eigen::Index>(axis)) * s), T(-lim), lim);
        const T xd = math::clamp(T(p_.sdotGain(static_cast<Eigen::Index>(axis)) * sdot), T(-lim), lim);
        // |x| <= 8: u in [0, 1], 1 - u in [0, 1] (range analysis, docs/q-format.md).
        const T us = mulUnchecked(abs(xs), eighth);
        const T ud = mulUnchecked(abs(xd), eighth);
        const bool negS = xs < zero;
        const bool negD = xd < zero;
        // Rows S = P, Z, N (0, 1, 2) and columns Sdot = P, Z, N: the fired pair's first index and
        // the memberships of the pair in index order.
        const std::size_t i0 = negS ? 1 : 0;
        const std::size_t j0 = negD ? 1 : 0;
        const T zs = subUnchecked(one, us);
        const T zd = subUnchecked(one, ud);
        const std::array<T, 2> rowS{negS ? zs : us, negS ? us : zs};
        const std::array<T, 2> colD{negD ? zd : ud, negD ? ud : zd};
        T sum(0), weighted(0);
        for (std::size_t i = 0; i < 2; ++i) {
            for (std::size_t j = 0; j < 2; ++j) {
                const T mu = (p_.conjunction == Conjunction::Product)
                                 ? mulUnchecked(rowS[i], colD[j])
                                 : (rowS[i] < colD[j] ? rowS[i] : colD[j]);
                sum = addUnchecked(sum, mu);
                weighted += mulUnchecked(mu, p_.centres[ruleIndex(i0 + i, j0 + j)]);
            }
        }
        if (p_.conjunction == Conjunction::Product) return abs(weighted);
        return abs(T(weighted / sum));
    }

    /// eta for the three axes.
    [[nodiscard]] Vec3<T> operator()(const Vec3<T>& s, const Vec3<T>& sdot) const noexcept {
        return Vec3<T>(evaluateEta(0, s(0), sdot(0)), evaluateEta(1, s(1), sdot(1)),
                       evaluateEta(2, s(2), sdot(2)));
    }

    [[nodiscard]] const FuzzyParams<T>& params() const noexcept { return p_; }

private:
    FuzzyParams<T> p_;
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
