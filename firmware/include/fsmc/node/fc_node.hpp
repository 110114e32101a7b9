// The flight controller as a CAN node: the attitude loop plus everything that arrives and leaves
// on the bus. It takes ATTITUDE + RATES (the sensor; with sensors imu IMU_GYRO + IMU_ACCEL and MAG
// instead, the estimator's input: estimated_attitude.hpp), SETPOINT and ARM_CMD frames (the IDs of
// can::kFcNodeFilters, which its bus should install), checks each with its end-to-end receiver,
// acts only on good ones, and sends MOMENT_CMD every tick, FC_STATUS, FC_E2E, FC_HEALTH, FC_CAN
// (its own bus's controller state and counts) and FC_TARGET at a lower rate (FC_TARGET also at
// start and whenever the target changes) and the controller telemetry at a configurable rate.
// Firmware code: no heap, no exceptions; the same class runs on the host (virtual bus, SocketCAN)
// and on the board (SLCAN over USART, bxCAN).
// It is built from an FcConfig (fcNodeConfig(), fc_config.hpp, makes its settings) and the
// platform's ParamHooks: it serves the parameter table (fc_params.hpp) through params()
// (param_service.hpp; the fsmc protocol carries no parameter frame: a ground station's MAVLink
// PARAM_* use it), a write retuning it between two ticks as DroneCAN's GetSet retunes
// DronecanFcNode, and shows a ground station its state through groundView() (ground_view.hpp).
#pragma once

#include "fsmc/can/e2e.hpp"
#include "fsmc/can/protocol.hpp"
#include "fsmc/control/controller_config.hpp"
#include "fsmc/control/mixer.hpp"
#include "fsmc/control/sliding_mode.hpp"
#include "fsmc/estimation/estimator_config.hpp"
#include "fsmc/hal/attitude_sensor.hpp"
#include "fsmc/hal/can.hpp"
#include "fsmc/hal/clock.hpp"
#include "fsmc/loop/attitude_loop.hpp"
#include "fsmc/math/scalar.hpp"
#include "fsmc/node/estimated_attitude.hpp"
#include "fsmc/node/fc_config.hpp"
#include "fsmc/node/fc_node_settings.hpp"
#include "fsmc/node/ground_view.hpp"
#include "fsmc/node/param_service.hpp"

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <initializer_list>

