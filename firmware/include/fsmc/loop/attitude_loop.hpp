// The fixed-step attitude loop: each tick reads the attitude through the HAL, runs the controller
// and sends the moment command as a CAN frame. It owns no time: the caller ticks it at the loop
// rate (a timer interrupt on the board, the lock-step simulator on the host).
#pragma once

#include "fsmc/can/e2e.hpp"
#include "fsmc/can/protocol.hpp"
#include "fsmc/hal/attitude_sensor.hpp"
#include "fsmc/hal/can.hpp"
#include "fsmc/hal/clock.hpp"
#include "fsmc/math/fixed.hpp"
#include "fsmc/math/scalar.hpp"

#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <type_traits>

namespace fsmc::loop {

/// Counters the loop keeps; nothing it drops goes uncounted.
struct LoopStatus {
    std::uint64_t ticks = 0;           ///< ticks run
    std::uint64_t sensorMisses = 0;    ///< ticks without a sensor sample (zero moments were sent)
    std::uint64_t txWouldBlock = 0;    ///< command frames the bus could not take
    std::uint64_t txErrors = 0;        ///< command frames the bus refused with an error
    std::uint64_t saturatedFrames = 0; ///< command frames with a moment clamped (limit or frame range)
    std::array<std::uint64_t, 3> saturatedAxis{};  ///< per axis l, m, n: ticks its moment was clamped
    std::uint64_t nonFiniteInputs = 0;   ///< sensor samples with a NaN/Inf (not used: zero moments)
    std::uint64_t nonFiniteOutputs = 0;  ///< updates whose moments came out NaN/Inf (zero sent, law reset)
    std::uint64_t pitchLimitedTicks = 0;  ///< ticks with |theta| beyond the law's pitch limit
    std::uint64_t arithmeticOverflows = 0; ///< ticks in which Q-format arithmetic saturated
    std::uint8_t counter = 0;          ///< alive counter of the last frame sent
};

/// Loop settings.
struct LoopConfig {
    /// Actuator limits |l|, |m|, |n| [N m]; a larger command is clamped to it and flagged, whatever
    /// the law (a law with an integrator is told them: setMomentLimit). The default is the
    /// MOMENT_CMD frame's own range (3.2767 N m); <= 0 holds that axis at zero.
    std::array<float, 3> momentLimit{can::kMomentFrameHi<float>, can::kMomentFrameHi<float>,
                                     can::kMomentFrameHi<float>};
    /// MOMENT_CMD must be on the wire within this of its tick [µs] (CanBus::sendBy: a bus that
    /// queues frames, bxCAN, drops it then, so a bus back from bus-off never carries a stale
    /// command; the next tick's replaces it); 0: no deadline (send).
    std::uint32_t commandDeadlineUs = 0;
};

template <class Controller>
class AttitudeLoop {
public:
    using T = typename Controller::Scalar;
    using Output = typename Controller::Output;

    AttitudeLoop(const LoopConfig& cfg, hal::AttitudeSensor& sensor, hal::CanBus& bus,
                 const hal::Clock& clock, Controller& controller) noexcept
        : cfg_(cfg), sensor_(sensor), bus_(bus), clock_(clock), ctl_(controller) {
        setConfig(cfg);
    }

    /// New settings between two ticks (live tuning), converted as at construction.
    void setConfig(const LoopConfig& cfg) noexcept {
        using Convert = math::ScalarConvert<T>;
        cfg_ = cfg;
        math::Vec3<T> limit;
        for (Eigen::Index i = 0; i < 3; ++i) {
            limit(i) = Convert::fromFloat(cfg.momentLimit[static_cast<std::size_t>(i)]);
        }
        limits_ = can::momentLimits(limit);
        // A law with an integrator (the PID) is told the limits this loop enforces after it, for
        // its anti-windup: one limit for every law, applied here.
        if constexpr (requires { ctl_.setMomentLimit(limits_.hi); }) ctl_.setMomentLimit(limits_.hi);
    }

    /// One control period: update() then transmit(). Never blocks; safe from a timer interrupt.
    void tick() noexcept {
        update();
        transmit();
    }

    /// The computing half of a tick: read the sensor, run the controller, encode the command.
    void update() noexcept { compute(true); }

    /// update() without packing the MOMENT_CMD frame (its saturation count and alive counter
    /// still kept): for a node that commands over another protocol and never calls transmit()
    /// (DroneCAN: RawCommand and ArrayCommand from lastCommand()), the E2E-protected frame is work
    /// for nothing. transmit() after it would send the last packed frame again.
    void updateWithoutFrame() noexcept { compute(false); }

private:
    void compute(bool packFrame) noexcept {
        ++status_.ticks;
        lastTickUs_ = clock_.nowMicros();
        math::Vec3<T> moment = math::Vec3<T>::Zero();
        math::Vec3<T> euler, omega;
        lastValid_ = false;
        const Got got = readSample(euler, omega);
        if (got == Got::Miss) {
            ++status_.sensorMisses;  // fail safe: no attitude, no moment
        } else if (got == Got::NonFinite) {
            ++status_.nonFiniteInputs;  // a broken sample is no sample
        } else {
            const Output& out = ctl_.update(euler, omega);
            if (out.pitchLimited) ++status_.pitchLimitedTicks;
            if (finite(out.moment)) {
                moment = out.moment;
                lastValid_ = true;
            } else {
                // Cannot happen for a finite sample (the law limits pitch inside tan/sec), but no
                // NaN/Inf may reach an actuator nor stay in the law's Sdot filter: zero and reset.
                ++status_.nonFiniteOutputs;
                ctl_.reset();
            }
        }
        if (!armed_) moment = math::Vec3<T>::Zero();  // disarmed: the law runs, the actuators get 0
        const can::MomentCommandRaw raw = can::scaleMomentCommand(moment, limits_);
        if (raw.saturated != 0) ++status_.saturatedFrames;
        for (std::size_t i = 0; i < 3; ++i) {
            if ((raw.saturated >> i) & 1u) ++status_.saturatedAxis[i];
        }
        if (math::ScalarStatus<T>::takeOverflow()) ++status_.arithmeticOverflows;
        status_.counter = counter_.next();
        const std::uint8_t counter = counter_.take();
        if (packFrame) frame_ = can::packMomentCommand(raw, counter);
        lastCommand_ = limits_.clamp(moment);
    }

public:
    /// The sending half: put the command frame of the last update() on the bus.
    void transmit() noexcept {
        const hal::IoResult r =
            cfg_.commandDeadlineUs != 0 ? bus_.sendBy(frame_, lastTickUs_ + cfg_.commandDeadlineUs) : bus_.send(frame_);
        switch (r) {
            case hal::IoResult::Done: break;
            case hal::IoResult::WouldBlock: ++status_.txWouldBlock; break;
            case hal::IoResult::Error: ++status_.txErrors; break;
        }
    }

