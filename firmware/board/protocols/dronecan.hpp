// The DroneCAN images (fsmc-fw-dronecan-float, fsmc-fw-dronecan-q16): the flight controller as a
// DroneCAN (UAVCAN v0) node, node::DronecanFcNode, on the same SLCAN line (extended frames, 'T'
// records), at DroneCAN's 500 Hz (node::kDronecanPeriodS), one tick per ahrs.Solution. What
// main.cpp needs of a protocol: the compiled-in configuration, the node it composes (a
// node::FlightControllerNode), and what FSMC-READY and FSMC-STATS add (with FSMC_SEMIHOSTING, the
// node probe below). CMake picks this header for the images named dronecan-* (FSMC_BOARD_PROTOCOL).
#pragma once

#include "../board_config.hpp"
#include "../board_support.hpp"
#include FSMC_BOARD_TRAITS  // boards/<FSMC_BOARD>.hpp: the drivers (hal::drivers)

#include "fsmc/control/controller_config.hpp"
#include "fsmc/control/mixer.hpp"
#include "fsmc/estimation/attitude_estimator.hpp"
#include "fsmc/dronecan/node_io.hpp"
#include "fsmc/dronecan/transport.hpp"
#include "fsmc/hal/can.hpp"
#include "fsmc/hal/clock.hpp"
#include "fsmc/node/dronecan_fc_node.hpp"
#include "fsmc/node/fc_config.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <new>
#include <type_traits>

/// FSMC-READY's words after the numeric ("FSMC-READY q16 dronecan").
#define FSMC_FW_PROTOCOL_WORDS " dronecan"

