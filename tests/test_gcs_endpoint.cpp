// The MAVLink ground-station endpoint (node/gcs_endpoint.hpp) on a real FcNode (fsmc protocol) and
// a real DronecanFcNode on the in-process bus, with a loopback ByteLink: this test is the ground
// station. HEARTBEAT's bytes and fields per mode, the streams' rates over 10 s of simulated time,
// the parameter protocol (list, read, set, refusals, names), commands and their acks,
// SET_ATTITUDE_TARGET through the target check, fault STATUSTEXTs, the budget, garbage.
#include "fsmc/control/controller_config.hpp"
#include "fsmc/dronecan/node_io.hpp"
#include "fsmc/hal/host/sim_io.hpp"
#include "fsmc/hal/host/virtual_can_bus.hpp"
#include "fsmc/math/quaternion.hpp"
#include "fsmc/mavlink/messages.hpp"
#include "fsmc/mavlink/packet.hpp"
#include "fsmc/node/dronecan_fc_node.hpp"
#include "fsmc/node/fc_config.hpp"
#include "fsmc/node/fc_node.hpp"
#include "fsmc/node/fc_params.hpp"
#include "fsmc/node/gcs_endpoint.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <cstring>
#include <deque>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace {

using namespace fsmc;
namespace mv = fsmc::mavlink;

/// The test's side of the link: what the ground station sends waits in toFc; what the FC writes
/// lands in fromFc, one packet per write. `accept` bytes per write at most (a full radio buffer).
class Loopback final : public hal::ByteLink {
public:
    std::size_t read(std::uint8_t* dst, std::size_t max) noexcept override {
        std::size_t n = 0;
        while (n < max && !toFc.empty()) {
            dst[n++] = toFc.front();
            toFc.pop_front();
        }
        c_.rxBytes += n;
        return n;
    }
    std::size_t write(const std::uint8_t* src, std::size_t size) noexcept override {
        const std::size_t n = std::min(size, accept);
        fromFc.insert(fromFc.end(), src, src + n);
        packets.emplace_back(src, src + n);
        c_.txBytes += n;
        c_.txDropped += size - n;
        ++writes;
        return n;
    }
    [[nodiscard]] hal::ByteLinkCounters counters() const noexcept override { return c_; }
    std::deque<std::uint8_t> toFc;
    std::vector<std::uint8_t> fromFc;
    std::vector<std::vector<std::uint8_t>> packets;  ///< every write, as written
    std::size_t accept = SIZE_MAX;
    std::uint64_t writes = 0;

private:
    hal::ByteLinkCounters c_{};
};

/// The ground station: QGroundControl's IDs (255, 190), its own parser.
struct Station {
    mv::Parser parser;
    std::vector<mv::Frame> got;
    std::uint8_t seq = 0;
    std::uint8_t sysid = 255, compid = 190;

    template <class M>
    void send(Loopback& l, const M& m) {
        std::array<std::uint8_t, mv::kMaxFrameLen> buf{};
        const std::size_t n = mv::encodeFrame(m, seq++, sysid, compid, buf.data());
        l.toFc.insert(l.toFc.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
    }
    void drain(Loopback& l) {
        mv::Frame f{};
        for (std::uint8_t b : l.fromFc) {
            if (parser.push(b, f)) got.push_back(f);
        }
        l.fromFc.clear();
    }
    template <class M>
    std::vector<M> all() const {
        std::vector<M> out;
        for (const mv::Frame& f : got) {
            M m{};
            if (mv::decodeFrame(f, m)) out.push_back(m);
        }
        return out;
    }
    [[nodiscard]] std::size_t count(std::uint32_t id) const {
        return static_cast<std::size_t>(std::count_if(got.begin(), got.end(), [&](const mv::Frame& f) { return f.h.msgid == id; }));
    }
    void clear() { got.clear(); }
};

mv::CommandLong commandLong(std::uint16_t cmd, float p1 = 0, float p2 = 0, std::uint8_t sys = 1, std::uint8_t comp = 1) {
    mv::CommandLong c{};
    c.command = cmd;
    c.param1 = p1;
    c.param2 = p2;
    c.target_system = sys;
    c.target_component = comp;
    return c;
}

template <std::size_t N>
std::array<char, N> idOf(std::string_view s) {
    std::array<char, N> a{};
    std::copy_n(s.begin(), std::min(s.size(), N), a.begin());
    return a;
}
std::string textOf(const std::array<char, 50>& t) { return std::string(t.data(), strnlen(t.data(), t.size())); }
std::string idText(const std::array<char, 16>& t) { return std::string(t.data(), strnlen(t.data(), t.size())); }

class Hooks final : public node::ParamHooks {
public:
    bool accept(const node::FcConfig& c) noexcept override { return node::paramsInRange(c); }
    bool save(const node::FcConfig& c) noexcept override {
        saved = c;
        ++saves;
        return storage;
    }
    bool erase() noexcept override { return false; }
    node::FcConfig saved{};
    int saves = 0;
    bool storage = true;  ///< false: a board without parameter storage
};

/// The fsmc protocol's FcNode at 1 kHz, its sensor played on the bus, the endpoint on a loopback.
template <class C = control::FuzzySmc<float>>
struct FsmcRig {
    hal::host::SimClock clock;
    hal::host::VirtualCanNetwork net{&clock};
    hal::host::VirtualCanPort* fcPort = net.attach();
    hal::host::VirtualCanPort* tool = net.attach();
    node::FcConfig cfg;
    C ctl = control::makeController<C>(cfg.controller);
    Hooks hooks;
    node::FcNode<C> fc{cfg, *fcPort, clock, ctl, hooks};
    Loopback link;
    node::GcsConfig gcfg;
    node::GcsEndpoint<node::FcNode<C>> gcs{gcfg, fc, link, clock};
    Station station;
    can::AliveCounter counter;
    std::uint64_t k = 0;
    std::array<double, 3> euler{0.1, -0.05, 0.2};

