// Reproducible white Gaussian disturbance, bit-identical on every compiler, CPU and C++ library.
//
// Exact algorithm (IEEE-754 binary64, round-to-nearest, no FMA contraction, no x87 extended precision),
// so that another implementation (microcontroller, Python, ...) reproduces the same bits:
//
//  * Seeding: splitmix64 with state z0 = seed; each call does z += 0x9e3779b97f4a7c15, then
//    t = z; t = (t ^ (t >> 30)) * 0xbf58476d1ce4e5b9; t = (t ^ (t >> 27)) * 0x94d049bb133111eb;
//    returns t ^ (t >> 31) (all mod 2^64). The xoshiro256** state s[0..3] is its first four outputs.
//  * xoshiro256** next(): result = rotl(s1 * 5, 7) * 9; t = s1 << 17; s2 ^= s0; s3 ^= s1;
//    s1 ^= s2; s0 ^= s3; s2 ^= t; s3 = rotl(s3, 45); return result (Blackman & Vigna 2018).
//  * Uniform: U = (next() >> 11) * 2^-53, in [0, 1), exact.
//  * Gaussian (Marsaglia's polar method): repeat { u = 2*U1 - 1; v = 2*U2 - 1 (U1 drawn first; both
//    exact); s = u*u + v*v } while (s >= 1 or s == 0); f = sqrt((-2 * detLog(s)) / s) (sqrt is
//    correctly rounded by IEEE-754); the sample returned is stddev * (u*f), and v*f is cached as
//    the spare: the next call returns stddev * (v*f) without drawing. Then the cycle repeats.
//  * detLog / detExp: the fdlibm 5.3 algorithms __ieee754_log / __ieee754_exp (Sun, 1993/2004;
//    also Java's StrictMath.log / exp), re-implemented with + - * / and exact bit-field access, so
//    their results equal those functions bit for bit. Error < 1 ulp.
//  * Disturbance: one GaussianNoise stream with stddev = sqrt(dbwToVariance(P)),
//    dbwToVariance(P) = detExp((P / 10) * ln10), ln10 = 0x1.26bb1bbb55516p+1; each control tick
//    consumes three consecutive samples in the order d1, d2, d3.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <optional>

namespace fsmc::sim {

/// Natural logarithm, bit-identical everywhere (fdlibm algorithm). log(0) = -inf, log(x<0) = NaN.
double detLog(double x) noexcept;

/// Exponential, bit-identical everywhere (fdlibm algorithm). Overflows to +inf above ~709.78.
double detExp(double x) noexcept;

/// Noise power [dBW] to variance [W]: 10^(P/10), computed as detExp((P / 10) * ln10).
double dbwToVariance(double powerDbw) noexcept;

/// One splitmix64 step: advances `state` and returns the next output.
std::uint64_t splitMix64(std::uint64_t& state) noexcept;

/// xoshiro256** 1.0 pseudo-random generator (Blackman & Vigna), seeded through splitmix64.
class Xoshiro256ss {
public:
    explicit Xoshiro256ss(std::uint64_t seed) noexcept;
    /// Generator with the raw state s[0..3] (must not be all zero); for tests against reference vectors.
    static Xoshiro256ss fromState(const std::array<std::uint64_t, 4>& s) noexcept;

    std::uint64_t next() noexcept;
    /// Uniform double in [0, 1): (next() >> 11) * 2^-53.
    double uniform01() noexcept;
    const std::array<std::uint64_t, 4>& state() const noexcept { return s_; }

private:
    Xoshiro256ss() noexcept = default;
    std::array<std::uint64_t, 4> s_{};
};

/// N(0, stddev^2) samples by Marsaglia's polar method; the spare of each pair is returned next.
class GaussianNoise {
public:
    /// stddev in the unit of the samples (e.g. [rad/s^2]).
    GaussianNoise(std::uint64_t seed, double stddev) noexcept;
    /// One sample.
    double next() noexcept;
    double stddev() const noexcept { return stddev_; }

private:
    Xoshiro256ss rng_;
    double stddev_;
    double spare_ = 0.0;  ///< v*f of the last pair, unscaled
    bool hasSpare_ = false;
};

/// Per-tick disturbance d = (d1, d2, d3) [rad/s^2] for the three axes, from one GaussianNoise stream.
class DisturbanceGenerator {
public:
    /// powerDbw: noise power [dBW] per axis (variance 10^(P/10) [rad^2/s^4]); nullopt = noise off.
    DisturbanceGenerator(std::uint64_t seed, std::optional<double> powerDbw) noexcept;
    /// The disturbance for the next control tick [rad/s^2] (exact zeros when disabled).
    Eigen::Vector3d next() noexcept;
    bool enabled() const noexcept { return enabled_; }
    /// Standard deviation per axis [rad/s^2]; 0 when disabled.
    double stddev() const noexcept { return noise_.stddev(); }

private:
    bool enabled_;
    GaussianNoise noise_;
};

}  // namespace fsmc::sim
