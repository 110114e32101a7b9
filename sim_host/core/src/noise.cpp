#include "fsmc/sim/noise.hpp"

#include <bit>
#include <cmath>
#include <limits>

namespace fsmc::sim {
namespace {

// IEEE-754 binary64 word access (exact).
std::uint32_t highWord(double x) noexcept {
    return static_cast<std::uint32_t>(std::bit_cast<std::uint64_t>(x) >> 32);
}
std::uint32_t lowWord(double x) noexcept {
    return static_cast<std::uint32_t>(std::bit_cast<std::uint64_t>(x) & 0xffffffffu);
}
double withHighWord(double x, std::uint32_t hi) noexcept {
    return std::bit_cast<double>((std::uint64_t{hi} << 32) | lowWord(x));
}
double fromHighWord(std::uint32_t hi) noexcept { return std::bit_cast<double>(std::uint64_t{hi} << 32); }

// ln2 split so that k*kLn2Hi is exact for |k| < 2000 (fdlibm).
constexpr double kLn2Hi = 0x1.62e42feep-1;            // 6.93147180369123816490e-01
constexpr double kLn2Lo = 0x1.a39ef35793c76p-33;      // 1.90821492927058770002e-10
constexpr double kLn10 = 0x1.26bb1bbb55516p+1;        // ln(10) rounded to double

}  // namespace

// fdlibm __ieee754_log: x = 2^k (1+f), sqrt(2)/2 < 1+f < sqrt(2); log(1+f) = 2s + s R(s^2), s = f/(2+f),
// R a degree-14 minimax polynomial; log(x) = k ln2_hi + (f - (hfsq - (s (hfsq + R) + k ln2_lo))).
double detLog(double x) noexcept {
    constexpr double lg1 = 0x1.5555555555593p-1, lg2 = 0x1.999999997fa04p-2, lg3 = 0x1.2492494229359p-2,
                     lg4 = 0x1.c71c51d8e78afp-3, lg5 = 0x1.7466496cb03dep-3, lg6 = 0x1.39a09d078c69fp-3,
                     lg7 = 0x1.2f112df3e5244p-3;
    std::uint32_t hx = highWord(x);
    int k = 0;
    if ((hx & 0x7fffffffu) == 0 && lowWord(x) == 0) return -std::numeric_limits<double>::infinity();
    if ((hx >> 31) != 0) return std::numeric_limits<double>::quiet_NaN();  // x < 0 or negative NaN
    if (hx < 0x00100000u) {  // subnormal: scale up by 2^54
        k -= 54;
        x *= 0x1p54;
        hx = highWord(x);
    }
    if (hx >= 0x7ff00000u) return x + x;  // +inf or NaN
    k += static_cast<int>(hx >> 20) - 1023;
    hx &= 0x000fffffu;
    const std::uint32_t i = (hx + 0x95f64u) & 0x100000u;  // mantissa >= ~sqrt(2): use x/2
    x = withHighWord(x, hx | (i ^ 0x3ff00000u));
    k += static_cast<int>(i >> 20);
    const double f = x - 1.0;
    const double dk = static_cast<double>(k);
    if (((hx + 2u) & 0x000fffffu) < 3u) {  // -2^-20 <= f < 2^-20
        if (f == 0.0) return k == 0 ? 0.0 : dk * kLn2Hi + dk * kLn2Lo;
        const double r = f * f * (0.5 - 0.33333333333333333 * f);
        return k == 0 ? f - r : dk * kLn2Hi - ((r - dk * kLn2Lo) - f);
    }
    const double s = f / (2.0 + f);
    const double z = s * s;
    const double w = z * z;
    const double t1 = w * (lg2 + w * (lg4 + w * lg6));
    const double t2 = z * (lg1 + w * (lg3 + w * (lg5 + w * lg7)));
    const double r = t2 + t1;
    if (hx >= 0x6147au && hx <= 0x6b851u) {  // f not small: the more accurate form
        const double hfsq = 0.5 * f * f;
        return k == 0 ? f - (hfsq - s * (hfsq + r)) : dk * kLn2Hi - ((hfsq - (s * (hfsq + r) + dk * kLn2Lo)) - f);
    }
    return k == 0 ? f - s * (f - r) : dk * kLn2Hi - ((s * (f - r) - dk * kLn2Lo) - f);
}

// fdlibm __ieee754_exp: x = k ln2 + r, |r| <= ln2/2, r = hi - lo; exp(r) = 1 + r + r c/(2 - c) with
// c = r - r^2 (P1 + ... + P5 r^8) a minimax fit; exp(x) = 2^k exp(r) (scaling by exact powers of two).
double detExp(double x) noexcept {
    constexpr double p1 = 0x1.555555555553ep-3, p2 = -0x1.6c16c16bebd93p-9, p3 = 0x1.1566aaf25de2cp-14,
                     p4 = -0x1.bbd41c5d26bf1p-20, p5 = 0x1.6376972bea4d0p-25;
    constexpr double invLn2 = 0x1.71547652b82fep+0;
    constexpr double oThreshold = 0x1.62e42fefa39efp+9;   //  709.78...
    constexpr double uThreshold = -0x1.74910d52d3051p+9;  // -745.13...
    std::uint32_t hx = highWord(x);
    const bool negative = (hx >> 31) != 0;
    hx &= 0x7fffffffu;
    if (hx >= 0x40862e42u) {  // |x| >= 709.78, or not finite
        if (hx >= 0x7ff00000u) {
            if (((hx & 0xfffffu) | lowWord(x)) != 0) return x + x;  // NaN
            return negative ? 0.0 : x;                              // exp(+-inf)
        }
        if (x > oThreshold) return std::numeric_limits<double>::infinity();
        if (x < uThreshold) return 0.0;
    }
    double hi = 0.0, lo = 0.0;
    int k = 0;
    if (hx > 0x3fd62e42u) {      // |x| > ln2/2
        if (hx < 0x3ff0a2b2u) {  // and |x| < 1.5 ln2
            hi = negative ? x + kLn2Hi : x - kLn2Hi;
            lo = negative ? -kLn2Lo : kLn2Lo;
            k = negative ? -1 : 1;
        } else {
            k = static_cast<int>(invLn2 * x + (negative ? -0.5 : 0.5));  // truncation toward zero
            const double t = static_cast<double>(k);
            hi = x - t * kLn2Hi;  // exact
            lo = t * kLn2Lo;
        }
        x = hi - lo;
    } else if (hx < 0x3e300000u) {  // |x| < 2^-28
        return 1.0 + x;
    }
    const double t = x * x;
    const double c = x - t * (p1 + t * (p2 + t * (p3 + t * (p4 + t * p5))));
    if (k == 0) return 1.0 - ((x * c) / (c - 2.0) - x);
    const double y = 1.0 - ((lo - (x * c) / (2.0 - c)) - hi);
    if (k >= -1021) {
        if (k == 1024) return y * 2.0 * 0x1p1023;
        return y * fromHighWord(static_cast<std::uint32_t>(0x3ff00000 + (k << 20)));
    }
    return y * fromHighWord(static_cast<std::uint32_t>(0x3ff00000 + ((k + 1000) << 20))) * 0x1p-1000;
}

double dbwToVariance(double powerDbw) noexcept { return detExp((powerDbw / 10.0) * kLn10); }

std::uint64_t splitMix64(std::uint64_t& state) noexcept {
    std::uint64_t z = (state += 0x9e3779b97f4a7c15u);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9u;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebu;
    return z ^ (z >> 31);
}

Xoshiro256ss::Xoshiro256ss(std::uint64_t seed) noexcept {
    for (auto& word : s_) word = splitMix64(seed);
}

Xoshiro256ss Xoshiro256ss::fromState(const std::array<std::uint64_t, 4>& s) noexcept {
    Xoshiro256ss g;
    g.s_ = s;
    return g;
}

std::uint64_t Xoshiro256ss::next() noexcept {
    const std::uint64_t result = std::rotl(s_[1] * 5u, 7) * 9u;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = std::rotl(s_[3], 45);
    return result;
}

double Xoshiro256ss::uniform01() noexcept { return static_cast<double>(next() >> 11) * 0x1p-53; }

GaussianNoise::GaussianNoise(std::uint64_t seed, double stddev) noexcept : rng_(seed), stddev_(stddev) {}

double GaussianNoise::next() noexcept {
    if (hasSpare_) {
        hasSpare_ = false;
        return stddev_ * spare_;
    }
    double u = 0.0, v = 0.0, s = 0.0;
    do {
        u = 2.0 * rng_.uniform01() - 1.0;
        v = 2.0 * rng_.uniform01() - 1.0;
        s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    const double f = std::sqrt((-2.0 * detLog(s)) / s);
    spare_ = v * f;
    hasSpare_ = true;
    return stddev_ * (u * f);
}

DisturbanceGenerator::DisturbanceGenerator(std::uint64_t seed, std::optional<double> powerDbw) noexcept
    : enabled_(powerDbw.has_value()),
      noise_(seed, powerDbw ? std::sqrt(dbwToVariance(*powerDbw)) : 0.0) {}

Eigen::Vector3d DisturbanceGenerator::next() noexcept {
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    if (!enabled_) return d;
    d(0) = noise_.next();
    d(1) = noise_.next();
    d(2) = noise_.next();
    return d;
}

}  // namespace fsmc::sim