    /// Armed: the controller's moments are sent; disarmed: zero moments (the law keeps running so
    /// its Sdot estimate is warm when armed again). A new loop is armed.
    void setArmed(bool armed) noexcept { armed_ = armed; }
    [[nodiscard]] bool armed() const noexcept { return armed_; }

    [[nodiscard]] const LoopStatus& status() const noexcept { return status_; }
    [[nodiscard]] const LoopConfig& config() const noexcept { return cfg_; }
    /// The controller's internals of the last tick (valid when lastTickHadSample()).
    [[nodiscard]] const Output& lastOutput() const noexcept { return ctl_.lastOutput(); }
    [[nodiscard]] bool lastTickHadSample() const noexcept { return lastValid_; }
    /// The moments the last tick commanded, after the actuator limits, before encoding [N m].
    [[nodiscard]] const math::Vec3<T>& lastCommand() const noexcept { return lastCommand_; }
    [[nodiscard]] std::uint64_t lastTickMicros() const noexcept { return lastTickUs_; }
    [[nodiscard]] Controller& controller() noexcept { return ctl_; }
    /// The actuator limits in use [N m] (upper; the lower ones are their negatives, or -3.2768).
    [[nodiscard]] const math::Vec3<T>& momentLimit() const noexcept { return limits_.hi; }

private:
    /// NaN/Inf test on the IEEE bits (integer operations only: the Q-format build has no float op).
    enum class Got : std::uint8_t { Miss, NonFinite, Sample };
    /// The sensor's sample in T. A Q16 law takes a Q16 sensor's raw values when it offers them
    /// (readQ16: the values read() gives, converted, bit for bit, without the float round trip);
    /// otherwise the HAL boundary: float SI -> T.
    Got readSample(math::Vec3<T>& euler, math::Vec3<T>& omega) noexcept {
        if constexpr (std::is_same_v<T, fixed::Q16>) {
            hal::AttitudeSampleQ16& q = q16_;  // a member: not a 32-byte zeroed local per tick
            const hal::Q16Read r = sensor_.readQ16(q);
            if (r == hal::Q16Read::None) return Got::Miss;
            if (r == hal::Q16Read::Sample) {
                for (std::size_t i = 0; i < 3; ++i) {
                    euler(static_cast<Eigen::Index>(i)) = T::fromRaw(q.euler[i]);
                    omega(static_cast<Eigen::Index>(i)) = T::fromRaw(q.rates[i]);
                }
                return Got::Sample;
            }
        }
        hal::AttitudeSample x{};
        if (!sensor_.read(x)) return Got::Miss;
        if (!finite(x)) return Got::NonFinite;
        using Convert = math::ScalarConvert<T>;
        euler = math::Vec3<T>(Convert::fromFloat(x.phi), Convert::fromFloat(x.theta), Convert::fromFloat(x.psi));
        omega = math::Vec3<T>(Convert::fromFloat(x.p), Convert::fromFloat(x.q), Convert::fromFloat(x.r));
        return Got::Sample;
    }

    static bool finite(float v) noexcept {
        return (std::bit_cast<std::uint32_t>(v) & 0x7F80'0000u) != 0x7F80'0000u;
    }
    static bool finite(const hal::AttitudeSample& x) noexcept {
        return finite(x.phi) && finite(x.theta) && finite(x.psi) && finite(x.p) && finite(x.q) && finite(x.r);
    }
    static bool finite(const math::Vec3<T>& m) noexcept {
        using std::isfinite;
        return isfinite(m(0)) && isfinite(m(1)) && isfinite(m(2));
    }

    LoopConfig cfg_;
    hal::AttitudeSensor& sensor_;
    hal::CanBus& bus_;
    const hal::Clock& clock_;
    Controller& ctl_;
    LoopStatus status_{};
    can::MomentLimits<T> limits_;
    math::Vec3<T> lastCommand_ = math::Vec3<T>::Zero();
    std::uint64_t lastTickUs_ = 0;
    can::AliveCounter counter_{};
    bool lastValid_ = false;
    bool armed_ = true;
    hal::CanFrame frame_{};
    hal::AttitudeSampleQ16 q16_{};  ///< readSample's Q16 sample (a Q16 law's)
};

}  // namespace fsmc::loop