namespace fsmc::board::protocol {
namespace {  // NOLINT(cert-dcl59-cpp,google-build-namespaces): one translation unit (main.cpp)

/// The compiled-in configuration: board::kFcConfig at DroneCAN's rate (dt = 2 ms: the bus-load
/// rule of node::kDronecanPeriodS; 4 ms on raw samples, node::kDronecanImuPeriodS), as the host's
/// DroneCAN profile flies it.
constexpr node::FcConfig kFcConfig = [] {
    node::FcConfig c = board::kFcConfig;
    c.controller.dt = c.sensors == node::SensorSource::Imu ? node::kDronecanImuPeriodS : node::kDronecanPeriodS;
    return c;
}();

template <class Controller>
using FcNode = node::DronecanFcNode<Controller>;

/// The frames the node takes: every extended frame (the reassembler sorts them).
inline constexpr auto& kFilters = dronecan::kDronecanFilters;
/// DroneCAN's redundant transport: two interfaces where the link has them (bxCAN's CAN1 and CAN2).
inline constexpr std::size_t kMaxInterfaces = 2;
/// The node's clock runs while no ahrs.Solution comes (NodeStatus, SafetyState and ArmingStatus on
/// their timers, the transfer-ID timeout): the bxCAN link's clock is free-running anyway; the
/// SLCAN line's follows the cycle counter after half a second of silence (SilenceClock).
inline constexpr bool kClockRunsWhileSilent = true;

/// The node's unique ID for GetNodeInfo: the STM32F4's 96-bit device UID (RM0090 39.1, at
/// 0x1FFF7A10), 12 bytes, padded with zeros to DroneCAN's 16. Only with FSMC_BOARD_UID=1 (CMake
/// option FSMC_BOARD_UID): QEMU's netduinoplus2 maps nothing there, the read is a bus fault and
/// the core locks up, so the images for QEMU report zeros.
node::NodeIdentity boardIdentity() noexcept {
    node::NodeIdentity id;
#if FSMC_BOARD_UID
    const volatile std::uint8_t* uid = reinterpret_cast<const volatile std::uint8_t*>(0x1FFF7A10u);
    for (std::size_t i = 0; i < 12; ++i) id.uniqueId[i] = uid[i];
#endif
    return id;
}

/// The flight node on `bus` (built in place: `static FcNode<C> fc = makeNode(...)`), from
/// kFcConfig (the node derives its settings itself). The board has no parameter storage: SAVE and
/// ERASE answer ok = false (docs/dronecan.md).
template <class Controller, std::size_t Interfaces>
FcNode<Controller> makeNode(const node::FcNodeConfig& /*settings*/, std::array<hal::CanBus*, Interfaces> buses,
                            const hal::Clock& clock, Controller& ctl) noexcept {
    static_assert(Interfaces == 1 || Interfaces == 2);
    static node::RangeCheckHooks<control::kKindOf<Controller>> hooks;
    static const node::NodeIdentity identity = boardIdentity();
    if constexpr (Interfaces == 2) {
        return FcNode<Controller>(kFcConfig, *buses[0], *buses[1], clock, ctl, hooks, identity);
    } else {
        return FcNode<Controller>(kFcConfig, *buses[0], clock, ctl, hooks, identity);
    }
}

/// Right before the measured tick: nothing (the fsmc images need a scheduling barrier there).
inline void beforeMeasuredTick() noexcept {}

/// The FSMC-STATS line's size (the node probe's figures make it longer).
constexpr std::size_t kStatsLineBytes = 768;

#if FSMC_SEMIHOSTING
namespace st = fsmc::hal::drivers;

/// The node probe's bus: frames push()ed are received in order; what the node sends is counted
/// and dropped (the link's cost is not the node's).
class RamBus final : public hal::CanBus {
public:
    bool push(const hal::CanFrame& f) noexcept {
        if (n_ == q_.size()) return false;
        q_[(head_ + n_++) % q_.size()] = f;
        return true;
    }
    hal::IoResult send(const hal::CanFrame&) noexcept override {
        ++counters_.txFrames;
        return hal::IoResult::Done;
    }
    hal::IoResult receive(hal::CanFrame& f) noexcept override {
        if (n_ == 0) return hal::IoResult::WouldBlock;
        f = q_[head_];
        head_ = (head_ + 1) % q_.size();
        --n_;
        ++counters_.rxFrames;
        return hal::IoResult::Done;
    }
    [[nodiscard]] const hal::BusCounters& counters() const noexcept override { return counters_; }

private:
    std::array<hal::CanFrame, 8> q_{};
    std::size_t head_ = 0, n_ = 0;
    hal::BusCounters counters_{};
};

struct NodeProbe {
    CycleStats rx, tick, mix;
    CycleStats est, estMag;  ///< sensors imu: the estimator's updateImu and updateMag alone
    std::uint64_t samples = 0, framesSent = 0;
};

/// The probe's ahrs.Solution from node 20 (the vehicle's AHRS), framed at compile time (the
/// encoder is the vehicle's, not the FC's: it stays out of the image). 20 deg roll, -10 deg pitch,
/// 5 deg yaw, rates (0.1, -0.2, 0.3) rad/s; five frames.
constexpr std::array<hal::CanFrame, 5> kProbeSolution = [] {
    dronecan::AhrsSolution s{};
    s.orientation_xyzw = {0.1736f, -0.0749f, 0.0580f, 0.9801f};
    s.angular_velocity = {0.1f, -0.2f, 0.3f};
    dronecan::Payload<dronecan::AhrsSolution> p;
    (void)dronecan::encode(s, p);
    dronecan::TxTransfer t{};
    t.dataTypeId = dronecan::AhrsSolution::kDataTypeId;
    t.signature = dronecan::AhrsSolution::kSignature;
    t.source = 20;
    t.payload = p.view();
    std::array<hal::CanFrame, 5> frames{};
    (void)dronecan::encodeTransfer(t, frames);
    return frames;
}();

/// The probe's raw samples (sensors imu) from node 20: an IMU 20 deg rolled and 10 deg pitched down
/// at rest in the accelerometer, specific force g (sin theta, -sin phi cos theta, -cos phi cos theta)
/// = (-1.703, -3.303, -9.075) m/s^2, the gyro (0.1, -0.2, 0.3) rad/s, their integrals over 2 ms;
/// four samples whose gyro differs in the last float16 digits, taken in turn (a sample repeated bit
/// for bit would be a stuck gyro to the estimator). ahrs.RawIMU: 47 bytes, seven frames.
constexpr std::size_t kProbeImuFrames = 7;
constexpr std::size_t kProbeImuVariants = 4;
constexpr std::array<std::array<hal::CanFrame, kProbeImuFrames>, kProbeImuVariants> kProbeRawImu = [] {
    std::array<std::array<hal::CanFrame, kProbeImuFrames>, kProbeImuVariants> all{};
    for (std::size_t v = 0; v < kProbeImuVariants; ++v) {
        dronecan::AhrsRawIMU m{};
        const float d = 0.0005f * static_cast<float>(v);
        m.integration_interval = 0.002f;
        m.rate_gyro_latest = {0.1f + d, -0.2f - d, 0.3f + d};
        m.rate_gyro_integral = {0.0002f, -0.0004f, 0.0006f};
        m.accelerometer_latest = {-1.703f, -3.303f, -9.075f};
        m.accelerometer_integral = {-0.003406f, -0.006606f, -0.01815f};
        dronecan::Payload<dronecan::AhrsRawIMU> p;
        (void)dronecan::encode(m, p);
        dronecan::TxTransfer t{};
        t.dataTypeId = dronecan::AhrsRawIMU::kDataTypeId;
        t.signature = dronecan::AhrsRawIMU::kSignature;
        t.source = 20;
        t.payload = p.view();
        (void)dronecan::encodeTransfer(t, all[v]);
    }
    return all;
}();
/// The magnetometer beside it (sensors imu): ahrs.MagneticFieldStrength2 from node 20, sensor 0,
/// (0.21, 0.01, 0.42) gauss; one frame, every fifth tick (100 Hz at the node's 500 Hz).
constexpr hal::CanFrame kProbeMag = [] {
    dronecan::AhrsMagneticFieldStrength2 m{};
    m.magnetic_field_ga = {0.21f, 0.01f, 0.42f};
    dronecan::Payload<dronecan::AhrsMagneticFieldStrength2> p;
    (void)dronecan::encode(m, p);
    dronecan::TxTransfer t{};
    t.dataTypeId = dronecan::AhrsMagneticFieldStrength2::kDataTypeId;
    t.signature = dronecan::AhrsMagneticFieldStrength2::kSignature;
    t.source = 20;
    t.payload = p.view();
    std::array<hal::CanFrame, 1> frames{};
    (void)dronecan::encodeTransfer(t, frames);
    return frames[0];
}();
/// The imu probe's ticks before it counts (the estimator's alignment, 0.1 s, and its filters settle).
constexpr std::uint32_t kProbeImuWarmupTicks = 100;
/// Ticks between two magnetometer samples.
constexpr std::uint32_t kProbeMagEvery = 5;

/// The DroneCAN node's own cost, without the SLCAN link (the in-flight tick figure includes the
/// link's text and UART writes, and the receive is spread over the polls that read the UART): a
/// second DronecanFcNode with motors configured (the mixer and esc.RawCommand every tick,
/// ArrayCommand at 100 Hz, NodeStatus once a second) on a RAM bus, 600 ticks (1.2 s) of the
/// image's sensor messages, a new transfer ID each:
///  - sensors state: ahrs.Solution (kProbeSolution, five frames);
///  - sensors imu: ahrs.RawIMU (kProbeRawImu, seven frames) and, every fifth tick,
///    MagneticFieldStrength2 (kProbeMag, one frame), after kProbeImuWarmupTicks uncounted ticks.
///   rx:   poll() for one sample: reassembly with the transfer CRC, the DSDL decode (float16);
///         state: the quaternion to Euler angles; imu: the estimator's update (and the
///         magnetometer's on its ticks); the sample handed to the loop;
///   tick: tick(): the law, the mixer, the commands encoded and framed, NodeStatus when due;
///   mix:  Mixer::mix() alone, on 200 moment vectors;
///   est, estMag (imu): a second estimator's updateImu and updateMag alone on the same samples (as
///         the node gives them: the decoded float arrays), 600 and 120 of them.
/// It runs before the flight; the stack is painted again after it. gnu::cold keeps
/// its own body small; poll(), tick() and mix() stay the out-of-line functions the flight calls.
/// Its node is built in `nodeStorage`, the flight node's (main.cpp), which the flight's node takes
/// over after it: the probe costs no second node's RAM (14 KB).
template <class Controller>
[[gnu::noinline, gnu::cold]] NodeProbe probeDronecanNode(void* nodeStorage) noexcept {
    using Scalar = typename Controller::Scalar;
    NodeProbe r;
    node::FcConfig cfg = kFcConfig;
    cfg.actuators = node::Actuators::Motors;
    // Not on the stack: the node is 14 KB, the stack 8 KB. In the flight node's storage (never
    // destroyed: nothing refers to it once the probe returns, and its destructor does nothing the
    // board needs), the rest static.
    static RamBus bus;
    static TickClock clock;
    static Controller ctl = control::makeController<Controller>(cfg.controller);
    static node::RangeCheckHooks<control::kKindOf<Controller>> hooks;
    node::DronecanFcNode<Controller>& fc = *::new (nodeStorage) node::DronecanFcNode<Controller>(cfg, bus, clock, ctl, hooks);
    const auto periodUs = static_cast<std::uint32_t>(node::fcNodeConfig(cfg).periodNs / 1000u);
    // The transfer ID in the tail byte, as the vehicle counts.
    const auto withTransferId = [](hal::CanFrame f, std::uint32_t id) noexcept {
        f.data[f.dlc - 1] = static_cast<std::uint8_t>((f.data[f.dlc - 1] & ~0x1Fu) | (id & 0x1Fu));
        return f;
    };
    constexpr bool kImu = kFcConfig.sensors == node::SensorSource::Imu;
    const std::uint32_t warmup = kImu ? kProbeImuWarmupTicks : 0;
    std::uint64_t framesBefore = 0;
    for (std::uint32_t k = 0; k < warmup + 600; ++k) {
        if (k == warmup) framesBefore = bus.counters().txFrames;
        if constexpr (kImu) {
            for (const hal::CanFrame& f : kProbeRawImu[k % kProbeImuVariants]) (void)bus.push(withTransferId(f, k));
            if (k % kProbeMagEvery == 0) (void)bus.push(withTransferId(kProbeMag, k / kProbeMagEvery));
        } else {
            for (const hal::CanFrame& f : kProbeSolution) (void)bus.push(withTransferId(f, k));
        }
        const std::uint32_t t0 = st::sysTickNow(st::sysTick());
        const std::uint32_t taken = fc.poll();
        const std::uint32_t t1 = st::sysTickNow(st::sysTick());
        fc.tick();
        const std::uint32_t t2 = st::sysTickNow(st::sysTick());
        clock.advance(periodUs);
        if (k < warmup) continue;
        r.samples += taken;
        r.rx.add(st::elapsedTicks(t0, t1));
        r.tick.add(st::elapsedTicks(t1, t2));
    }
    r.framesSent = bus.counters().txFrames - framesBefore;
    if constexpr (kImu) {
        // The estimator alone, on the samples the node decodes (float16 -> float, as the codec gives them).
        static estimation::AttitudeEstimator<Scalar> est(cfg.estimator, cfg.controller.dt);
        for (std::uint32_t k = 0; k < warmup + 600; ++k) {
            const float d = 0.0005f * static_cast<float>(k % kProbeImuVariants);
            const std::array<float, 3> gyro{dronecan::halfToFloat(dronecan::floatToHalf(0.1f + d)),
                                            dronecan::halfToFloat(dronecan::floatToHalf(-0.2f - d)),
                                            dronecan::halfToFloat(dronecan::floatToHalf(0.3f + d))};
            constexpr std::array<float, 3> accel{dronecan::halfToFloat(dronecan::floatToHalf(-1.703f)),
                                                 dronecan::halfToFloat(dronecan::floatToHalf(-3.303f)),
                                                 dronecan::halfToFloat(dronecan::floatToHalf(-9.075f))};
            constexpr std::array<float, 3> field{dronecan::halfToFloat(dronecan::floatToHalf(0.21f)),
                                                 dronecan::halfToFloat(dronecan::floatToHalf(0.01f)),
                                                 dronecan::halfToFloat(dronecan::floatToHalf(0.42f))};
            asm volatile("" ::"r"(gyro.data()) : "memory");
            const std::uint32_t t0 = st::sysTickNow(st::sysTick());
            est.updateImu(gyro, accel);
            const std::uint32_t t1 = st::sysTickNow(st::sysTick());
            if (k >= warmup) r.est.add(st::elapsedTicks(t0, t1));
            if (k % kProbeMagEvery == 0) {
                const std::uint32_t t2 = st::sysTickNow(st::sysTick());
                est.updateMag(field);
                const std::uint32_t t3 = st::sysTickNow(st::sysTick());
                if (k >= warmup) r.estMag.add(st::elapsedTicks(t2, t3));
            }
        }
        asm volatile("" ::"r"(&est.output()) : "memory");
    }
    control::Mixer<Scalar> mixer = control::makeMixer<Scalar>(cfg.mixer);
    for (int k = 0; k < 200; ++k) {
        const math::Vec3<Scalar> m = control::toVec3<Scalar>({0.001 * k, -0.002 * k, 0.0005 * k});
        const std::uint32_t t0 = st::sysTickNow(st::sysTick());
        const auto& o = mixer.mix(m);
        const std::uint32_t t1 = st::sysTickNow(st::sysTick());
        asm volatile("" ::"r"(&o) : "memory");
        r.mix.add(st::elapsedTicks(t0, t1));
    }
    return r;
}

/// What this protocol adds to FSMC-STATS: the node's samples and transfer CRC errors, and the
/// node probe's figures (pil.instructions reads them).
struct Stats {
    NodeProbe node{};
    std::uint32_t stackBytes = 0;  ///< the probe's stack high-water mark