namespace fsmc::node {

using can::FcMode;
namespace fault = can::fault;

/// Everything the node counts (besides the loop's own LoopStatus).
struct FcNodeCounters {
    /// Complete sensor samples: ATTITUDE + RATES pairs (sensors state), IMU_GYRO + IMU_ACCEL pairs (imu).
    std::uint64_t samples = 0;
    std::uint64_t unpairedSensorFrames = 0;  ///< sensor frames whose partner never came
    std::uint64_t magSamples = 0;         ///< MAG frames taken (sensors imu)
    /// Good sensor frames of the source not flown: ATTITUDE and RATES with sensors imu, IMU_GYRO,
    /// IMU_ACCEL and MAG with sensors state (not checked further).
    std::uint64_t sensorIgnored = 0;
    std::uint64_t imuClipped = 0;         ///< IMU pairs with a clip flag (an axis at the sensor's or the frame's range)
    std::uint64_t magClipped = 0;         ///< MAG frames with a clip flag
    std::uint64_t estimatorFailsafeTicks = 0;  ///< armed ticks the estimator held a fail-safe fault (zero moments)
    std::uint64_t setpointsAccepted = 0;
    std::uint64_t setpointsRejected = 0;  ///< all reasons (the three below)
    std::uint64_t setpointsNonFinite = 0;     ///< NaN/Inf (possible only through setTarget(), not a frame)
    std::uint64_t setpointsPitchAtLimit = 0;  ///< |theta0| at or beyond the pitch limit
    std::uint64_t setpointsOutOfRange = 0;    ///< |phi0| or |psi0| beyond pi
    std::uint64_t armCommands = 0;
    std::uint64_t foreignFrames = 0;      ///< frames of IDs the FC does not take
    std::uint64_t loopOverruns = 0;       ///< reported by the caller (noteOverrun)
};

/// A flight controller's sensor as its loop reads it: the newest sample, usable for `timeoutTicks`
/// ticks after it came (ageOneTick() once per tick), then none until a fresh one comes. FcNode
/// pairs ATTITUDE + RATES into it, DronecanFcNode puts each ahrs.Solution in.
class HeldSample final : public hal::AttitudeSensor {
public:
    explicit HeldSample(std::uint32_t timeoutTicks) noexcept : timeout_(timeoutTicks) {}
    /// A fresh sample (its stampUs as given).
    void take(const hal::AttitudeSample& s) noexcept {
        sample_ = s;
        valid_ = true;
        age_ = 0;
    }
    void ageOneTick() noexcept {
        if (age_ < 0xFFFFFFFFu) ++age_;
    }
    bool read(hal::AttitudeSample& out) noexcept override {
        if (!valid_ || age_ > timeout_) return false;
        out = sample_;
        return true;
    }
    void setTimeout(std::uint32_t ticks) noexcept { timeout_ = ticks; }
    /// A fresh sample written in place (FcNode's ATTITUDE + RATES pairing fills it without a
    /// copy); its stampUs is the previous one's until setStamp().
    [[nodiscard]] hal::AttitudeSample& fill() noexcept {
        valid_ = true;
        age_ = 0;
        return sample_;
    }
    /// No sample until the next take().
    void clear() noexcept { valid_ = false; }
    [[nodiscard]] std::uint64_t stampUs() const noexcept { return sample_.stampUs; }
    /// The newest sample, usable or not (zero before the first): what a view shows.
    [[nodiscard]] const hal::AttitudeSample& sample() const noexcept { return sample_; }
    void setStamp(std::uint64_t us) noexcept { sample_.stampUs = us; }

private:
    std::uint32_t timeout_;
    bool valid_ = false;
    std::uint32_t age_ = 0;
    hal::AttitudeSample sample_{};
};

/// The fault:: bits of what the loop's counters say happened since the last update().
class LoopFaultWatch {
public:
    [[nodiscard]] std::uint8_t update(const loop::LoopStatus& ls) noexcept {
        std::uint8_t f = 0;
        if (ls.arithmeticOverflows != overflows_) f |= fault::kArithmeticOverflow;
        if (ls.saturatedFrames != saturated_) f |= fault::kActuatorSaturated;
        if (ls.pitchLimitedTicks != pitchLimited_) f |= fault::kPitchLimited;
        if (ls.nonFiniteInputs + ls.nonFiniteOutputs != nonFinite_) f |= fault::kNonFinite;
        if (ls.sensorMisses != sensorMisses_) f |= fault::kSensorTimeout;
        overflows_ = ls.arithmeticOverflows;
        saturated_ = ls.saturatedFrames;
        pitchLimited_ = ls.pitchLimitedTicks;
        nonFinite_ = ls.nonFiniteInputs + ls.nonFiniteOutputs;
        sensorMisses_ = ls.sensorMisses;
        return f;
    }

private:
    std::uint64_t overflows_ = 0, saturated_ = 0, pitchLimited_ = 0, nonFinite_ = 0, sensorMisses_ = 0;
};

template <class Controller>
class FcNode {
public:
    using T = typename Controller::Scalar;

    /// The parameters it serves: those of the law it flies (fc_params.hpp), as DronecanFcNode's.
    static constexpr const auto& kServed = kServedParams<control::kKindOf<Controller>>;

    /// `fc`: the flight controller's configuration (the node's settings are fcNodeConfig(fc));
    /// `ctl` built from fc.controller. `hooks`: what a parameter write asks of the platform (the
    /// host: config.json's validation; the board: RangeCheckHooks), used between ticks only.
    FcNode(const FcConfig& fc, hal::CanBus& bus, const hal::Clock& clock, Controller& ctl, ParamHooks& hooks) noexcept
        : FcNode(fcNodeConfig(fc), fc, bus, clock, ctl, hooks) {}

private:
    FcNode(const FcNodeConfig& cfg, const FcConfig& fc, hal::CanBus& bus, const hal::Clock& clock, Controller& ctl,
           ParamHooks& hooks) noexcept
        : cfg_(cfg),
          bus_(bus),
          clock_(clock),
          ctl_(ctl),
          sensor_(cfg.sensorTimeoutTicks),
          estimated_(cfg.estimator, cfg.imuPeriodS, cfg.sensorTimeoutTicks),
          loop_(cfg.loop, attitudeSource(cfg), bus, clock, ctl),
          attitudeRx_(can::kAttitudeId, cfg.maxDeltaCounter),
          ratesRx_(can::kRatesId, cfg.maxDeltaCounter),
          imuGyroRx_(can::kImuGyroId, cfg.maxDeltaCounter),
          imuAccelRx_(can::kImuAccelId, cfg.maxDeltaCounter),
          magRx_(can::kMagId, cfg.maxDeltaCounter),
          // On-demand frames come from tools that start their counters anywhere: any step forward
          // is accepted, a repeat or a bad CRC is not.
          setpointRx_(can::kSetpointId, 15),
          armRx_(can::kArmCommandId, 15),
          fc_(fc),
          defaults_(hooks.defaults(fc)),
          mixer_(control::makeMixer<float>(fc.mixer)),
          params_(kServed, fc_, defaults_, nullptr, hooks, &FcNode::applyWritten, this) {
        setArmed(cfg.armAtStart);
    }

public:

    /// Take every waiting frame. Returns how many new complete sensor samples arrived.
    std::uint32_t poll() noexcept {
        std::uint32_t samples = 0;
        hal::CanFrame f{};
        const bool imu = cfg_.sensors == SensorSource::Imu;
        while (bus_.receive(f) == hal::IoResult::Done) {
            switch (f.id) {
                case can::kAttitudeId:
                    if (imu) {
                        ++counters_.sensorIgnored;
                    } else if (can::E2eReceiver::accept(attitudeRx_.check(f))) {
                        if (const auto a = can::unpackAttitude(f)) {
                            if (sensor_.takeAttitude(*a, can::e2eCounterOf(f))) {
                                sensor_.held().setStamp(f.timestampUs);
                                ++samples;
                            }
                        }
                    }
                    break;
                case can::kRatesId:
                    if (imu) {
                        ++counters_.sensorIgnored;
                    } else if (can::E2eReceiver::accept(ratesRx_.check(f))) {
                        if (const auto r = can::unpackRates(f)) {
                            if (sensor_.takeRates(*r, can::e2eCounterOf(f))) {
                                sensor_.held().setStamp(f.timestampUs);
                                ++samples;
                            }
                        }
                    }
                    break;
                case can::kImuGyroId:
                    if (!imu) {
                        ++counters_.sensorIgnored;
                    } else if (can::E2eReceiver::accept(imuGyroRx_.check(f))) {
                        if (const auto g = can::unpackImuGyro(f)) {
                            if (imuPair_.takeGyro(*g, can::e2eCounterOf(f))) samples += takeImuPair(f.timestampUs);
                        }
                    }
                    break;
                case can::kImuAccelId:
                    if (!imu) {
                        ++counters_.sensorIgnored;
                    } else if (can::E2eReceiver::accept(imuAccelRx_.check(f))) {
                        if (const auto a = can::unpackImuAccel(f)) {
                            if (imuPair_.takeAccel(*a, can::e2eCounterOf(f))) samples += takeImuPair(f.timestampUs);
                        }
                    }
                    break;
                case can::kMagId:
                    if (!imu) {
                        ++counters_.sensorIgnored;
                    } else if (can::E2eReceiver::accept(magRx_.check(f))) {
                        if (const auto m = can::unpackMag(f)) {
                            estimated_.takeMag(can::magSampleOf(*m, f.timestampUs));
                            ++counters_.magSamples;
                            if (m->clipped != 0) ++counters_.magClipped;
                        }
                    }
                    break;
                case can::kSetpointId:
                    if (can::E2eReceiver::accept(setpointRx_.check(f))) {
                        if (const auto sp = can::unpackSetpoint(f)) applySetpoint(*sp);
                    }
                    break;
                case can::kArmCommandId:
                    if (can::E2eReceiver::accept(armRx_.check(f))) {
                        if (const auto a = can::armRequestOf(f)) {
                            ++counters_.armCommands;
                            setArmed(*a == can::ArmRequest::Arm);
                        }
                    }
                    break;
                default:
                    ++counters_.foreignFrames;
                    break;
            }
        }
        counters_.samples += samples;
        counters_.unpairedSensorFrames = sensor_.unpaired() + imuPair_.unpaired();
        return samples;
    }