    explicit FsmcRig(node::GcsConfig g = {}, node::FcConfig c = {}) : cfg(c), gcfg(g) {}

    /// One period at t = k ms: sensor (unless `sample` is false), node.poll, gcs.poll, tick, sendDue.
    void step(bool sample = true) {
        clock.set(k * 1000);
        if (sample) {
            const std::uint8_t c = counter.take();
            ASSERT_EQ(tool->send(can::encodeAttitude<double>(Eigen::Vector3d(euler[0], euler[1], euler[2]), c)), hal::IoResult::Done);
            ASSERT_EQ(tool->send(can::encodeRates<double>(Eigen::Vector3d(0.01, 0.02, -0.03), c)), hal::IoResult::Done);
        }
        (void)fc.poll();
        gcs.poll();
        fc.tick();
        gcs.sendDue();
        hal::CanFrame f;
        while (tool->receive(f) == hal::IoResult::Done) {
        }
        station.drain(link);
        ++k;
    }
    void run(std::uint64_t steps, bool sample = true) {
        for (std::uint64_t i = 0; i < steps; ++i) step(sample);
    }
    template <class M>
    void send(const M& m) {
        station.send(link, m);
    }
};

/// The DroneCAN node at 500 Hz with motors, its AHRS on the bus.
template <class C = control::FuzzySmc<float>>
struct DronecanRig {
    hal::host::SimClock clock;
    hal::host::VirtualCanNetwork net{&clock};
    hal::CanBus& fcPort = *net.attach();
    hal::CanBus& toolPort = *net.attach();
    node::FcConfig cfg = [] {
        node::FcConfig c;
        c.controller.dt = node::kDronecanPeriodS;
        c.actuators = node::Actuators::Motors;
        return c;
    }();
    C ctl = control::makeController<C>(cfg.controller);
    Hooks hooks;
    node::NodeIdentity id{"org.fsmc.fc", {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16}, 1, 0};
    node::DronecanFcNode<C> fc{cfg, fcPort, clock, ctl, hooks, id};
    dronecan::NodeIo<4, 400> ahrs{toolPort, 20, {}};
    Loopback link;
    node::GcsConfig gcfg = [this] {
        node::GcsConfig g;
        g.uniqueId = id.uniqueId;
        return g;
    }();
    node::GcsEndpoint<node::DronecanFcNode<C>> gcs{gcfg, fc, link, clock};
    Station station;
    std::uint64_t k = 0;