    /// The node probe, before the flight, its node in `nodeStorage` (the flight node's, built there
    /// after it); true: the stack must be painted again after it (the flight's high-water mark is
    /// its own).
    template <class Controller, std::size_t N>
    bool probe(std::byte (&nodeStorage)[N]) noexcept {
        static_assert(sizeof(node::DronecanFcNode<Controller>) <= N, "the probe's node in the flight node's storage");
        static_assert(std::is_same_v<FcNode<Controller>, node::DronecanFcNode<Controller>>,
                      "the same type as the flight node: its storage's alignment");
        node = probeDronecanNode<Controller>(nodeStorage);
        stackBytes = stackHighWater();
        return true;
    }

    template <class Node>
    char* append(char* p, const Node& fc) const noexcept {
        p = appendText(p, " protocol=dronecan samples=");
        p = appendUint(p, fc.counters().samples);
        p = appendText(p, " crc_mismatches=");
        p = appendUint(p, fc.rxCounters().crcMismatch);
        // The nodes on the bus as the FC saw them: node_bits (NodeStatus vendor code 12..14), the
        // nodes its monitor knows, the receiver's refusals for a full table.
        p = appendText(p, " node_bits=");
        p = appendUint(p, fc.nodeBits());
        p = appendText(p, " nodes_known=");
        p = appendUint(p, fc.nodeMonitor().entries().size());
        p = appendText(p, " rx_table_full=");
        p = appendUint(p, fc.rxCounters().tableFull);
        const auto stat = [&](const char* name, const CycleStats& c) noexcept {
            p = appendText(p, name);
            p = appendText(p, "_cycles_mean=");
            p = appendUint(p, c.n ? c.sum / c.n : 0);
            p = appendText(p, " ");
            p = appendText(p, name);
            p = appendText(p, "_cycles_max=");
            p = appendUint(p, c.max);
        };
        p = appendText(p, " probe_samples=");
        p = appendUint(p, node.samples);
        p = appendText(p, " probe_frames_sent=");
        p = appendUint(p, node.framesSent);
        p = appendText(p, " ");
        stat("probe_rx", node.rx);
        p = appendText(p, " ");
        stat("probe_tick", node.tick);
        p = appendText(p, " ");
        stat("mixer", node.mix);
        if (node.est.n != 0) {  // sensors imu
            p = appendText(p, " ");
            stat("estimator", node.est);
            p = appendText(p, " ");
            stat("estimator_mag", node.estMag);
        }
        p = appendText(p, " probe_stack_bytes=");
        p = appendUint(p, stackBytes);
        return p;
    }
};
#endif

}  // namespace
}  // namespace fsmc::board::protocol