    /// One control period. A changed target (FC_TARGET) and telemetry (when due) go out before
    /// MOMENT_CMD, so a receiver that has the command of a tick also has the target it was computed
    /// for and that tick's telemetry (frames of one sender keep their order); status frames follow.
    void tick() noexcept {
        loop_.update();
        ++ticks_;
        if (armed_) mode_ = loop_.lastTickHadSample() ? FcMode::Armed : FcMode::Failsafe;
        if (targetChanged_) sendTarget();
        if (cfg_.telemetryDivider != 0 && ticks_ % cfg_.telemetryDivider == 0) sendTelemetry();
        loop_.transmit();
        sensor_.held().ageOneTick();
        faults_ |= faultWatch_.update(loop_.status());
        if (cfg_.sensors == SensorSource::Imu) {
            estimated_.ageOneTick();
            const std::uint16_t est = estimated_.faults();
            if ((est & ~estimation::kEstAligning) != 0) faults_ |= kEstimatorFault;
            if ((est & estimation::kEstFailsafeFaults) != 0 && armed_) ++counters_.estimatorFailsafeTicks;
        }
        if (cfg_.statusDivider != 0 && ticks_ % cfg_.statusDivider == 0) {
            sendStatus();
            faultsShown_ = faults_;  // what FC_STATUS said (the ground view's)
            faults_ = 0;  // flags say what happened since the last status frame
        }
    }

    /// The caller's pacing found a tick that started late or ran past its period.
    void noteOverrun() noexcept {
        ++counters_.loopOverruns;
        faults_ |= fault::kLoopOverrun;
    }

    /// Armed (Armed until a tick without a usable sample makes it Failsafe) or Disarmed.
    void setArmed(bool armed) noexcept {
        loop_.setArmed(armed);
        armed_ = armed;
        mode_ = armed ? FcMode::Armed : FcMode::Disarmed;
    }

    [[nodiscard]] FcMode mode() const noexcept { return mode_; }
    [[nodiscard]] const FcNodeCounters& counters() const noexcept { return counters_; }
    /// Complete sensor samples (ATTITUDE + RATES pairs; with sensors imu IMU_GYRO + IMU_ACCEL pairs) taken so far.
    [[nodiscard]] std::uint64_t samples() const noexcept { return counters_.samples; }
    /// The estimate for a trajectory row: valid false with sensors state.
    [[nodiscard]] EstimateReport estimate() const noexcept {
        if (cfg_.sensors != SensorSource::Imu) return {};
        return estimated_.report();
    }
    /// The estimator as the node runs it (sensors imu): its output, faults and counters.
    [[nodiscard]] const EstimatedAttitude<T>& estimatedAttitude() const noexcept { return estimated_; }
    [[nodiscard]] const can::E2eCounters& imuGyroE2e() const noexcept { return imuGyroRx_.counters(); }
    [[nodiscard]] const can::E2eCounters& imuAccelE2e() const noexcept { return imuAccelRx_.counters(); }
    [[nodiscard]] const can::E2eCounters& magE2e() const noexcept { return magRx_.counters(); }
    [[nodiscard]] const loop::AttitudeLoop<Controller>& loop() const noexcept { return loop_; }
    [[nodiscard]] const can::E2eCounters& attitudeE2e() const noexcept { return attitudeRx_.counters(); }
    [[nodiscard]] const can::E2eCounters& ratesE2e() const noexcept { return ratesRx_.counters(); }
    [[nodiscard]] const can::E2eCounters& setpointE2e() const noexcept { return setpointRx_.counters(); }
    [[nodiscard]] const can::E2eCounters& armE2e() const noexcept { return armRx_.counters(); }
    /// Time stamp of the newest complete sample [µs on the bus's clock].
    [[nodiscard]] std::uint64_t lastSampleStampUs() const noexcept {
        return cfg_.sensors == SensorSource::Imu ? estimated_.stampUs() : sensor_.held().stampUs();
    }

    /// The configuration it flies: the one built with, changed by every parameter write since.
    [[nodiscard]] const FcConfig& config() const noexcept { return fc_; }
    /// The parameters it serves (a ground station's MAVLink PARAM_*, as DroneCAN's GetSet serves
    /// DronecanFcNode's): a write is checked (range, ParamHooks::accept) and retunes the node
    /// between two ticks: the law keeping its state, the loop's moment limits, the sensor timeout,
    /// the estimator keeping its estimate, the mixer the view computes with. The fsmc protocol has
    /// no restart: a save stores for the next start (the board: no storage, false).
    [[nodiscard]] ParamService& params() noexcept { return params_; }
    [[nodiscard]] const ParamService& params() const noexcept { return params_; }