    void step() {
        clock.set(k * 2000);
        const auto q = math::quaternionFromEuler<double>({0.05, 0.02, 0.1});
        dronecan::AhrsSolution s{};
        s.timestamp.usec = clock.nowMicros();
        s.orientation_xyzw = {static_cast<float>(q.x), static_cast<float>(q.y), static_cast<float>(q.z), static_cast<float>(q.w)};
        s.angular_velocity = {0.0f, 0.0f, 0.0f};
        ASSERT_TRUE(ahrs.publish(s, 8, clock.nowMicros()));
        (void)fc.poll();
        gcs.poll();
        fc.tick();
        gcs.sendDue();
        ahrs.poll(clock.nowMicros(), [](const dronecan::RxTransfer&) {});
        station.drain(link);
        ++k;
    }
    void run(std::uint64_t steps) {
        for (std::uint64_t i = 0; i < steps; ++i) step();
    }
    template <class M>
    void send(const M& m) {
        station.send(link, m);
    }
};

/// CRC-16/MCRF4XX (X.25) of `data` then `extra`, written here from its definition (poly 0x1021
/// reflected, 0x8408; init 0xFFFF; no final xor), independent of the codec's.
std::uint16_t x25(const std::vector<std::uint8_t>& data, std::uint8_t extra) {
    std::uint16_t crc = 0xFFFF;
    auto add = [&](std::uint8_t b) {
        crc ^= b;
        for (int i = 0; i < 8; ++i) crc = static_cast<std::uint16_t>((crc & 1) ? (crc >> 1) ^ 0x8408 : crc >> 1);
    };
    for (std::uint8_t b : data) add(b);
    add(extra);
    return crc;
}

// ---- names -------------------------------------------------------------------------------------

TEST(GcsParamNames, FollowTheStatedRule) {
    EXPECT_EQ(node::mavlinkParamName("fsmc.lambda_x").view(), "LAMBDA_X");
    EXPECT_EQ(node::mavlinkParamName("fsmc.centre_ph").view(), "CENTRE_PH");
    EXPECT_EQ(node::mavlinkParamName("fsmc.mixer.arm_length").view(), "MIXER_ARM_LENGTH");  // 16: no abbreviation
    EXPECT_EQ(node::mavlinkParamName("fsmc.mixer.thrust_expo").view(), "MIXER_THST_EXPO");  // 17 by the rule
    EXPECT_EQ(node::mavlinkParamName("fsmc.sensor_timeout_ticks").view(), "SENSOR_TIMEOUT");
    EXPECT_EQ(node::mavlinkParamName("fsmc.pid.integrator_limit_z").view(), "PID_INT_LIMIT_Z");
    EXPECT_EQ(node::mavlinkParamName("uavcan.dtid-fsmc.AttitudeTarget").view(), "DTID_ATT_TARGET");
    EXPECT_EQ(node::mavlinkParamName("fsmc.a_name_far_too_long").size, 0u);  // 20 characters, no rule
    EXPECT_EQ(node::mavlinkParamName("fsmc.bad name").size, 0u);
    std::set<std::string> ids;
    for (const node::ParamInfo& p : node::kParams) {
        const node::MavParamName n = node::mavlinkParamName(p.name);
        ASSERT_GT(n.size, 0u) << p.name;
        EXPECT_LE(n.size, 16u);
        ids.insert(std::string(n.view()));
    }
    EXPECT_EQ(ids.size(), node::kParams.size());
}

std::string paramTableMarkdown() {
    std::string s = "| index | MAVLink id | bus name | type | unit | laws |\n|---|---|---|---|---|---|\n";
    for (std::size_t i = 0; i < node::kParams.size(); ++i) {
        const node::ParamInfo& p = node::kParams[i];
        const node::ParamSpec& spec = node::kParamSchema[node::paramSlot(i).spec];
        s.append("| ").append(std::to_string(i)).append(" | `").append(node::mavlinkParamName(p.name).view());
        s.append("` | `").append(p.name).append("` | ").append(p.type == node::ParamType::Integer ? "INT32" : "REAL32");
        s.append(" | ").append(spec.unit.empty() ? std::string_view("–") : spec.unit).append(" | ");
        s.append(spec.laws == node::ParamLaws::Pid ? "PID only" : "all").append(" |\n");
    }
    return s;
}

TEST(GcsParamNames, TheDocumentsTableIsTheCodes) {
    std::ifstream f(std::string(FSMC_SOURCE_DIR) + "/docs/mavlink.md");
    ASSERT_TRUE(f) << "docs/mavlink.md";
    std::stringstream ss;
    ss << f.rdbuf();
    const std::string doc = ss.str();
    const auto a = doc.find("| index | MAVLink id |");
    const auto b = doc.find("<!-- /mavlink-params -->");
    ASSERT_NE(a, std::string::npos);
    ASSERT_NE(b, std::string::npos);
    EXPECT_EQ(doc.substr(a, b - a), paramTableMarkdown())
        << "docs/mavlink.md's parameter table differs from the code's; the table is:\n"
        << paramTableMarkdown();
}

// ---- heartbeat ---------------------------------------------------------------------------------

TEST(GcsEndpoint, HeartbeatBytesAndFieldsPerMode) {
    FsmcRig<> rig;
    rig.step();  // t = 0: every stream is due; HEARTBEAT goes first
    ASSERT_FALSE(rig.station.got.empty());
    const mv::Frame& f = rig.station.got.front();
    ASSERT_EQ(f.h.msgid, 0u);
    // The whole first packet, byte for byte: v2, 9-byte payload, seq 0, system 1, component 1.
    std::vector<std::uint8_t> head{0x09, 0x00, 0x00, 0x00, 0x01, 0x01, 0x00, 0x00, 0x00};
    const std::vector<std::uint8_t> payload{0x01, 0x00, 0x00, 0x00,  // custom_mode: FcMode Disarmed (1)
                                            0x02,                    // MAV_TYPE_QUADROTOR
                                            0x00,                    // MAV_AUTOPILOT_GENERIC
                                            0x01,                    // CUSTOM_MODE_ENABLED, not armed
                                            0x03,                    // MAV_STATE_STANDBY
                                            0x03};                   // MAVLink version 3
    std::vector<std::uint8_t> body = head;
    body.insert(body.end(), payload.begin(), payload.end());
    const std::uint16_t crc = x25(body, 50);
    std::vector<std::uint8_t> expected{0xFD};
    expected.insert(expected.end(), body.begin(), body.end());
    expected.push_back(static_cast<std::uint8_t>(crc & 0xFF));
    expected.push_back(static_cast<std::uint8_t>(crc >> 8));
    ASSERT_FALSE(rig.link.packets.empty());
    EXPECT_EQ(rig.link.packets.front(), expected);
    mv::Heartbeat h{};
    ASSERT_TRUE(mv::decodeFrame(f, h));
    EXPECT_EQ(h.type, mv::MAV_TYPE_QUADROTOR);
    EXPECT_EQ(f.h.sysid, 1);
    EXPECT_EQ(f.h.compid, 1);
    EXPECT_TRUE(f.h.v2);

    // Armed with samples: SAFETY_ARMED, custom mode Armed (2), ACTIVE.
    rig.send(commandLong(mv::MAV_CMD_COMPONENT_ARM_DISARM, 1.0f));
    rig.station.clear();
    rig.run(1000);
    auto hb = rig.station.all<mv::Heartbeat>();
    ASSERT_EQ(hb.size(), 1u);  // t = 1 s
    EXPECT_EQ(hb[0].base_mode, mv::MAV_MODE_FLAG_SAFETY_ARMED | mv::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED);
    EXPECT_EQ(hb[0].custom_mode, 2u);
    EXPECT_EQ(hb[0].system_status, mv::MAV_STATE_ACTIVE);
    // No sample: the fail-safe (custom mode 3), CRITICAL, still armed.
    rig.station.clear();
    rig.run(1000, false);
    hb = rig.station.all<mv::Heartbeat>();
    ASSERT_EQ(hb.size(), 1u);
    EXPECT_EQ(hb[0].custom_mode, 3u);
    EXPECT_EQ(hb[0].system_status, mv::MAV_STATE_CRITICAL);
    EXPECT_EQ(hb[0].base_mode & mv::MAV_MODE_FLAG_SAFETY_ARMED, mv::MAV_MODE_FLAG_SAFETY_ARMED);
}

TEST(GcsEndpoint, HeartbeatSaysBootWhileTheEstimatorAligns) {
    node::FcConfig c;
    c.sensors = node::SensorSource::Imu;
    FsmcRig<> rig({}, c);
    rig.run(1, false);  // no IMU sample: the estimator has not aligned
    const auto hb = rig.station.all<mv::Heartbeat>();
    ASSERT_EQ(hb.size(), 1u);
    EXPECT_EQ(hb[0].system_status, mv::MAV_STATE_BOOT);
    EXPECT_EQ(hb[0].custom_mode, 1u);  // disarmed
}

// ---- rates -------------------------------------------------------------------------------------

TEST(GcsEndpoint, DefaultRatesOverTenSecondsAreExact) {
    FsmcRig<> rig;
    rig.run(10'000);  // t = 0 .. 9.999 s
    const Station& s = rig.station;
    EXPECT_EQ(s.count(mv::Heartbeat::kId), 10u);
    EXPECT_EQ(s.count(mv::SysStatus::kId), 10u);
    EXPECT_EQ(s.count(mv::Attitude::kId), 150u);            // 15 Hz: every 66,667 us
    EXPECT_EQ(s.count(mv::AttitudeQuaternion::kId), 100u);  // 10 Hz
    EXPECT_EQ(s.count(mv::AttitudeTarget::kId), 20u);       // 2 Hz
    EXPECT_EQ(s.count(mv::ServoOutputRaw::kId), 0u);        // actuators moments: no motors
    EXPECT_EQ(rig.gcs.counters().sentOf(node::GcsMessage::Attitude), 150u);
    // The link's load at the defaults: 1,202 B/s (docs/mavlink.md): 21 + 43 + 600 + 440 + 98 per second.
    const std::uint64_t bytes = rig.gcs.counters().bytesOut;
    // No field the truncation could drop is zero here (the rates, type_mask, battery_remaining -1).
    EXPECT_EQ(bytes, 12'020u);
    EXPECT_EQ(rig.gcs.counters().linkDrops, 0u);
    EXPECT_EQ(rig.gcs.counters().bytesOut, rig.link.counters().txBytes);
    // The fields: ATTITUDE is what the loop flew (the sensor's angles).
    const auto att = s.all<mv::Attitude>();
    EXPECT_NEAR(att.back().roll, 0.1f, 1e-4f);
    EXPECT_NEAR(att.back().pitch, -0.05f, 1e-4f);
    EXPECT_NEAR(att.back().yawspeed, -0.03f, 1e-3f);
    const auto aq = s.all<mv::AttitudeQuaternion>();
    const auto q = math::quaternionFromEuler<float>({0.1f, -0.05f, 0.2f});
    EXPECT_NEAR(aq.back().q1, q.w, 1e-4f);
    EXPECT_NEAR(aq.back().q2, q.x, 1e-4f);
    EXPECT_NEAR(aq.back().q4, q.z, 1e-4f);
    const auto at = s.all<mv::AttitudeTarget>();
    EXPECT_EQ(at.back().type_mask, 1 | 2 | 4 | 64);  // body rates and throttle ignored
    const auto ss = s.all<mv::SysStatus>();
    EXPECT_NE(ss.back().onboard_control_sensors_present & mv::MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION, 0u);
    EXPECT_EQ(ss.back().onboard_control_sensors_present & mv::MAV_SYS_STATUS_SENSOR_3D_GYRO, 0u);  // sensors state
    EXPECT_EQ(ss.back().battery_remaining, -1);
}

TEST(GcsEndpoint, ServoOutputsWithMotorsOnDronecan) {
    DronecanRig<> rig;
    rig.send(commandLong(mv::MAV_CMD_COMPONENT_ARM_DISARM, 1.0f));
    rig.run(5000);  // 10 s at 500 Hz
    const auto servo = rig.station.all<mv::ServoOutputRaw>();
    EXPECT_EQ(servo.size(), 10u);
    EXPECT_EQ(rig.station.count(mv::Heartbeat::kId), 10u);
    EXPECT_EQ(rig.station.count(mv::Attitude::kId), 150u);
    const node::GroundView v = rig.fc.groundView();
    ASSERT_EQ(v.motorCount, 4u);
    EXPECT_EQ(servo.back().servo1_raw, static_cast<std::uint16_t>(std::lround(1000.0f + 1000.0f * v.motors[0])));
    EXPECT_GT(servo.back().servo1_raw, 1000);
    EXPECT_EQ(servo.back().servo5_raw, 0);  // four motors
    const auto ss = rig.station.all<mv::SysStatus>();
    EXPECT_NE(ss.back().onboard_control_sensors_enabled & mv::MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS, 0u);
}

TEST(GcsEndpoint, SetMessageIntervalChangesAStreamLive) {
    FsmcRig<> rig;
    rig.run(1);
    rig.send(commandLong(mv::MAV_CMD_SET_MESSAGE_INTERVAL, static_cast<float>(mv::Attitude::kId), 100'000.0f));
    rig.station.clear();
    rig.run(1000);  // 1 s at 10 Hz from the command on
    auto acks = rig.station.all<mv::CommandAck>();
    ASSERT_EQ(acks.size(), 1u);
    EXPECT_EQ(acks[0].command, mv::MAV_CMD_SET_MESSAGE_INTERVAL);
    EXPECT_EQ(acks[0].result, mv::MAV_RESULT_ACCEPTED);
    EXPECT_EQ(acks[0].target_system, 255);
    EXPECT_EQ(acks[0].target_component, 190);
    EXPECT_EQ(rig.station.count(mv::Attitude::kId), 10u);
    // -1: off.
    rig.send(commandLong(mv::MAV_CMD_SET_MESSAGE_INTERVAL, static_cast<float>(mv::Attitude::kId), -1.0f));
    rig.station.clear();
    rig.run(1000);
    EXPECT_EQ(rig.station.count(mv::Attitude::kId), 0u);
    EXPECT_EQ(rig.gcs.intervalUs(decltype(rig.gcs)::Stream::Attitude), 0u);
    // 0: the default (15 Hz) again; GET_MESSAGE_INTERVAL reports it.
    rig.send(commandLong(mv::MAV_CMD_SET_MESSAGE_INTERVAL, static_cast<float>(mv::Attitude::kId), 0.0f));
    rig.send(commandLong(mv::MAV_CMD_GET_MESSAGE_INTERVAL, static_cast<float>(mv::Attitude::kId)));
    rig.station.clear();
    rig.run(1000);
    EXPECT_EQ(rig.station.count(mv::Attitude::kId), 15u);
    const auto mi = rig.station.all<mv::MessageInterval>();
    ASSERT_EQ(mi.size(), 1u);
    EXPECT_EQ(mi[0].message_id, mv::Attitude::kId);
    EXPECT_EQ(mi[0].interval_us, 66'667);
    // A message the FC does not stream: DENIED.
    rig.send(commandLong(mv::MAV_CMD_SET_MESSAGE_INTERVAL, 24.0f /* GPS_RAW_INT */, 100'000.0f));
    rig.station.clear();
    rig.run(1);
    acks = rig.station.all<mv::CommandAck>();
    ASSERT_EQ(acks.size(), 1u);
    EXPECT_EQ(acks[0].result, mv::MAV_RESULT_DENIED);
}

TEST(GcsEndpoint, OneSendDueNeverFloodsTheLink) {
    node::GcsConfig g;
    g.linkBytesPerS = 1000;  // a slow link: less than the defaults need
    FsmcRig<> rig(g);
    rig.send(mv::ParamRequestList{1, 1});
    std::uint64_t maxPerStep = 0, writes = rig.link.writes;
    for (int i = 0; i < 10'000; ++i) {
        rig.step();
        maxPerStep = std::max<std::uint64_t>(maxPerStep, rig.link.writes - writes);
        writes = rig.link.writes;
    }
    EXPECT_LE(maxPerStep, 4u);
    // 10 s at 1,000 B/s, and the bucket's first 280 bytes.
    EXPECT_LE(rig.gcs.counters().bytesOut, 10'000u + 280u);
    EXPECT_GT(rig.gcs.counters().deferred, 0u);
    EXPECT_EQ(rig.gcs.counters().linkDrops, 0u);
}

// ---- commands ----------------------------------------------------------------------------------

TEST(GcsEndpoint, ArmDisarmAckedAndAppliedOnlyWhenForUs) {
    FsmcRig<> rig;
    rig.run(2);
    rig.send(commandLong(mv::MAV_CMD_COMPONENT_ARM_DISARM, 1.0f));
    rig.station.clear();
    rig.run(2);
    EXPECT_EQ(rig.fc.mode(), node::FcMode::Armed);
    auto acks = rig.station.all<mv::CommandAck>();
    ASSERT_EQ(acks.size(), 1u);
    EXPECT_EQ(acks[0].command, mv::MAV_CMD_COMPONENT_ARM_DISARM);
    EXPECT_EQ(acks[0].result, mv::MAV_RESULT_ACCEPTED);
    // Another system's command: neither applied nor answered.
    rig.send(commandLong(mv::MAV_CMD_COMPONENT_ARM_DISARM, 0.0f, 0.0f, 7, 1));
    rig.station.clear();
    rig.run(1);
    EXPECT_EQ(rig.fc.mode(), node::FcMode::Armed);
    EXPECT_EQ(rig.station.all<mv::CommandAck>().size(), 0u);
    EXPECT_EQ(rig.gcs.counters().notForUs, 1u);
    // param1 neither 0 nor 1: DENIED, nothing changes. Then disarm, to component 0 (all).
    rig.send(commandLong(mv::MAV_CMD_COMPONENT_ARM_DISARM, 2.0f));
    rig.send(commandLong(mv::MAV_CMD_COMPONENT_ARM_DISARM, 0.0f, 0.0f, 1, 0));
    rig.station.clear();
    rig.run(1);
    acks = rig.station.all<mv::CommandAck>();
    ASSERT_EQ(acks.size(), 2u);
    EXPECT_EQ(acks[0].result, mv::MAV_RESULT_DENIED);
    EXPECT_EQ(acks[1].result, mv::MAV_RESULT_ACCEPTED);
    EXPECT_EQ(rig.fc.mode(), node::FcMode::Disarmed);
    EXPECT_EQ(rig.gcs.counters().armCommands, 2u);
}

TEST(GcsEndpoint, UnknownCommandIsUnsupported) {
    FsmcRig<> rig;
    rig.send(commandLong(176 /* MAV_CMD_DO_SET_MODE */, 1.0f));
    rig.run(1);
    const auto acks = rig.station.all<mv::CommandAck>();
    ASSERT_EQ(acks.size(), 1u);
    EXPECT_EQ(acks[0].command, 176);
    EXPECT_EQ(acks[0].result, mv::MAV_RESULT_UNSUPPORTED);
    EXPECT_EQ(rig.gcs.counters().commandsUnsupported, 1u);
}

TEST(GcsEndpoint, AutopilotVersionOnRequest) {
    DronecanRig<> rig;
    rig.send(commandLong(mv::MAV_CMD_REQUEST_MESSAGE, static_cast<float>(mv::AutopilotVersion::kId)));
    rig.send(commandLong(mv::MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1.0f));
    rig.run(1);
    const auto acks = rig.station.all<mv::CommandAck>();
    ASSERT_EQ(acks.size(), 2u);
    EXPECT_EQ(acks[0].result, mv::MAV_RESULT_ACCEPTED);
    EXPECT_EQ(acks[1].result, mv::MAV_RESULT_ACCEPTED);
    const auto v = rig.station.all<mv::AutopilotVersion>();
    ASSERT_EQ(v.size(), 2u);
    EXPECT_EQ(v[0].capabilities, 8192u | 16u | 64u);  // MAVLINK2, PARAM_ENCODE_BYTEWISE, SET_ATTITUDE_TARGET
    EXPECT_EQ(v[0].flight_sw_version >> 24, version::kMajor);
    EXPECT_EQ((v[0].flight_sw_version >> 16) & 0xFF, version::kMinor);
    EXPECT_EQ(v[0].uid, 0x0807060504030201u);
    EXPECT_EQ(v[0].uid2[15], 16);
    EXPECT_EQ(v[0].flight_custom_version[0], static_cast<std::uint8_t>(version::kVcsCommit >> 24));
    // The ACK before the message.
    std::size_t ackAt = 0, versionAt = 0;
    for (std::size_t i = 0; i < rig.station.got.size(); ++i) {
        if (rig.station.got[i].h.msgid == mv::CommandAck::kId && ackAt == 0) ackAt = i + 1;
        if (rig.station.got[i].h.msgid == mv::AutopilotVersion::kId && versionAt == 0) versionAt = i + 1;
    }
    EXPECT_LT(ackAt, versionAt);
}

TEST(GcsEndpoint, PreflightStorageSavesOrFails) {
    FsmcRig<> rig;
    rig.send(commandLong(mv::MAV_CMD_PREFLIGHT_STORAGE, 1.0f));
    rig.run(1);
    rig.hooks.storage = false;  // the board: no parameter storage
    rig.send(commandLong(mv::MAV_CMD_PREFLIGHT_STORAGE, 1.0f));
    rig.send(commandLong(mv::MAV_CMD_PREFLIGHT_STORAGE, 0.0f));  // read from storage: not offered
    rig.run(1);
    const auto acks = rig.station.all<mv::CommandAck>();
    ASSERT_EQ(acks.size(), 3u);
    EXPECT_EQ(acks[0].result, mv::MAV_RESULT_ACCEPTED);
    EXPECT_EQ(acks[1].result, mv::MAV_RESULT_FAILED);
    EXPECT_EQ(acks[2].result, mv::MAV_RESULT_DENIED);
    EXPECT_EQ(rig.hooks.saves, 2);
}

// ---- SET_ATTITUDE_TARGET -----------------------------------------------------------------------

mv::SetAttitudeTarget attitudeTarget(float phi, float theta, float psi) {
    const auto q = math::quaternionFromEuler<float>({phi, theta, psi});
    mv::SetAttitudeTarget m{};
    m.target_system = 1;
    m.target_component = 1;
    m.q = {q.w, q.x, q.y, q.z};
    m.type_mask = 1 | 2 | 4 | 64;
    return m;
}

TEST(GcsEndpoint, SetAttitudeTargetThroughTheTargetCheck) {
    FsmcRig<> rig;
    rig.send(attitudeTarget(0.1f, -0.2f, 0.3f));
    rig.run(1);
    EXPECT_NEAR(rig.ctl.target()(0), 0.1f, 1e-5f);
    EXPECT_NEAR(rig.ctl.target()(1), -0.2f, 1e-5f);
    EXPECT_NEAR(rig.ctl.target()(2), 0.3f, 1e-5f);
    EXPECT_EQ(rig.gcs.counters().setAttitudeTargets, 1u);
    EXPECT_EQ(rig.fc.counters().setpointsAccepted, 1u);
    // Pitch at the law's limit (80 deg): refused as a SETPOINT frame is, the target kept.
    rig.station.clear();
    rig.send(attitudeTarget(0.0f, 1.45f, 0.0f));
    rig.run(1);
    EXPECT_NEAR(rig.ctl.target()(1), -0.2f, 1e-5f);
    EXPECT_EQ(rig.gcs.counters().setAttitudeRefused, 1u);
    EXPECT_EQ(rig.fc.counters().setpointsPitchAtLimit, 1u);
    const auto t = rig.station.all<mv::Statustext>();
    ASSERT_EQ(t.size(), 1u);
    EXPECT_EQ(textOf(t[0].text), "SET_ATTITUDE_TARGET refused: pitch at the limit");
    EXPECT_EQ(t[0].severity, mv::MAV_SEVERITY_WARNING);
    // A zero quaternion: refused before the node.
    mv::SetAttitudeTarget z = attitudeTarget(0, 0, 0);
    z.q = {0, 0, 0, 0};
    rig.send(z);
    rig.run(1);
    EXPECT_EQ(rig.gcs.counters().setAttitudeRefused, 2u);
    EXPECT_EQ(rig.fc.counters().setpointsRejected, 1u);
    // ATTITUDE_TARGET reports the target in force.
    rig.station.clear();
    rig.run(500);
    const auto at = rig.station.all<mv::AttitudeTarget>();
    ASSERT_FALSE(at.empty());
    const auto q = math::quaternionFromEuler<float>({0.1f, -0.2f, 0.3f});
    EXPECT_NEAR(at.back().q[0], q.w, 1e-4f);
    EXPECT_NEAR(at.back().q[2], q.y, 1e-4f);
}

// ---- parameters --------------------------------------------------------------------------------

template <class Rig>
void listsEveryParameter(Rig& rig) {
    rig.send(mv::ParamRequestList{1, 0});  // component 0: every component
    rig.station.clear();
    const std::uint64_t start = rig.k;
    while (rig.gcs.listing() || rig.k == start) rig.step();
    const double seconds = static_cast<double>(rig.k - start) * rig.cfg.controller.dt;
    const auto pv = rig.station.template all<mv::ParamValue>();
    const std::size_t n = rig.fc.params().count();
    ASSERT_EQ(pv.size(), n);
    std::set<std::uint16_t> indices;
    for (const mv::ParamValue& p : pv) {
        EXPECT_EQ(p.param_count, n);
        indices.insert(p.param_index);
        const node::ParamInfo& info = rig.fc.params().info(p.param_index);
        EXPECT_EQ(idText(p.param_id), node::mavlinkParamName(info.name).view());
        EXPECT_EQ(p.param_type, info.type == node::ParamType::Integer ? mv::MAV_PARAM_TYPE_INT32 : mv::MAV_PARAM_TYPE_REAL32);
    }
    EXPECT_EQ(indices.size(), n);
    EXPECT_EQ(*indices.rbegin(), n - 1);
    EXPECT_LT(seconds, 2.0);  // 50 a second at the defaults
    EXPECT_EQ(rig.gcs.counters().paramLists, 1u);
}

TEST(GcsParams, ListOnTheFsmcNode) {
    FsmcRig<> rig;
    listsEveryParameter(rig);
}

TEST(GcsParams, ListOnTheDronecanNode) {
    DronecanRig<> rig;
    listsEveryParameter(rig);
}

mv::ParamSet paramSet(std::string_view id, float v, std::uint8_t type = mv::MAV_PARAM_TYPE_REAL32) {
    mv::ParamSet m{};
    m.target_system = 1;
    m.target_component = 1;
    m.param_id = idOf<16>(id);
    m.param_value = v;
    m.param_type = type;
    return m;
}

TEST(GcsParams, SetLambdaChangesTheMomentsOfTheNextTick) {
    FsmcRig<> rig, twin;  // the twin flies the same samples without the write
    rig.fc.setArmed(true);
    twin.fc.setArmed(true);
    rig.run(5);
    twin.run(5);
    ASSERT_EQ(rig.fc.loop().lastCommand()(0), twin.fc.loop().lastCommand()(0));
    rig.send(paramSet("LAMBDA_X", 9.0f));
    rig.station.clear();
    rig.step();
    twin.step();
    EXPECT_NE(rig.fc.loop().lastCommand()(0), twin.fc.loop().lastCommand()(0));
    EXPECT_EQ(rig.fc.loop().lastCommand()(1), twin.fc.loop().lastCommand()(1));  // lambda_y untouched
    EXPECT_EQ(rig.ctl.params().lambda(0), 9.0f);
    const auto pv = rig.station.all<mv::ParamValue>();
    ASSERT_EQ(pv.size(), 1u);
    EXPECT_EQ(idText(pv[0].param_id), "LAMBDA_X");
    EXPECT_EQ(pv[0].param_value, 9.0f);
    EXPECT_EQ(pv[0].param_index, *node::findParam("fsmc.lambda_x"));
    EXPECT_EQ(rig.gcs.counters().paramWrites, 1u);
}

TEST(GcsParams, OutOfRangeAndWrongTypeRefusedWithTheUnchangedValue) {
    FsmcRig<> rig;
    const double before = rig.fc.params().value(*node::findParam("fsmc.lambda_y"));
    rig.send(paramSet("LAMBDA_Y", -1.0f));                       // lambda > 0
    rig.send(paramSet("SENSOR_TIMEOUT", 4.0f));                  // an integer as REAL32
    rig.send(paramSet("SENSOR_TIMEOUT", std::bit_cast<float>(std::int32_t{7}), mv::MAV_PARAM_TYPE_INT32));  // bytewise
    rig.send(paramSet("NO_SUCH_PARAM", 1.0f));
    rig.run(1);
    const auto pv = rig.station.all<mv::ParamValue>();
    ASSERT_EQ(pv.size(), 3u);  // the unknown one gets no PARAM_VALUE, a STATUSTEXT
    EXPECT_EQ(pv[0].param_value, static_cast<float>(before));
    EXPECT_EQ(pv[1].param_type, mv::MAV_PARAM_TYPE_INT32);
    EXPECT_EQ(std::bit_cast<std::int32_t>(pv[1].param_value), 3);  // unchanged: the default 3 ticks
    EXPECT_EQ(std::bit_cast<std::int32_t>(pv[2].param_value), 7);
    EXPECT_EQ(rig.fc.params().value(*node::findParam("fsmc.sensor_timeout_ticks")), 7.0);
    EXPECT_EQ(rig.gcs.counters().paramWritesRefused, 2u);
    EXPECT_EQ(rig.gcs.counters().paramWrites, 1u);
    EXPECT_EQ(rig.gcs.counters().paramUnknown, 1u);
    const auto t = rig.station.all<mv::Statustext>();
    ASSERT_EQ(t.size(), 3u);
    EXPECT_EQ(textOf(t[0].text), "LAMBDA_Y refused: out of range");
    EXPECT_EQ(textOf(t[1].text), "SENSOR_TIMEOUT refused: wrong type (REAL32 / INT32)");
    EXPECT_EQ(textOf(t[2].text), "unknown parameter NO_SUCH_PARAM");
}

TEST(GcsParams, ReadByNameAndByIndex) {
    FsmcRig<> rig;
    mv::ParamRequestRead r{};
    r.target_system = 1;
    r.target_component = 1;
    r.param_index = -1;
    r.param_id = idOf<16>("DELTA");
    rig.send(r);
    r.param_index = static_cast<std::int16_t>(*node::findParam("fsmc.mixer.arm_length"));
    r.param_id = {};
    rig.send(r);
    r.param_index = 999;
    rig.send(r);
    rig.run(1);
    const auto pv = rig.station.all<mv::ParamValue>();
    ASSERT_EQ(pv.size(), 2u);
    EXPECT_EQ(idText(pv[0].param_id), "DELTA");
    EXPECT_EQ(pv[0].param_value, 0.1f);
    EXPECT_EQ(pv[0].param_index, *node::findParam("fsmc.delta"));
    // 16 characters: no terminator on the wire.
    EXPECT_EQ(std::string(pv[1].param_id.data(), 16), "MIXER_ARM_LENGTH");
    EXPECT_EQ(rig.gcs.counters().paramReads, 2u);
    EXPECT_EQ(rig.gcs.counters().paramUnknown, 1u);
}

// ---- faults, garbage ---------------------------------------------------------------------------

TEST(GcsEndpoint, StatustextOnEveryFaultTransition) {
    FsmcRig<> rig;
    rig.fc.setArmed(true);
    rig.run(100);
    rig.station.clear();
    rig.run(20, false);  // the sensor stops: sensor timeout
    auto t = rig.station.all<mv::Statustext>();
    ASSERT_GE(t.size(), 1u);
    EXPECT_EQ(textOf(t[0].text), "fault: sensor timeout");
    EXPECT_EQ(t[0].severity, mv::MAV_SEVERITY_WARNING);
    rig.station.clear();
    rig.run(1500);  // samples again: cleared a second after the last timeout
    t = rig.station.all<mv::Statustext>();
    ASSERT_EQ(t.size(), 1u);
    EXPECT_EQ(textOf(t[0].text), "cleared: sensor timeout");
    EXPECT_EQ(t[0].severity, mv::MAV_SEVERITY_INFO);
}

TEST(GcsEndpoint, GarbageIsCountedAndTheLinkStillServes) {
    FsmcRig<> rig;
    std::uint32_t x = 12345;
    for (int i = 0; i < 3000; ++i) {  // noise, with start markers in it
        x = x * 1664525u + 1013904223u;
        rig.link.toFc.push_back(static_cast<std::uint8_t>(x >> 24));
    }
    // A candidate of an unknown message ID or with incompat flags is skipped whole (its length
    // from its header, at most 280 bytes): zeros after the noise end any such skip.
    rig.link.toFc.insert(rig.link.toFc.end(), 300, 0);
    // A PARAM_REQUEST_READ with a wrong checksum, then a truncated one, then a good one.
    mv::ParamRequestRead r{};
    r.target_system = 1;
    r.target_component = 1;
    r.param_index = 0;
    std::array<std::uint8_t, mv::kMaxFrameLen> buf{};
    std::size_t n = mv::encodeFrame(r, 0, 255, 190, buf.data());
    buf[n - 1] ^= 0x55;
    rig.link.toFc.insert(rig.link.toFc.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
    n = mv::encodeFrame(r, 1, 255, 190, buf.data());
    rig.link.toFc.insert(rig.link.toFc.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n - 4));
    rig.send(r);
    rig.run(10);  // 1,024 bytes a poll
    EXPECT_EQ(rig.link.toFc.size(), 0u);
    EXPECT_GE(rig.gcs.counters().badCrc, 1u);
    EXPECT_GT(rig.gcs.parserCounters().garbageBytes, 0u);
    EXPECT_EQ(rig.gcs.counters().bytesIn, rig.link.counters().rxBytes);
    const auto pv = rig.station.all<mv::ParamValue>();
    ASSERT_GE(pv.size(), 1u);
    EXPECT_EQ(pv.back().param_index, 0);
    // The drop rate SYS_STATUS reports: bad checksums of all frames seen [c%].
    rig.station.clear();
    rig.run(1000);
    const auto ss = rig.station.all<mv::SysStatus>();
    ASSERT_FALSE(ss.empty());
    EXPECT_GT(ss.back().drop_rate_comm, 0);
    EXPECT_EQ(ss.back().errors_comm, rig.gcs.counters().badCrc);
}

}  // namespace
