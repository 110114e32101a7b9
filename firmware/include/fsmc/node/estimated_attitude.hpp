// The flight controller's attitude source with `sensors` `imu`: raw IMU and magnetometer samples
// in (IMU_GYRO + IMU_ACCEL and MAG on the fsmc protocol, ahrs.RawIMU and
// ahrs.MagneticFieldStrength2 on DroneCAN), the attitude estimator (estimation/) run once per IMU
// sample, its estimate held for the loop as an hal::AttitudeSample (the loop's HAL boundary, as
// HeldSample is with `sensors` `state`). docs/estimator.md, "In the FC".
//
// Q16: the estimator runs on integers only; its Euler angles and rates travel in the float
// AttitudeSample exactly (|angle| <= pi and |rate| <= the gyro's range need at most 22 of float's
// 24 significand bits in Q16) through an integer conversion (floatOfFixed: no float arithmetic),
// so the loop's ScalarConvert gives back the estimator's raw values bit for bit; a Q16 loop takes
// those raw values through readQ16() without the round trip (the same bits). The raw samples
// enter the estimator as the HAL's float arrays (its overloads convert with integers only and
// refuse a NaN/Inf on its bits).
#pragma once

#include "fsmc/estimation/attitude_estimator.hpp"
#include "fsmc/estimation/estimator_config.hpp"
#include "fsmc/hal/attitude_sensor.hpp"
#include "fsmc/hal/imu.hpp"
#include "fsmc/math/fixed.hpp"
#include "fsmc/math/q16.hpp"
#include "fsmc/math/scalar.hpp"

#include <bit>
#include <cstdint>
#include <type_traits>