    /// What a ground station shows (ground_view.hpp), from what the node keeps: faults as FC_STATUS
    /// carries them (since the last one, or'ed with what it said). Motors (actuators motors): the
    /// fsmc protocol's vehicle mixes MOMENT_CMD itself (as the simulated one does, at hover
    /// collective m g); the view shows what the FC's mixer configuration gives for the loop's last
    /// command at hover collective, each motor's ESC command over its full scale (0 .. 8191 ->
    /// 0 .. 1), computed here, not in the tick. The FC does not see the vehicle's motors: this is
    /// its command's share per motor, not a measurement.
    [[nodiscard]] GroundView groundView() const noexcept {
        GroundView v;
        v.armed = armed_;
        v.mode = mode_;
        v.faults = static_cast<std::uint8_t>(faults_ | faultsShown_);
        v.hasSample = loop_.lastTickHadSample();
        fillFlightView<T>(v, cfg_.sensors == SensorSource::Imu ? &estimated_ : nullptr, sensor_.held().sample(),
                          ctl_.target(), loop_.lastCommand(), loop_.status());
        if (drivesMotors(fc_)) {
            control::Mixer<float> mixer = mixer_;  // mix() keeps its output: a copy, the view const
            setMotorView(v, mixer.mix(math::Vec3<float>(v.moment[0], v.moment[1], v.moment[2])));
        }
        v.overruns = counters_.loopOverruns;
        v.lastSampleStampUs = lastSampleStampUs();
        return v;
    }

private:
    /// ParamService's apply step: fly `c` from the next tick (a write between two ticks). The
    /// node's settings follow it (fcNodeConfig: the loop's moment limits and command deadline,
    /// the sensor timeout, the estimator's settings); the law is retuned keeping its state, the
    /// estimator reconfigured keeping its estimate.
    void apply(const FcConfig& c) noexcept {
        fc_ = c;
        control::retuneController(ctl_, fc_.controller);
        const FcNodeConfig n = fcNodeConfig(fc_);
        loop_.setConfig(n.loop);
        sensor_.held().setTimeout(n.sensorTimeoutTicks);
        estimated_.setTimeout(n.sensorTimeoutTicks);
        if (!(n.estimator == cfg_.estimator) || n.imuPeriodS != cfg_.imuPeriodS) {
            estimated_.configure(n.estimator, n.imuPeriodS);
        }
        cfg_ = n;
        mixer_ = control::makeMixer<float>(fc_.mixer);
    }
    static void applyWritten(void* self, const FcConfig& c) noexcept { static_cast<FcNode*>(self)->apply(c); }

    /// The sensor as the loop sees it: the newest ATTITUDE + RATES pair with equal alive counters.
    class Sensor {
    public:
        explicit Sensor(std::uint32_t timeoutTicks) noexcept : held_(timeoutTicks) {}
        bool takeAttitude(const can::AttitudeRaw& a, std::uint8_t counter) noexcept {
            if (haveAttitude_) ++unpaired_;  // the previous one never found its rates
            att_ = a;
            attCounter_ = counter;
            haveAttitude_ = true;
            return pair(true);
        }
        bool takeRates(const can::RatesRaw& r, std::uint8_t counter) noexcept {
            if (haveRates_) ++unpaired_;
            rates_ = r;
            ratesCounter_ = counter;
            haveRates_ = true;
            return pair(false);
        }
        [[nodiscard]] std::uint64_t unpaired() const noexcept { return unpaired_; }
        /// The newest pair, as the loop reads it.
        [[nodiscard]] HeldSample& held() noexcept { return held_; }
        [[nodiscard]] const HeldSample& held() const noexcept { return held_; }

    private:
        bool pair(bool attitudeIsNewer) noexcept {
            if (!(haveAttitude_ && haveRates_)) return false;
            if (attCounter_ != ratesCounter_) {
                // Out of step: drop the older half, keep the newer one and wait for its partner.
                ++unpaired_;
                (attitudeIsNewer ? haveRates_ : haveAttitude_) = false;
                return false;
            }
            hal::AttitudeSample& s = held_.fill();  // filled in place; the caller stamps it (setStamp)
            s.phi = static_cast<float>(att_.value[0]) * static_cast<float>(can::kAttitudeLsb);
            s.theta = static_cast<float>(att_.value[1]) * static_cast<float>(can::kAttitudeLsb);
            s.psi = static_cast<float>(att_.value[2]) * static_cast<float>(can::kAttitudeLsb);
            s.p = static_cast<float>(rates_.value[0]) * static_cast<float>(can::kRateLsb);
            s.q = static_cast<float>(rates_.value[1]) * static_cast<float>(can::kRateLsb);
            s.r = static_cast<float>(rates_.value[2]) * static_cast<float>(can::kRateLsb);
            haveAttitude_ = haveRates_ = false;
            return true;
        }
        can::AttitudeRaw att_{};
        can::RatesRaw rates_{};
        std::uint8_t attCounter_ = 0, ratesCounter_ = 0;
        bool haveAttitude_ = false, haveRates_ = false;
        std::uint64_t unpaired_ = 0;
        HeldSample held_;
    };

    /// IMU_GYRO + IMU_ACCEL with equal alive counters (sensors imu): the newest of each, paired as
    /// ATTITUDE + RATES are; an unmatched one is dropped and counted when a newer comes.
    class ImuPair {
    public:
        bool takeGyro(const can::ImuGyroRaw& g, std::uint8_t counter) noexcept {
            if (haveGyro_) ++unpaired_;
            gyro_ = g;
            gyroCounter_ = counter;
            haveGyro_ = true;
            return pair(true);
        }
        bool takeAccel(const can::ImuAccelRaw& a, std::uint8_t counter) noexcept {
            if (haveAccel_) ++unpaired_;
            accel_ = a;
            accelCounter_ = counter;
            haveAccel_ = true;
            return pair(false);
        }
        [[nodiscard]] const can::ImuGyroRaw& gyro() const noexcept { return gyro_; }
        [[nodiscard]] const can::ImuAccelRaw& accel() const noexcept { return accel_; }
        [[nodiscard]] std::uint64_t unpaired() const noexcept { return unpaired_; }

    private:
        bool pair(bool gyroIsNewer) noexcept {
            if (!(haveGyro_ && haveAccel_)) return false;
            if (gyroCounter_ != accelCounter_) {
                ++unpaired_;
                (gyroIsNewer ? haveAccel_ : haveGyro_) = false;
                return false;
            }
            haveGyro_ = haveAccel_ = false;
            return true;
        }
        can::ImuGyroRaw gyro_{};
        can::ImuAccelRaw accel_{};
        std::uint8_t gyroCounter_ = 0, accelCounter_ = 0;
        bool haveGyro_ = false, haveAccel_ = false;
        std::uint64_t unpaired_ = 0;
    };

    /// A complete IMU pair: one estimator update (the estimate the next tick flies).
    std::uint32_t takeImuPair(std::uint64_t stampUs) noexcept {
        const can::ImuGyroRaw& g = imuPair_.gyro();
        const can::ImuAccelRaw& a = imuPair_.accel();
        estimated_.takeImu(can::imuSampleOf(g, a, stampUs));
        if ((g.clipped | a.clipped) != 0) ++counters_.imuClipped;
        return 1;
    }

    /// What the loop reads: the held ATTITUDE + RATES pair (sensors state) or the estimate (imu).
    hal::AttitudeSensor& attitudeSource(const FcNodeConfig& c) noexcept {
        if (c.sensors == SensorSource::Imu) return estimated_;
        return sensor_.held();
    }