namespace fsmc::node {

/// A Q-format value as the nearest float (ties to even, as a conversion int -> float; exact when
/// the raw value's magnitude has at most 24 significant bits), with integer operations only: the
/// value static_cast<float> gives, without a float operation. A float is itself.
template <class T>
[[nodiscard]] constexpr float floatOfFixed(T v) noexcept {
    if constexpr (fixed::isFixed<T>) {
        const auto raw = static_cast<std::int64_t>(v.raw());
        if (raw == 0) return 0.0f;
        const bool negative = raw < 0;
        std::uint64_t m = static_cast<std::uint64_t>(negative ? -raw : raw);
        int msb = 63 - std::countl_zero(m);
        if (msb > 23) {  // more bits than float's significand: round to 24, ties to even
            const int drop = msb - 23;
            const std::uint64_t half = std::uint64_t{1} << (drop - 1);
            m = (m + half - 1 + ((m >> drop) & 1u)) >> drop;
            if (m == (std::uint64_t{1} << 24)) {
                m >>= 1;
                ++msb;
            }
        } else {
            m <<= (23 - msb);
        }
        // |v| = (m / 2^23) * 2^(msb - F), m in [2^23, 2^24).
        const int exponent = msb - T::fracBits + 127;
        if (exponent <= 0) return 0.0f;  // below float's normal range (not for Q16)
        const std::uint32_t bits = (negative ? 0x8000'0000u : 0u) | (static_cast<std::uint32_t>(exponent) << 23) |
                                   (static_cast<std::uint32_t>(m) & 0x7F'FFFFu);
        return std::bit_cast<float>(bits);
    } else {
        return static_cast<float>(v);
    }
}

/// What a trajectory row shows of the FC's estimate (plain floats for the host's rows). `valid`
/// false with `sensors` `state` (no estimator runs) and before the first IMU sample.
struct EstimateReport {
    bool valid = false;
    float phi = 0.0f, theta = 0.0f, psi = 0.0f;  ///< the estimate's Euler angles (Z-Y-X) [rad]
    float bp = 0.0f, bq = 0.0f, br = 0.0f;       ///< the gyro-bias estimate [rad/s]
    std::uint16_t faults = 0;                    ///< estimation::kEst* bits of the last update
    bool aligned = false;                        ///< initial alignment done
    friend constexpr bool operator==(const EstimateReport&, const EstimateReport&) noexcept = default;
};

/// The FC's attitude source with sensors imu: raw samples in, the estimator run per IMU sample,
/// the estimate held for the loop as an AttitudeSample, usable for `timeoutTicks` ticks after the
/// IMU sample that made it (ageOneTick() once per tick, as HeldSample). read() gives none while
/// the estimator aligns or holds a fail-safe fault (estimation::kEstFailsafeFaults): the loop then
/// commands zero moments (its sensor fail-safe), and the node reports the estimator's bits.
template <class T>
class EstimatedAttitude final : public hal::AttitudeSensor {
public:
    using Estimator = estimation::AttitudeEstimator<T>;
    using Output = typename Estimator::Output;
    using Vec3 = math::Vec3<T>;

    /// `dt`: the IMU's sample period [s] (one updateImu per sample).
    EstimatedAttitude(const estimation::EstimatorConfig& cfg, double dt, std::uint32_t timeoutTicks) noexcept
        : est_(cfg, dt), timeout_(timeoutTicks) {}

    /// New gains and thresholds between two samples (live parameters): the estimate is kept.
    void configure(const estimation::EstimatorConfig& cfg, double dt) noexcept { est_.configure(cfg, dt); }

    /// One IMU sample: converted to T (integers only in Q16), one estimator update, the result
    /// held (fresh for timeoutTicks ticks).
    void takeImu(const hal::ImuSample& s) noexcept {
        est_.updateImu(s.gyro, s.accel);  // the float arrays: a NaN/Inf refused on its bits
        fresh_ = true;
        age_ = 0;
        stampUs_ = s.stampUs;
        ++imuSamples_;
    }

    /// One magnetometer sample (heading correction; the estimator's magTimeout watches its rate).
    void takeMag(const hal::MagSample& s) noexcept {
        est_.updateMag(s.field);
        ++magSamples_;
    }

    void ageOneTick() noexcept {
        if (age_ < 0xFFFF'FFFFu) ++age_;
    }

    /// The estimate as the loop reads it: false before the first IMU sample, when the newest is
    /// older than timeoutTicks, while aligning or in a fail-safe fault.
    bool read(hal::AttitudeSample& out) noexcept override {
        if (!usable()) return false;
        const Output& o = est_.output();
        out.phi = floatOfFixed(o.euler(0));
        out.theta = floatOfFixed(o.euler(1));
        out.psi = floatOfFixed(o.euler(2));
        out.p = floatOfFixed(o.rates(0));
        out.q = floatOfFixed(o.rates(1));
        out.r = floatOfFixed(o.rates(2));
        out.stampUs = stampUs_;
        return true;
    }

    /// The estimate's raw Q16 values for the loop of a Q16 law (no float round trip): what read()
    /// gives converted back, bit for bit, since each value is taken only when a float holds it
    /// exactly (|raw| < 2^24; else UseFloat, and the loop reads the floats). UseFloat in float.
    hal::Q16Read readQ16(hal::AttitudeSampleQ16& out) noexcept override {
        if constexpr (!std::is_same_v<T, fixed::Q16>) {
            (void)out;
            return hal::Q16Read::UseFloat;
        } else {
            if (!usable()) return hal::Q16Read::None;
            const Output& o = est_.output();
            constexpr std::int32_t kExact = std::int32_t{1} << 24;
            for (std::size_t i = 0; i < 3; ++i) {
                const auto k = static_cast<Eigen::Index>(i);
                const std::int32_t e = o.euler(k).raw();
                const std::int32_t w = o.rates(k).raw();
                if (e <= -kExact || e >= kExact || w <= -kExact || w >= kExact) return hal::Q16Read::UseFloat;
                out.euler[i] = e;
                out.rates[i] = w;
            }
            out.stampUs = stampUs_;
            return hal::Q16Read::Sample;
        }
    }

    /// The estimate would be flown: fresh, aligned and without a fail-safe fault.
    [[nodiscard]] bool usable() const noexcept {
        const Output& o = est_.output();
        return fresh_ && age_ <= timeout_ && o.aligned && (o.faults & estimation::kEstFailsafeFaults) == 0;
    }

    /// Back to aligning, no sample held (a restart, a new start).
    void reset() noexcept {
        est_.reset();
        fresh_ = false;
        age_ = 0;
    }

    void setTimeout(std::uint32_t ticks) noexcept { timeout_ = ticks; }

    [[nodiscard]] const Output& estimate() const noexcept { return est_.output(); }
    [[nodiscard]] const Estimator& estimator() const noexcept { return est_; }
    /// The estimator's fault bits after the last update (kEstAligning before the first).
    [[nodiscard]] std::uint16_t faults() const noexcept { return est_.output().faults; }
    /// Time stamp of the newest IMU sample [µs on the loop's clock].
    [[nodiscard]] std::uint64_t stampUs() const noexcept { return stampUs_; }
    [[nodiscard]] std::uint64_t imuSamples() const noexcept { return imuSamples_; }
    [[nodiscard]] std::uint64_t magSamples() const noexcept { return magSamples_; }

    /// The estimate as plain floats for the host's rows (valid once an IMU sample came).
    [[nodiscard]] EstimateReport report() const noexcept {
        const Output& o = est_.output();
        EstimateReport r;
        r.valid = imuSamples_ != 0;
        r.phi = floatOfFixed(o.euler(0));
        r.theta = floatOfFixed(o.euler(1));
        r.psi = floatOfFixed(o.euler(2));
        r.bp = floatOfFixed(o.bias(0));
        r.bq = floatOfFixed(o.bias(1));
        r.br = floatOfFixed(o.bias(2));
        r.faults = o.faults;
        r.aligned = o.aligned;
        return r;
    }

private:
    Estimator est_;
    std::uint64_t stampUs_ = 0;
    std::uint64_t imuSamples_ = 0;
    std::uint64_t magSamples_ = 0;
    std::uint32_t timeout_;
    std::uint32_t age_ = 0;
    bool fresh_ = false;
};

}  // namespace fsmc::node