    void applySetpoint(const can::SetpointRaw& sp) noexcept {
        using math::ScalarConvert;
        const math::Vec3<float> t = can::physicalOf<float>(sp, can::kSetpointLsb);
        (void)setTarget(math::Vec3<T>(ScalarConvert<T>::fromFloat(t(0)), ScalarConvert<T>::fromFloat(t(1)),
                                      ScalarConvert<T>::fromFloat(t(2))));
    }

public:
    /// A new target attitude through the node (counted per reason like a SETPOINT frame); a
    /// refused one leaves the last good target in force. No setpoint arriving keeps it too.
    control::TargetCheck setTarget(const math::Vec3<T>& target) noexcept {
        const control::TargetCheck verdict = ctl_.checkTarget(target);
        switch (verdict) {
            case control::TargetCheck::Accepted:
                (void)ctl_.setTarget(target);
                ++counters_.setpointsAccepted;
                targetChanged_ = true;
                return verdict;
            case control::TargetCheck::NonFinite: ++counters_.setpointsNonFinite; break;
            case control::TargetCheck::PitchAtLimit: ++counters_.setpointsPitchAtLimit; break;
            case control::TargetCheck::OutOfRange: ++counters_.setpointsOutOfRange; break;
        }
        ++counters_.setpointsRejected;
        faults_ |= fault::kSetpointRejected;
        return verdict;
    }

private:
    void sendStatus() noexcept {
        can::FcStatusRaw st{};
        st.mode = static_cast<std::uint8_t>(mode_);
        st.faults = faults_;
        st.loopOverruns = can::saturateToUint16(counters_.loopOverruns);
        st.sensorFramesRejected = can::saturateToUint16(
            rejected(attitudeRx_.counters()) + rejected(ratesRx_.counters()) + rejected(imuGyroRx_.counters()) +
            rejected(imuAccelRx_.counters()) + rejected(magRx_.counters()));
        can::E2eCounters all = attitudeRx_.counters();
        for (const auto* rx : {&ratesRx_, &imuGyroRx_, &imuAccelRx_, &magRx_, &setpointRx_, &armRx_}) {
            can::accumulate(all, rx->counters());
        }
        const std::uint8_t c = statusCounter_.take();  // one value for the group
        send(can::packFcStatus(st, c));
        send(can::packFcE2e(can::fcE2eFromCounters(all), c));
        send(can::packFcHealth(health(), c));
        send(can::packFcCan(can::fcCanFromCounters(bus_.counters()), c));  // its own bus's controller
        sendTarget();
    }

    /// FC_TARGET: the target the controller flies.
    void sendTarget() noexcept {
        send(can::encodeFcTarget(ctl_.target(), targetCounter_.take()));
        targetChanged_ = false;
    }

    [[nodiscard]] can::FcHealthRaw health() const noexcept {
        const auto& ls = loop_.status();
        using can::saturateToUint8;
        return can::FcHealthRaw{saturateToUint8(counters_.setpointsNonFinite),
                                saturateToUint8(counters_.setpointsPitchAtLimit),
                                saturateToUint8(counters_.setpointsOutOfRange),
                                saturateToUint8(ls.nonFiniteInputs + ls.nonFiniteOutputs),
                                can::saturateToUint16(ls.saturatedFrames)};
    }

    void sendTelemetry() noexcept {
        const auto& o = loop_.lastOutput();
        const std::uint8_t c = telemCounter_.take();  // one value for the group
        send(can::encodeTelemS(o.s, c));
        send(can::encodeTelemSdot(o.sdot, c));
        send(can::encodeTelemEta(o.eta, c));
    }

    void send(const hal::CanFrame& f) noexcept {  // counted by the bus
        (void)(cfg_.frameDeadlineUs != 0 ? bus_.sendBy(f, clock_.nowMicros() + cfg_.frameDeadlineUs) : bus_.send(f));
    }

    static std::uint64_t rejected(const can::E2eCounters& c) noexcept {
        return std::uint64_t{c.repeated} + c.wrongSequence + c.wrongCrc + c.wrongLength;
    }

    FcNodeConfig cfg_;
    hal::CanBus& bus_;
    const hal::Clock& clock_;
    Controller& ctl_;
    Sensor sensor_;
    EstimatedAttitude<T> estimated_;  ///< the estimate from IMU_GYRO + IMU_ACCEL and MAG (sensors imu)
    ImuPair imuPair_{};
    loop::AttitudeLoop<Controller> loop_;
    can::E2eReceiver attitudeRx_, ratesRx_, imuGyroRx_, imuAccelRx_, magRx_, setpointRx_, armRx_;
    FcNodeCounters counters_{};
    FcMode mode_ = FcMode::Init;
    bool armed_ = false;
    bool targetChanged_ = true;  ///< announce the target with the first tick
    std::uint8_t faults_ = 0;
    std::uint64_t ticks_ = 0;
    LoopFaultWatch faultWatch_{};
    can::AliveCounter statusCounter_{}, telemCounter_{}, targetCounter_{};
    // Below: what the parameters and the ground view need, after the tick's members.
    FcConfig fc_;        ///< the configuration flown (parameter writes change it)
    FcConfig defaults_;  ///< ParamHooks::defaults of the one built with (defaultValue's)
    control::Mixer<float> mixer_;  ///< fc_.mixer's, for groundView() only (not used in the tick)
    ParamService params_;
    std::uint8_t faultsShown_ = 0;  ///< the faults the last FC_STATUS carried
};

}  // namespace fsmc::node
