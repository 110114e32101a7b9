// The flight controller as a DroneCAN node (dronecan_fc_node.hpp) on the in-process bus: its
// services answer dronecan.md's request vectors, the attitude comes in as ahrs.Solution, the
// moments go out as ArrayCommand (and esc.RawCommand through the mixer), parameters are read and
// written by name and by index with refusals, NodeStatus reports mode and health.
#include "fsmc/control/controller_config.hpp"
#include "fsmc/dronecan/dna_client.hpp"
#include "fsmc/dronecan/node_io.hpp"
#include "fsmc/hal/host/sim_io.hpp"
#include "fsmc/hal/host/virtual_can_bus.hpp"
#include "fsmc/math/q16.hpp"
#include "fsmc/math/quaternion.hpp"
#include "fsmc/node/dronecan_fc_node.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

namespace {

using namespace fsmc;
namespace dc = fsmc::dronecan;

hal::CanFrame frameOf(const std::string& line) {  // "IIIIIIII#DDDD"
    hal::CanFrame f{};
    const auto hash = line.find('#');
    f.id = static_cast<std::uint32_t>(std::stoul(line.substr(0, hash), nullptr, 16));
    f.extended = true;
    const std::string d = line.substr(hash + 1);
    f.dlc = static_cast<std::uint8_t>(d.size() / 2);
    for (std::size_t i = 0; i < f.dlc; ++i) f.data[i] = static_cast<std::uint8_t>(std::stoul(d.substr(2 * i, 2), nullptr, 16));
    return f;
}

/// A tool on the bus (node 127) that sends raw frames and reassembles what the FC sends (one
/// receiver state for each of the FC's message types: the states are kept to their 2 s timeout).
struct Tool {
    hal::CanBus& bus;
    dc::NodeIo<8, 400> io;
    std::vector<dc::RxTransfer> got;
    std::vector<std::vector<std::uint8_t>> payloads;
    explicit Tool(hal::CanBus& b) : bus(b), io(b, 127, node::kFcNodeSentTypes) {}
    void raw(const std::string& line) { ASSERT_EQ(bus.send(frameOf(line)), hal::IoResult::Done); }
    void drain(std::uint64_t now) {
        io.poll(now, [&](const dc::RxTransfer& t) {
            got.push_back(t);
            payloads.emplace_back(t.payload.begin(), t.payload.end());
            got.back().payload = {};
        });
    }
    template <class V>
    std::vector<V> all(std::uint16_t id, dc::TransferKind kind) const {
        std::vector<V> out;
        for (std::size_t i = 0; i < got.size(); ++i) {
            if (got[i].dataTypeId != id || got[i].kind != kind) continue;
            V v{};
            EXPECT_EQ(dc::decode(std::span<const std::uint8_t>(payloads[i]), v), dc::Error::None);
            out.push_back(v);
        }
        return out;
    }
    void clear() {
        got.clear();
        payloads.clear();
    }
};

class Hooks final : public node::ParamHooks {
public:
    bool accept(const node::FcConfig& c) noexcept override {
        ++asked;
        return node::paramsInRange(c) && !(c.controller.lambda[1] > 40.0);  // a host rule the table lacks
    }
    bool save(const node::FcConfig& c) noexcept override {
        saved = c;
        return true;
    }
    bool erase() noexcept override { return erased = true; }
    int asked = 0;
    node::FcConfig saved{};
    bool erased = false;
};

template <class T, class Law = control::FuzzySmc<T>>
struct Rig {
    using C = Law;
    hal::host::SimClock clock;
    hal::host::VirtualCanNetwork net{&clock};
    hal::CanBus& fcPort = *net.attach();
    hal::CanBus& toolPort = *net.attach();
    node::FcConfig cfg = [] {
        node::FcConfig c;
        c.armAtStart = true;
        return c;
    }();
    C ctl = control::makeController<C>(cfg.controller);
    Hooks hooks;
    node::NodeIdentity id{"org.fsmc.fc", {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16}, 1, 0};
    node::DronecanFcNode<C> fc{cfg, fcPort, clock, ctl, hooks, id};
    Tool tool{toolPort};
    dc::NodeIo<4, 400> ahrs{toolPort, 20, {}};

    explicit Rig(bool motors = false) {
        if (motors) {
            cfg.actuators = fsmc::node::Actuators::Motors;
        }
    }
    void sendSolution(double phi, double theta, double psi, double p, double q, double r) {
        const auto quat = math::quaternionFromEuler<double>({phi, theta, psi});
        dc::AhrsSolution s{};
        s.timestamp.usec = clock.nowMicros();
        s.orientation_xyzw = {static_cast<float>(quat.x), static_cast<float>(quat.y), static_cast<float>(quat.z),
                              static_cast<float>(quat.w)};
        s.angular_velocity = {static_cast<float>(p), static_cast<float>(q), static_cast<float>(r)};
        ASSERT_TRUE(ahrs.publish(s, 8, clock.nowMicros()));
    }
    /// One period: sensor, poll, tick, tool drains.
    void step(std::uint64_t k) {
        clock.set(k * 1000);
        sendSolution(0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        fc.poll();
        fc.tick();
        tool.drain(clock.nowMicros());
    }
};

TEST(DronecanFcNode, AnswersGetNodeInfoVector) {
    Rig<float> rig;
    rig.tool.raw("18018AFF#C9");  // dronecan.md: GetNodeInfo request, 127 -> 10, transfer ID 9
    rig.fc.poll();
    rig.tool.drain(0);
    const auto r = rig.tool.all<dc::GetNodeInfo::Response>(dc::GetNodeInfo::kDataTypeId, dc::TransferKind::Response);
    ASSERT_EQ(r.size(), 1u);
    EXPECT_EQ(rig.tool.got[0].source, 10);
    EXPECT_EQ(rig.tool.got[0].transferId, 9);  // the request's
    EXPECT_EQ(rig.tool.got[0].priority, 24);
    EXPECT_EQ(dc::textView(r[0].name), "org.fsmc.fc");
    EXPECT_EQ(r[0].software_version.major, version::kMajor);
    EXPECT_EQ(r[0].software_version.vcs_commit, version::kVcsCommit);
    EXPECT_EQ(r[0].software_version.optional_field_flags, 1);
    EXPECT_EQ(r[0].hardware_version.unique_id[15], 16);
    EXPECT_EQ(r[0].status.mode, dc::NodeStatus::kModeInitialization);  // no attitude yet
    EXPECT_EQ(rig.fc.counters().nodeInfoRequests, 1u);
}

TEST(DronecanFcNode, GetSetVectorWritesLambda) {
    Rig<float> rig;
    // dronecan.md: GetSet index 0, value real 5.0, name "fsmc.lambda_x" (127 -> 10, ID 2): a write
    // of the value it has.
    for (const char* f : {"180B8AFF#F79600020000A082", "180B8AFF#4066736D632E6C22", "180B8AFF#616D6264615F7842"}) {
        rig.tool.raw(f);
    }
    rig.fc.poll();
    rig.tool.drain(0);
    const auto r = rig.tool.all<dc::ParamGetSet::Response>(dc::ParamGetSet::kDataTypeId, dc::TransferKind::Response);
    ASSERT_EQ(r.size(), 1u);
    EXPECT_EQ(dc::textView(r[0].name), "fsmc.lambda_x");
    EXPECT_EQ(r[0].value, dc::ParamValue::makeRealValue(5.0f));
    EXPECT_EQ(r[0].default_value, dc::ParamValue::makeRealValue(5.0f));
    EXPECT_EQ(r[0].min_value, dc::ParamNumericValue::makeRealValue(0.0f));
    EXPECT_EQ(r[0].max_value, dc::ParamNumericValue::makeEmpty());  // unbounded
    EXPECT_EQ(rig.fc.counters().paramWrites, 1u);
    EXPECT_EQ(rig.tool.got[0].transferId, 2);
}

template <class T, class Law>
dc::ParamGetSet::Response getSet(Rig<T, Law>& rig, std::string_view name, dc::ParamValue v, std::uint16_t index = 0) {
    dc::ParamGetSet::Request q{};
    q.index = index;
    q.value = v;
    (void)dc::assignText(q.name, name);
    rig.tool.clear();
    EXPECT_TRUE(rig.tool.io.template request<dc::ParamGetSet>(q, 10, 24, rig.clock.nowMicros()));
    rig.fc.poll();
    rig.tool.drain(rig.clock.nowMicros());
    const auto r = rig.tool.template all<dc::ParamGetSet::Response>(dc::ParamGetSet::kDataTypeId, dc::TransferKind::Response);
    EXPECT_EQ(r.size(), 1u);
    return r.empty() ? dc::ParamGetSet::Response{} : r[0];
}

TEST(DronecanFcNode, ParamsReadWriteRefuse) {
    Rig<float> rig;
    // Read by index (no name).
    const auto delta = static_cast<std::uint16_t>(*node::findParam("fsmc.delta"));
    auto r = getSet(rig, "", dc::ParamValue::makeEmpty(), delta);
    EXPECT_EQ(dc::textView(r.name), "fsmc.delta");
    EXPECT_EQ(r.value, dc::ParamValue::makeRealValue(0.1f));
    // Write: applied and visible in the config and the law.
    r = getSet(rig, "fsmc.lambda_y", dc::ParamValue::makeRealValue(7.5f));
    EXPECT_EQ(r.value, dc::ParamValue::makeRealValue(7.5f));
    EXPECT_EQ(rig.fc.config().controller.lambda[1], 7.5);
    EXPECT_EQ(rig.ctl.params().lambda(1), 7.5f);
    // Out of range (lambda > 0): refused, the response carries the unchanged value.
    r = getSet(rig, "fsmc.lambda_y", dc::ParamValue::makeRealValue(-1.0f));
    EXPECT_EQ(r.value, dc::ParamValue::makeRealValue(7.5f));
    // In range but refused by the platform's validation.
    r = getSet(rig, "fsmc.lambda_y", dc::ParamValue::makeRealValue(50.0f));
    EXPECT_EQ(r.value, dc::ParamValue::makeRealValue(7.5f));
    // Wrong type for an integer parameter; an integer value for a real one is taken.
    r = getSet(rig, "fsmc.sensor_timeout_ticks", dc::ParamValue::makeRealValue(4.5f));
    EXPECT_EQ(r.value, dc::ParamValue::makeIntegerValue(3));
    r = getSet(rig, "fsmc.sensor_timeout_ticks", dc::ParamValue::makeIntegerValue(5));
    EXPECT_EQ(r.value, dc::ParamValue::makeIntegerValue(5));
    EXPECT_EQ(r.max_value, dc::ParamNumericValue::makeIntegerValue(1000));
    r = getSet(rig, "fsmc.delta", dc::ParamValue::makeIntegerValue(1));
    EXPECT_EQ(r.value, dc::ParamValue::makeRealValue(1.0f));
    // A string value, a mixer rule (hover above 4 f_max), an unknown name, an index past the end.
    r = getSet(rig, "fsmc.delta", dc::ParamValue::makeStringValue("0.2"));
    EXPECT_EQ(r.value, dc::ParamValue::makeRealValue(1.0f));
    r = getSet(rig, "fsmc.mixer.max_thrust", dc::ParamValue::makeRealValue(2.0f));
    EXPECT_EQ(r.value, dc::ParamValue::makeRealValue(5.5f));
    r = getSet(rig, "fsmc.nope", dc::ParamValue::makeRealValue(1.0f));
    EXPECT_EQ(r.value.tag, dc::ParamValue::Tag::Empty);
    EXPECT_TRUE(r.name.empty());
    r = getSet(rig, "", dc::ParamValue::makeEmpty(), static_cast<std::uint16_t>(node::kParams.size()));
    EXPECT_TRUE(r.name.empty());
    const auto& c = rig.fc.counters();
    EXPECT_EQ(c.paramWrites, 3u);
    EXPECT_EQ(c.paramWritesRefused, 5u);
    EXPECT_EQ(c.paramUnknown, 2u);
    EXPECT_EQ(c.paramReads, 1u);  // by index; the past-the-end one is unknown
}

// A node serves the parameters of the law it flies: the PID's (fsmc.pid.*, the table's last
// group) only when it flies the PID, at the table's own indices.
TEST(DronecanFcNode, ServesThePidsParametersOnlyWhenItFliesThePid) {
    static_assert(node::kServedParams<control::ControllerKind::Fsmc>.size() == node::kPidParamsFirst);
    static_assert(node::kServedParams<control::ControllerKind::Pid>.size() == node::kParams.size());
    Rig<float> fsmcNode;
    auto r = getSet(fsmcNode, "fsmc.pid.rate_p_x", dc::ParamValue::makeEmpty());
    EXPECT_TRUE(r.name.empty());  // unknown here
    r = getSet(fsmcNode, "", dc::ParamValue::makeEmpty(), static_cast<std::uint16_t>(node::kPidParamsFirst - 1));
    EXPECT_EQ(dc::textView(r.name), node::kParams[node::kPidParamsFirst - 1].name);
    r = getSet(fsmcNode, "", dc::ParamValue::makeEmpty(), static_cast<std::uint16_t>(node::kPidParamsFirst));
    EXPECT_TRUE(r.name.empty());
    EXPECT_EQ(fsmcNode.fc.counters().paramUnknown, 2u);

    Rig<float, control::CascadedPid<float>> pidNode;
    r = getSet(pidNode, "", dc::ParamValue::makeEmpty(), static_cast<std::uint16_t>(node::kPidParamsFirst));
    EXPECT_EQ(dc::textView(r.name), "fsmc.pid.attitude_p_x");
    EXPECT_EQ(r.value, dc::ParamValue::makeRealValue(6.5f));
    r = getSet(pidNode, "fsmc.pid.rate_p_z", dc::ParamValue::makeRealValue(5.0f));
    EXPECT_EQ(r.value, dc::ParamValue::makeRealValue(5.0f));
    EXPECT_EQ(pidNode.fc.config().controller.pid.rateP[2], 5.0);
    // The FSMC's parameters stay readable on a PID node (one table, one index for every node).
    r = getSet(pidNode, "", dc::ParamValue::makeEmpty(), static_cast<std::uint16_t>(*node::findParam("fsmc.delta")));
    EXPECT_EQ(dc::textView(r.name), "fsmc.delta");
}

// An integer written to an integer parameter is range-checked before it is converted to the
// field's type: 2^32 (beyond uint32) and -1 for the sensor timeout, 2^63-1 for the geometry are
// refused without a conversion (undefined behaviour, UBSan's float-cast-overflow; found by
// tests/fuzz/fuzz_dronecan_fc).
TEST(DronecanFcNode, OutOfRangeIntegersRefusedBeforeConversion) {
    Rig<float> rig;
    auto r = getSet(rig, "fsmc.sensor_timeout_ticks", dc::ParamValue::makeIntegerValue(4294967296LL));
    EXPECT_EQ(r.value, dc::ParamValue::makeIntegerValue(3));
    r = getSet(rig, "fsmc.sensor_timeout_ticks", dc::ParamValue::makeIntegerValue(-1));
    EXPECT_EQ(r.value, dc::ParamValue::makeIntegerValue(3));
    r = getSet(rig, "fsmc.mixer.geometry", dc::ParamValue::makeIntegerValue(std::numeric_limits<std::int64_t>::max()));
    EXPECT_EQ(r.value, dc::ParamValue::makeIntegerValue(0));
    EXPECT_EQ(rig.fc.counters().paramWritesRefused, 3u);
    EXPECT_EQ(rig.fc.config(), rig.cfg);
}

TEST(DronecanFcNode, ReadBackOfAFloatKeepsTheDouble) {
    Rig<float> rig;
    // 0.02 is not a float: reading gives 0.02f; writing 0.02f back must not move the double.
    auto r = getSet(rig, "fsmc.sdot_filter_tau", dc::ParamValue::makeEmpty());
    ASSERT_EQ(r.value.tag, dc::ParamValue::Tag::RealValue);
    r = getSet(rig, "fsmc.sdot_filter_tau", r.value);
    EXPECT_EQ(rig.fc.config().controller.sdotFilterTau, 0.02);
}

TEST(DronecanFcNode, AttitudeInCommandsOut) {
    Rig<float> rig;
    rig.clock.set(1000);
    rig.sendSolution(0.1, -0.2, 0.3, 0.5, -0.25, 1.0);
    EXPECT_EQ(rig.fc.poll(), 1u);
    rig.fc.tick();
    rig.tool.drain(1000);
    // The same sample through the bare loop's law: the moments agree to float16.
    auto ref = control::makeController<control::FuzzySmc<float>>(rig.cfg.controller);
    const auto& o = ref.update(math::Vec3<float>(0.1f, -0.2f, 0.3f), math::Vec3<float>(0.5f, -0.25f, 1.0f));
    const auto a = rig.tool.all<dc::ActuatorArrayCommand>(dc::ActuatorArrayCommand::kDataTypeId, dc::TransferKind::Message);
    ASSERT_EQ(a.size(), 1u);
    ASSERT_EQ(a[0].commands.size, 3u);
    for (std::size_t i = 0; i < 3; ++i) {
        EXPECT_EQ(a[0].commands.items[i].actuator_id, i);
        EXPECT_EQ(a[0].commands.items[i].command_type, dc::ActuatorCommand::kCommandTypeForce);
        const float want = std::clamp(o.moment(static_cast<Eigen::Index>(i)), -3.2767f, 3.2767f);
        // float16 has 11 significant bits; the attitude came through float16 too.
        EXPECT_NEAR(a[0].commands.items[i].command_value, want, 2e-3f * std::max(1.0f, std::abs(want))) << i;
        EXPECT_NE(a[0].commands.items[i].command_value, 0.0f);
    }
    // First SafetyState and ArmingStatus (at start, priority 16), then the ArrayCommand (8).
    ASSERT_EQ(rig.tool.got.size(), 3u);
    EXPECT_EQ(rig.tool.got[0].dataTypeId, dc::IndicationSafetyState::kDataTypeId);
    EXPECT_EQ(rig.tool.got[0].priority, 16);
    EXPECT_EQ(rig.tool.got[2].dataTypeId, dc::ActuatorArrayCommand::kDataTypeId);
    EXPECT_EQ(rig.tool.got[2].source, 10);
    EXPECT_EQ(rig.tool.got[2].priority, 8);
    // No motors configured: no esc.RawCommand.
    EXPECT_TRUE(rig.tool.all<dc::EscRawCommand>(dc::EscRawCommand::kDataTypeId, dc::TransferKind::Message).empty());
}

TEST(DronecanFcNode, ArmingVectorAndMotors) {
    Rig<float> rig;
    rig.cfg.armAtStart = false;
    rig.cfg.actuators = fsmc::node::Actuators::Motors;
    rig.cfg.dronecan.commandSources = {127, 30, 0, 0};  // the vector's sender is a command source here
    control::FuzzySmc<float> ctl = control::makeController<control::FuzzySmc<float>>(rig.cfg.controller);
    node::DronecanFcNode<control::FuzzySmc<float>> fc(rig.cfg, rig.fcPort, rig.clock, ctl, rig.hooks);
    EXPECT_EQ(fc.mode(), node::FcMode::Disarmed);
    rig.clock.set(1000);
    rig.sendSolution(0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    fc.poll();
    fc.tick();
    rig.tool.drain(1000);
    auto e = rig.tool.all<dc::EscRawCommand>(dc::EscRawCommand::kDataTypeId, dc::TransferKind::Message);
    ASSERT_EQ(e.size(), 1u);
    ASSERT_EQ(e[0].cmd.size, 4u);
    for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(e[0].cmd.items[i], 0);  // disarmed: motors stopped
    rig.tool.raw("10044C1E#FFC0");  // dronecan.md: ArmingStatus FULLY_ARMED from node 30
    rig.tool.clear();
    rig.clock.set(2000);
    rig.sendSolution(0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    fc.poll();
    EXPECT_EQ(fc.mode(), node::FcMode::Armed);
    fc.tick();
    rig.tool.drain(2000);
    e = rig.tool.all<dc::EscRawCommand>(dc::EscRawCommand::kDataTypeId, dc::TransferKind::Message);
    ASSERT_EQ(e.size(), 1u);
    // Level, at rest, target (0.3, 0.7, 1.2): a hover collective plus the law's moments; every motor
    // turns, and the command is the mixer's.
    for (std::size_t i = 0; i < 4; ++i) {
        EXPECT_GT(e[0].cmd.items[i], 0);
        EXPECT_EQ(e[0].cmd.items[i], fc.lastMix().command[i]);
    }
    EXPECT_EQ(fc.counters().armCommands, 1u);
}

TEST(DronecanFcNode, NodeStatusOnceASecondWithHealth) {
    Rig<float> rig;
    // Tight actuator limits: the first second's moments saturate (a warning).
    (void)getSet(rig, "fsmc.moment_limit_l", dc::ParamValue::makeRealValue(0.001f));
    rig.tool.clear();
    for (std::uint64_t k = 1; k <= 2000; ++k) rig.step(k);
    const auto s = rig.tool.all<dc::NodeStatus>(dc::NodeStatus::kDataTypeId, dc::TransferKind::Message);
    ASSERT_EQ(s.size(), 2u);  // at 1 s and 2 s
    EXPECT_EQ(s[0].mode, dc::NodeStatus::kModeOperational);
    EXPECT_EQ(s[0].sub_mode, 0);  // the DSDL's zero; arming is the ArmingStatus's
    EXPECT_EQ(s[1].uptime_sec, 2u);
    // The roll moment is clamped: a warning, the saturation bit in the vendor code.
    EXPECT_EQ(s[0].health, dc::NodeStatus::kHealthWarning);
    EXPECT_NE(s[0].vendor_specific_status_code & can::fault::kActuatorSaturated, 0);
    // Sensor lost: failsafe, health ERROR.
    rig.tool.clear();
    for (std::uint64_t k = 2001; k <= 3000; ++k) {
        rig.clock.set(k * 1000);
        rig.fc.poll();
        rig.fc.tick();
        rig.tool.drain(rig.clock.nowMicros());
    }
    EXPECT_EQ(rig.fc.mode(), node::FcMode::Failsafe);
    const auto f = rig.tool.all<dc::NodeStatus>(dc::NodeStatus::kDataTypeId, dc::TransferKind::Message);
    ASSERT_EQ(f.size(), 1u);
    EXPECT_EQ(f[0].health, dc::NodeStatus::kHealthError);
    EXPECT_NE(f[0].vendor_specific_status_code & can::fault::kSensorTimeout, 0);
    // Transfers sent: an ArrayCommand a tick, three NodeStatus, seven SafetyState and ArmingStatus
    // (2 Hz from 0 s), the GetSet response, and the LogMessages of the faults' appearances and clearings.
    EXPECT_EQ(rig.fc.txCounters().transfers, 3000u + 3u + 14u + 1u + rig.fc.counters().logMessages);
}

TEST(DronecanFcNode, SaveAndRestart) {
    Rig<float> rig;
    (void)getSet(rig, "fsmc.delta", dc::ParamValue::makeRealValue(0.25f));
    dc::ParamExecuteOpcode::Request save{};
    save.opcode = dc::ParamExecuteOpcode::Request::kOpcodeSave;
    ASSERT_TRUE(rig.tool.io.request<dc::ParamExecuteOpcode>(save, 10, 24, 0));
    rig.fc.poll();
    EXPECT_DOUBLE_EQ(rig.hooks.saved.controller.delta, 0.25);
    (void)getSet(rig, "fsmc.delta", dc::ParamValue::makeRealValue(0.5f));
    // Wrong magic: refused; right magic: ok, and the node returns to the saved configuration.
    dc::RestartNode::Request bad{};
    bad.magic_number = 1;
    rig.tool.clear();
    ASSERT_TRUE(rig.tool.io.request<dc::RestartNode>(bad, 10, 24, 0));
    rig.fc.poll();
    rig.tool.drain(0);
    auto r = rig.tool.all<dc::RestartNode::Response>(dc::RestartNode::kDataTypeId, dc::TransferKind::Response);
    ASSERT_EQ(r.size(), 1u);
    EXPECT_FALSE(r[0].ok);
    EXPECT_EQ(rig.fc.config().controller.delta, static_cast<double>(0.5f));
    dc::RestartNode::Request good{};
    good.magic_number = dc::RestartNode::Request::kMagicNumber;
    rig.tool.clear();
    ASSERT_TRUE(rig.tool.io.request<dc::RestartNode>(good, 10, 24, 0));
    rig.fc.poll();
    rig.tool.drain(0);
    r = rig.tool.all<dc::RestartNode::Response>(dc::RestartNode::kDataTypeId, dc::TransferKind::Response);
    ASSERT_EQ(r.size(), 1u);
    EXPECT_TRUE(r[0].ok);
    EXPECT_EQ(rig.fc.config().controller.delta, static_cast<double>(0.25f));
    EXPECT_EQ(rig.fc.counters().restarts, 1u);
    EXPECT_EQ(rig.fc.counters().restartsRefused, 1u);
}

// ERASE forgets what SAVE stored: a restart after it returns to the configuration the node was built
// with, not to the erased one (found by tests/fuzz/fuzz_dronecan_fc).
TEST(DronecanFcNode, RestartAfterEraseReturnsToTheBuiltInConfiguration) {
    Rig<float> rig;
    auto opcode = [&](std::uint8_t op) {
        dc::ParamExecuteOpcode::Request q{};
        q.opcode = op;
        ASSERT_TRUE(rig.tool.io.request<dc::ParamExecuteOpcode>(q, 10, 24, 0));
        rig.fc.poll();
    };
    (void)getSet(rig, "fsmc.delta", dc::ParamValue::makeRealValue(0.25f));
    opcode(dc::ParamExecuteOpcode::Request::kOpcodeSave);
    opcode(dc::ParamExecuteOpcode::Request::kOpcodeErase);
    EXPECT_TRUE(rig.hooks.erased);
    EXPECT_EQ(rig.fc.config().controller.delta, static_cast<double>(0.25f));  // still flying it
    dc::RestartNode::Request good{};
    good.magic_number = dc::RestartNode::Request::kMagicNumber;
    ASSERT_TRUE(rig.tool.io.request<dc::RestartNode>(good, 10, 24, 0));
    rig.fc.poll();
    EXPECT_EQ(rig.fc.counters().restarts, 1u);
    EXPECT_EQ(rig.fc.config(), rig.cfg);
}

// A RestartNode answered ok restarts the node even when a refused one (wrong magic) arrives after it
// in the same poll (found by tests/fuzz/fuzz_dronecan_fc).
TEST(DronecanFcNode, RefusedRestartDoesNotCancelAnAcceptedOne) {
    Rig<float> rig;
    (void)getSet(rig, "fsmc.delta", dc::ParamValue::makeRealValue(0.5f));
    dc::RestartNode::Request good{};
    good.magic_number = dc::RestartNode::Request::kMagicNumber;
    dc::RestartNode::Request bad{};
    bad.magic_number = 1;
    rig.tool.clear();
    ASSERT_TRUE(rig.tool.io.request<dc::RestartNode>(good, 10, 24, 0));
    ASSERT_TRUE(rig.tool.io.request<dc::RestartNode>(bad, 10, 24, 0));
    rig.fc.poll();
    rig.tool.drain(0);
    const auto r = rig.tool.all<dc::RestartNode::Response>(dc::RestartNode::kDataTypeId, dc::TransferKind::Response);
    ASSERT_EQ(r.size(), 2u);
    EXPECT_TRUE(r[0].ok);
    EXPECT_FALSE(r[1].ok);
    EXPECT_EQ(rig.fc.config().controller.delta, 0.1);  // restarted: the start configuration
    EXPECT_EQ(rig.fc.counters().restarts, 1u);
}

// A write while flying changes the trajectory from that tick on and nothing before it; in Q16 the
// retuned law holds the bits of one started with the new value (same state).
template <class T>
void liveWriteCase() {
    Rig<T> a, b;
    std::vector<float> ma, mb;
    auto record = [](Rig<T>& r, std::vector<float>& m) {
        const auto cmds = r.tool.template all<dc::ActuatorArrayCommand>(dc::ActuatorArrayCommand::kDataTypeId,
                                                                         dc::TransferKind::Message);
        for (const auto& c : cmds) m.push_back(c.commands.items[0].command_value);
        r.tool.clear();
    };
    auto fly = [](Rig<T>& r, std::uint64_t k) {
        r.clock.set(k * 1000);
        const double t = static_cast<double>(k) * 1e-3;
        r.sendSolution(0.1 * std::sin(3 * t), 0.05, 0.2 * t, 0.3 * std::cos(3 * t), 0.0, 0.2);
        r.fc.poll();
        r.fc.tick();
        r.tool.drain(r.clock.nowMicros());
    };
    for (std::uint64_t k = 1; k <= 50; ++k) {
        fly(a, k);
        fly(b, k);
        record(a, ma);
        record(b, mb);
    }
    (void)getSet(b, "fsmc.epsilon_x", dc::ParamValue::makeRealValue(2.0f));
    b.tool.clear();
    for (std::uint64_t k = 51; k <= 60; ++k) {
        fly(a, k);
        fly(b, k);
        record(a, ma);
        record(b, mb);
    }
    ASSERT_EQ(ma.size(), 60u);
    ASSERT_EQ(mb.size(), 60u);
    for (std::size_t i = 0; i < 50; ++i) EXPECT_EQ(ma[i], mb[i]) << i;
    int differ = 0;
    for (std::size_t i = 50; i < 60; ++i) differ += ma[i] != mb[i];
    EXPECT_EQ(differ, 10);
    // Only the x axis's epsilon changed.
    EXPECT_EQ(b.fc.config().controller.epsilon[1], 0.5);
    EXPECT_TRUE(b.ctl.params().epsilon(0) == static_cast<T>(2.0));
}

TEST(DronecanFcNode, LiveWriteFloat) { liveWriteCase<float>(); }
TEST(DronecanFcNode, LiveWriteQ16) { liveWriteCase<Q16>(); }

TEST(DronecanFcNode, CountsEveryFrame) {
    Rig<float> rig;
    rig.tool.raw("0801550A#0C000000003412C3");  // a NodeStatus: the node monitor takes it
    rig.tool.raw("180B8AFF#4066736D632E6C22");  // a GetSet middle frame without its start
    rig.tool.raw("18018AFE#C9");                // GetNodeInfo request to node 10 from node 126
    rig.tool.raw("18018A7F#C9");                // bit 7 clear: message 394 from 127, unknown
    rig.tool.raw("18018BFE#C9");                // GetNodeInfo request to node 11: not for us
    rig.fc.poll();
    const auto& c = rig.fc.rxCounters();
    EXPECT_EQ(c.total(), 5u);
    EXPECT_EQ(c.unknownType, 1u);
    EXPECT_EQ(c.missingStart, 1u);
    EXPECT_EQ(c.notForUs, 1u);
    EXPECT_EQ(c.accepted, 2u);
    EXPECT_EQ(rig.fc.counters().nodeInfoRequests, 1u);
    EXPECT_EQ(rig.fc.counters().nodeTransfers, 1u);
    EXPECT_EQ(rig.fc.nodeMonitor().counters().statusMessages, 1u);
}

// ---- the node on a shared bus ------------------------------------------------------------------

/// `m` framed as a message of data type `id` from node `source` (a vendor type at another ID).
template <class Msg>
void sendAs(hal::CanBus& bus, const Msg& m, std::uint16_t id, std::uint8_t source, std::uint8_t tid) {
    dc::Payload<Msg> p;
    ASSERT_TRUE(dc::encode(m, p).ok());
    dc::TxTransfer t{};
    t.dataTypeId = id;
    t.signature = Msg::kSignature;
    t.priority = 16;
    t.source = source;
    t.transferId = tid;
    t.payload = p.view();
    std::array<hal::CanFrame, 8> frames{};
    const auto r = dc::encodeTransfer(t, frames);
    ASSERT_TRUE(r.ok());
    for (std::size_t i = 0; i < r.frames; ++i) ASSERT_EQ(bus.send(frames[i]), hal::IoResult::Done);
}

/// The frames a port saw, as "IIIIIIII#DD..." (cansend syntax).
std::vector<std::string> framesOn(hal::CanBus& port) {
    std::vector<std::string> out;
    hal::CanFrame f{};
    while (port.receive(f) == hal::IoResult::Done) {
        std::array<char, 40> buf{};
        int n = std::snprintf(buf.data(), buf.size(), "%08X#", f.id);
        for (std::size_t i = 0; i < f.dlc; ++i) {
            n += std::snprintf(buf.data() + n, buf.size() - static_cast<std::size_t>(n), "%02X", f.data[i]);
        }
        out.emplace_back(buf.data());
    }
    return out;
}

// Task: NodeStatus on its own timer. Polled for 5 s without an ahrs.Solution (and without a tick):
// exactly five NodeStatus, at 1.0 s ... 5.0 s, uptime 1 ... 5, INITIALIZATION, sub_mode 0.
TEST(DronecanFcNodeShared, NodeStatusOnItsOwnTimerWithoutAhrs) {
    Rig<float> rig;
    std::vector<std::uint64_t> at;
    for (std::uint64_t k = 1; k <= 5000; ++k) {
        rig.clock.set(k * 1000);
        rig.fc.poll();
        const std::size_t before = rig.tool.got.size();
        rig.tool.drain(rig.clock.nowMicros());
        for (std::size_t i = before; i < rig.tool.got.size(); ++i) {
            if (rig.tool.got[i].dataTypeId == dc::NodeStatus::kDataTypeId) at.push_back(rig.clock.nowMicros());
        }
    }
    const auto s = rig.tool.all<dc::NodeStatus>(dc::NodeStatus::kDataTypeId, dc::TransferKind::Message);
    ASSERT_EQ(s.size(), 5u);
    ASSERT_EQ(at.size(), 5u);
    for (std::size_t i = 0; i < 5; ++i) {
        EXPECT_EQ(at[i], (i + 1) * 1'000'000u) << i;
        EXPECT_EQ(s[i].uptime_sec, i + 1) << i;
        EXPECT_EQ(s[i].mode, dc::NodeStatus::kModeInitialization) << i;
        EXPECT_EQ(s[i].sub_mode, 0) << i;
        EXPECT_EQ(s[i].health, dc::NodeStatus::kHealthOk) << i;
    }
    // SafetyState and ArmingStatus at 2 Hz on their own timer: 0 s, 0.5 s ... 5.0 s (armed at start).
    const auto safety = rig.tool.all<dc::IndicationSafetyState>(dc::IndicationSafetyState::kDataTypeId, dc::TransferKind::Message);
    const auto arming = rig.tool.all<dc::SafetyArmingStatus>(dc::SafetyArmingStatus::kDataTypeId, dc::TransferKind::Message);
    ASSERT_EQ(safety.size(), 11u);
    ASSERT_EQ(arming.size(), 11u);
    EXPECT_EQ(safety[0].status, 255);
    EXPECT_EQ(arming[10].status, 255);
    EXPECT_EQ(rig.fc.txCounters().transfers, 27u);
    EXPECT_EQ(rig.fc.loop().status().ticks, 0u);
}

// The due time is last + period, not the poll's time: polls every 3 ms reach 1.0 s at 1.002 s, the
// next due stays at 2.0 s (2.001 s is the first poll after it), not 2.002 s.
TEST(DronecanFcNodeShared, NodeStatusDueTimesDoNotDrift) {
    Rig<float> rig;
    std::vector<std::uint64_t> at;
    for (std::uint64_t k = 1; k <= 1001; ++k) {
        rig.clock.set(k * 3000);
        const std::size_t before = rig.tool.got.size();
        rig.fc.poll();
        rig.tool.drain(rig.clock.nowMicros());
        for (std::size_t i = before; i < rig.tool.got.size(); ++i) {
            if (rig.tool.got[i].dataTypeId == dc::NodeStatus::kDataTypeId) at.push_back(rig.clock.nowMicros());
        }
    }
    ASSERT_EQ(at.size(), 3u);  // 3.003 s of polls
    EXPECT_EQ(at[0], 1'002'000u);
    EXPECT_EQ(at[1], 2'001'000u);
    EXPECT_EQ(at[2], 3'000'000u);
}

// OPERATIONAL from the first sample; a restart goes back to INITIALIZATION, uptime from 0.
TEST(DronecanFcNodeShared, RestartGoesBackToInitialization) {
    Rig<float> rig;
    for (std::uint64_t k = 1; k <= 1000; ++k) rig.step(k);
    auto s = rig.tool.all<dc::NodeStatus>(dc::NodeStatus::kDataTypeId, dc::TransferKind::Message);
    ASSERT_EQ(s.size(), 1u);
    EXPECT_EQ(s[0].mode, dc::NodeStatus::kModeOperational);
    dc::RestartNode::Request good{};
    good.magic_number = dc::RestartNode::Request::kMagicNumber;
    ASSERT_TRUE(rig.tool.io.request<dc::RestartNode>(good, 10, 24, rig.clock.nowMicros()));
    rig.clock.set(1'000'500);
    rig.fc.poll();  // restarted at 1.0005 s
    rig.tool.clear();
    for (std::uint64_t k = 1001; k <= 2000; ++k) {  // polls without a sample
        rig.clock.set(k * 1000 + 500);
        rig.fc.poll();
        rig.tool.drain(rig.clock.nowMicros());
    }
    s = rig.tool.all<dc::NodeStatus>(dc::NodeStatus::kDataTypeId, dc::TransferKind::Message);
    ASSERT_EQ(s.size(), 1u);  // at 2.0005 s, a second after the restart
    EXPECT_EQ(s[0].mode, dc::NodeStatus::kModeInitialization);
    EXPECT_EQ(s[0].uptime_sec, 1u);
}

// Arming and setpoints only from the command sources (default: node 127); the FC's ArmingStatus
// and SafetyState say what it is: 0 / SAFETY_ON (0) disarmed, 255 / SAFETY_OFF (255) armed.
TEST(DronecanFcNodeShared, ArmingAndSetpointsOnlyFromCommandSources) {
    Rig<float> rig;
    rig.cfg.armAtStart = false;
    control::FuzzySmc<float> ctl = control::makeController<control::FuzzySmc<float>>(rig.cfg.controller);
    node::DronecanFcNode<control::FuzzySmc<float>> fc(rig.cfg, rig.fcPort, rig.clock, ctl, rig.hooks);
    hal::CanBus& spy = *rig.net.attach();
    rig.tool.raw("10044C1E#FFC0");  // dronecan.md: ArmingStatus FULLY_ARMED from node 30: refused
    rig.clock.set(500'000);
    fc.poll();
    EXPECT_EQ(fc.mode(), node::FcMode::Disarmed);
    EXPECT_EQ(fc.counters().armRefused, 1u);
    EXPECT_EQ(fc.counters().armCommands, 0u);
    // At 0.5 s: SafetyState SAFETY_ON (20000 from node 10, priority 16), ArmingStatus DISARMED.
    auto frames = framesOn(spy);
    ASSERT_EQ(frames.size(), 3u);  // the refused request's own frame, then the FC's two
    EXPECT_EQ(frames[1], "104E200A#00C0");
    EXPECT_EQ(frames[2], "10044C0A#00C0");
    // From node 127 (the tool): armed.
    dc::SafetyArmingStatus arm{};
    arm.status = dc::SafetyArmingStatus::kStatusFullyArmed;
    ASSERT_TRUE(rig.tool.io.publish(arm, 16, rig.clock.nowMicros()));
    rig.clock.set(1'000'000);
    fc.poll();
    EXPECT_EQ(fc.mode(), node::FcMode::Armed);
    EXPECT_EQ(fc.counters().armCommands, 1u);
    frames = framesOn(spy);
    ASSERT_EQ(frames.size(), 4u);  // the tool's ArmingStatus, NodeStatus, SafetyState, ArmingStatus
    EXPECT_EQ(frames[2], "104E200A#FFC1");
    EXPECT_EQ(frames[3], "10044C0A#FFC1");
    // A setpoint from node 20 (the AHRS) is refused; from node 127 taken.
    dc::AttitudeTarget a{};
    a.roll = 0.1f;
    sendAs(rig.toolPort, a, dc::AttitudeTarget::kDataTypeId, 20, 0);
    fc.poll();
    EXPECT_EQ(fc.counters().setpointsRefusedSource, 1u);
    EXPECT_EQ(fc.counters().setpointsAccepted, 0u);
    sendAs(rig.toolPort, a, dc::AttitudeTarget::kDataTypeId, 127, 0);
    fc.poll();
    EXPECT_EQ(fc.counters().setpointsAccepted, 1u);
    EXPECT_EQ(ctl.target()(0), 0.1f);
}

// The vendor ID of fsmc.AttitudeTarget is a parameter: a write moves the receive table's row at once.
TEST(DronecanFcNodeShared, AttitudeTargetTypeIdIsAParameter) {
    Rig<float> rig;
    constexpr std::string_view name = "uavcan.dtid-fsmc.AttitudeTarget";
    auto r = getSet(rig, name, dc::ParamValue::makeEmpty());
    EXPECT_EQ(r.value, dc::ParamValue::makeIntegerValue(dc::AttitudeTarget::kDataTypeId));
    EXPECT_EQ(r.default_value, dc::ParamValue::makeIntegerValue(dc::AttitudeTarget::kDataTypeId));
    EXPECT_EQ(r.min_value, dc::ParamNumericValue::makeIntegerValue(20000));
    EXPECT_EQ(r.max_value, dc::ParamNumericValue::makeIntegerValue(20999));
    r = getSet(rig, name, dc::ParamValue::makeIntegerValue(21000));  // outside the vendor range
    EXPECT_EQ(r.value, dc::ParamValue::makeIntegerValue(dc::AttitudeTarget::kDataTypeId));
    r = getSet(rig, name, dc::ParamValue::makeIntegerValue(20123));
    EXPECT_EQ(r.value, dc::ParamValue::makeIntegerValue(20123));
    EXPECT_EQ(r.default_value, dc::ParamValue::makeIntegerValue(dc::AttitudeTarget::kDataTypeId));
    EXPECT_EQ(rig.fc.attitudeTargetTypeId(), 20123);
    EXPECT_EQ(rig.fc.config().dronecan.attitudeTargetTypeId, 20123);
    dc::AttitudeTarget a{};
    a.pitch = 0.2f;
    const std::uint64_t unknownBefore = rig.fc.rxCounters().unknownType;
    sendAs(rig.toolPort, a, dc::AttitudeTarget::kDataTypeId == 20123 ? 20124 : dc::AttitudeTarget::kDataTypeId, 127, 1);
    rig.fc.poll();
    EXPECT_EQ(rig.fc.counters().setpointsAccepted, 0u);
    EXPECT_EQ(rig.fc.rxCounters().unknownType, unknownBefore + 2u);  // both frames of the old ID
    sendAs(rig.toolPort, a, 20123, 127, 2);
    rig.fc.poll();
    EXPECT_EQ(rig.fc.counters().setpointsAccepted, 1u);
    EXPECT_EQ(rig.ctl.target()(1), 0.2f);
}

// ArrayCommand as ArduPilot's servos read it: actuator IDs 1, 2, 3, UNITLESS, moment / its limit,
// clamped to -1 .. 1.
TEST(DronecanFcNodeShared, UnitlessArrayCommand) {
    Rig<float> rig;
    rig.cfg.dronecan.arrayMode = node::ArrayMode::Unitless;
    rig.cfg.momentLimit = {0.001, 2.0, 3.0};
    control::FuzzySmc<float> ctl = control::makeController<control::FuzzySmc<float>>(rig.cfg.controller);
    node::DronecanFcNode<control::FuzzySmc<float>> fc(rig.cfg, rig.fcPort, rig.clock, ctl, rig.hooks);
    rig.clock.set(1000);
    rig.sendSolution(0.1, -0.2, 0.3, 0.5, -0.25, 1.0);
    ASSERT_EQ(fc.poll(), 1u);
    fc.tick();
    rig.tool.drain(1000);
    const auto a = rig.tool.all<dc::ActuatorArrayCommand>(dc::ActuatorArrayCommand::kDataTypeId, dc::TransferKind::Message);
    ASSERT_EQ(a.size(), 1u);
    ASSERT_EQ(a[0].commands.size, 3u);
    const auto& m = fc.loop().lastCommand();
    for (std::size_t i = 0; i < 3; ++i) {
        EXPECT_EQ(a[0].commands.items[i].actuator_id, i + 1);
        EXPECT_EQ(a[0].commands.items[i].command_type, dc::ActuatorCommand::kCommandTypeUnitless);
    }
    // Roll clamped at 0.001 N m: exactly +-1 (the limit over itself).
    EXPECT_EQ(std::abs(a[0].commands.items[0].command_value), 1.0f);
    EXPECT_EQ(a[0].commands.items[0].command_value, m(0) > 0 ? 1.0f : -1.0f);
    for (std::size_t i = 1; i < 3; ++i) {
        const float want = m(static_cast<Eigen::Index>(i)) / static_cast<float>(rig.cfg.momentLimit[i]);
        ASSERT_LT(std::abs(want), 1.0f);
        ASSERT_GT(std::abs(want), 0.01f);
        EXPECT_NEAR(a[0].commands.items[i].command_value, want, 1e-3f * std::abs(want)) << i;  // float16
    }
}

class DefaultsHooks final : public node::ParamHooks {
public:
    explicit DefaultsHooks(node::FcConfig d) : d_(d) {}
    bool accept(const node::FcConfig& c) noexcept override { return node::paramsInRange(c); }
    bool save(const node::FcConfig&) noexcept override { return true; }
    bool erase() noexcept override { return true; }
    node::FcConfig defaults(const node::FcConfig&) const noexcept override { return d_; }

private:
    node::FcConfig d_;
};

// The specification's parameter rules: GetSet's default_value is the default whatever was written;
// ERASE then RestartNode returns to the defaults, not to the saved values the node started with.
TEST(DronecanFcNodeShared, EraseThenRestartReturnsToTheDefaults) {
    Rig<float> rig;
    node::FcConfig defaults = rig.cfg;
    defaults.controller.delta = 0.15;  // config.json's (without the saved parameters)
    node::FcConfig started = rig.cfg;
    started.controller.delta = 0.25;   // with the saved ones: what this start read
    DefaultsHooks hooks(defaults);
    control::FuzzySmc<float> ctl = control::makeController<control::FuzzySmc<float>>(started.controller);
    node::DronecanFcNode<control::FuzzySmc<float>> fc(started, rig.fcPort, rig.clock, ctl, hooks);
    auto getSetOn = [&](dc::ParamValue v) {
        dc::ParamGetSet::Request q{};
        q.value = v;
        (void)dc::assignText(q.name, "fsmc.delta");
        rig.tool.clear();
        EXPECT_TRUE(rig.tool.io.request<dc::ParamGetSet>(q, 10, 24, 0));
        fc.poll();
        rig.tool.drain(0);
        const auto r = rig.tool.all<dc::ParamGetSet::Response>(dc::ParamGetSet::kDataTypeId, dc::TransferKind::Response);
        EXPECT_EQ(r.size(), 1u);
        return r.empty() ? dc::ParamGetSet::Response{} : r[0];
    };
    auto r = getSetOn(dc::ParamValue::makeEmpty());
    EXPECT_EQ(r.value, dc::ParamValue::makeRealValue(0.25f));
    EXPECT_EQ(r.default_value, dc::ParamValue::makeRealValue(0.15f));
    r = getSetOn(dc::ParamValue::makeRealValue(0.4f));  // a value other than the default
    EXPECT_EQ(r.value, dc::ParamValue::makeRealValue(0.4f));
    EXPECT_EQ(r.default_value, dc::ParamValue::makeRealValue(0.15f));
    dc::ParamExecuteOpcode::Request erase{};
    erase.opcode = dc::ParamExecuteOpcode::Request::kOpcodeErase;
    ASSERT_TRUE(rig.tool.io.request<dc::ParamExecuteOpcode>(erase, 10, 24, 0));
    fc.poll();
    EXPECT_EQ(fc.config().controller.delta, static_cast<double>(0.4f));  // flying it until the restart
    dc::RestartNode::Request good{};
    good.magic_number = dc::RestartNode::Request::kMagicNumber;
    ASSERT_TRUE(rig.tool.io.request<dc::RestartNode>(good, 10, 24, 0));
    fc.poll();
    EXPECT_EQ(fc.config().controller.delta, 0.15);
}

// debug.LogMessage when a fault appears or clears: source "fsmc.fc", WARNING/ERROR by fault, INFO
// when it clears (100 ms unseen); a burst of three, then one per 100 ms; the rest counted.
TEST(DronecanFcNodeShared, LogMessagesOnFaultTransitionsRateLimited) {
    Rig<float> rig;
    (void)getSet(rig, "fsmc.moment_limit_l", dc::ParamValue::makeRealValue(0.001f));  // clamped from tick 1
    rig.tool.clear();
    EXPECT_EQ(rig.fc.setTarget(math::Vec3<float>(0.0f, 1.5f, 0.0f)), control::TargetCheck::PitchAtLimit);
    rig.fc.noteOverrun();
    std::vector<std::pair<std::uint64_t, dc::DebugLogMessage>> logs;
    auto collect = [&] {
        const auto l = rig.tool.all<dc::DebugLogMessage>(dc::DebugLogMessage::kDataTypeId, dc::TransferKind::Message);
        for (const auto& m : l) logs.emplace_back(rig.clock.nowMicros(), m);
        rig.tool.clear();
    };
    for (std::uint64_t k = 1; k <= 250; ++k) {
        if (k <= 40) {
            rig.step(k);  // samples until 40 ms: the roll moment clamped every tick
        } else {
            rig.clock.set(k * 1000);  // then none: the sensor times out
            rig.fc.poll();
            rig.fc.tick();
            rig.tool.drain(rig.clock.nowMicros());
        }
        collect();
    }
    auto text = [](const dc::DebugLogMessage& m) { return std::string(dc::textView(m.text)); };
    ASSERT_GE(logs.size(), 4u);
    // Tick 1 (1 ms): three faults appear, a burst of three (bit order).
    EXPECT_EQ(logs[0].first, 1000u);
    EXPECT_EQ(text(logs[0].second), "setpoint refused appeared");
    EXPECT_EQ(logs[0].second.level.value, dc::DebugLogLevel::kWarning);
    EXPECT_EQ(dc::textView(logs[0].second.source), "fsmc.fc");
    EXPECT_EQ(text(logs[1].second), "moment clamped appeared");
    EXPECT_EQ(text(logs[2].second), "loop overrun appeared");
    EXPECT_EQ(logs[2].first, 1000u);
    // The sensor times out at 44 ms (the 40 ms sample held three ticks): no token left, counted.
    // At 101 ms one token: the setpoint refusal, unseen for 100 ms, clears (INFO); the overrun's
    // clearing in the same tick finds none; the clamp (last at 43 ms) clears at 143 ms, before the
    // next token (201 ms): counted too. Nothing else changes until 250 ms.
    EXPECT_EQ(logs[3].first, 101'000u);
    EXPECT_EQ(text(logs[3].second), "setpoint refused cleared");
    EXPECT_EQ(logs[3].second.level.value, dc::DebugLogLevel::kInfo);
    EXPECT_EQ(logs.size(), 4u);
    EXPECT_EQ(rig.fc.counters().logMessages, 4u);
    EXPECT_EQ(rig.fc.counters().logSuppressed, 3u);
}

// GlobalTimeSync from a master on the bus: the FC's bus time is its clock plus the offset.
TEST(DronecanFcNodeShared, FollowsGlobalTimeSync) {
    Rig<float> rig;
    dc::NodeIo<4, 400> master{rig.toolPort, 7, {}};
    dc::GlobalTimeSync m{};
    rig.clock.set(100'000);
    ASSERT_TRUE(master.publish(m, 0, rig.clock.nowMicros()));  // transfer ID 0, no previous: 0
    rig.fc.poll();                                            // taken at 100 ms
    EXPECT_EQ(rig.fc.busTimeUs(), 100'000u);                   // no offset yet: the node's clock
    m.previous_transmission_timestamp_usec = 7'000'000'000u;  // the master's time of the first
    rig.clock.set(200'000);
    ASSERT_TRUE(master.publish(m, 0, rig.clock.nowMicros()));  // transfer ID 1
    rig.fc.poll();
    ASSERT_TRUE(rig.fc.timeSync().offsetUs().has_value());
    EXPECT_EQ(*rig.fc.timeSync().offsetUs(), 7'000'000'000 - 100'000);
    EXPECT_EQ(rig.fc.busTimeUs(), 7'000'100'000u);
    EXPECT_EQ(rig.fc.timeSync().masterNodeId(), 7);
    EXPECT_EQ(rig.fc.counters().timeSyncs, 2u);
}

// ---- two buses ---------------------------------------------------------------------------------

/// A bus whose controller state the test sets, and that records each frame's sendBy deadline.
class StateBus final : public hal::CanBus {
public:
    explicit StateBus(hal::CanBus& inner) : inner_(inner) {}
    hal::IoResult send(const hal::CanFrame& f) noexcept override {
        deadlines.push_back(0);
        return refuse ? hal::IoResult::Error : inner_.send(f);
    }
    hal::IoResult sendBy(const hal::CanFrame& f, std::uint64_t deadlineUs) noexcept override {
        deadlines.push_back(deadlineUs);
        return refuse ? hal::IoResult::Error : inner_.send(f);
    }
    hal::IoResult receive(hal::CanFrame& f) noexcept override { return inner_.receive(f); }
    [[nodiscard]] const hal::BusCounters& counters() const noexcept override {
        c_ = inner_.counters();
        c_.errorState = state;
        return c_;
    }
    hal::BusErrorState state = hal::BusErrorState::Active;
    bool refuse = false;
    std::vector<std::uint64_t> deadlines;

private:
    hal::CanBus& inner_;
    mutable hal::BusCounters c_{};
};

/// The FC on two buses, a tool and the AHRS (node 20) on both.
struct TwoBusRig {
    using C = control::FuzzySmc<float>;
    hal::host::SimClock clock;
    hal::host::VirtualCanNetwork net1{&clock}, net2{&clock};
    hal::CanBus& fc1 = *net1.attach();
    hal::CanBus& fc2 = *net2.attach();
    hal::CanBus& tool1 = *net1.attach();
    hal::CanBus& tool2 = *net2.attach();
    StateBus s1{fc1}, s2{fc2};
    node::FcConfig cfg = [] {
        node::FcConfig c;
        c.armAtStart = true;
        c.controller.dt = 0.002;
        return c;
    }();
    C ctl = control::makeController<C>(cfg.controller);
    Hooks hooks;
    node::DronecanFcNode<C> fc{cfg, s1, s2, clock, ctl, hooks};
    dc::NodeIo<4, 400> tool{tool1, tool2, 127, node::kFcNodeSentTypes};
    dc::NodeIo<4, 400> ahrs{tool1, tool2, 20, {}};
    std::vector<dc::NodeStatus> status;
    std::uint64_t arrays = 0;

    void step(std::uint64_t k) {
        clock.set(k * 2000);
        dc::AhrsSolution s{};
        s.orientation_xyzw = {0.0f, 0.0f, 0.0f, 1.0f};
        (void)ahrs.publish(s, 8, clock.nowMicros());
        fc.poll();
        fc.tick();
        tool.poll(clock.nowMicros(), [&](const dc::RxTransfer& t) {
            if (dc::isMessage<dc::ActuatorArrayCommand>(t)) ++arrays;
            dc::NodeStatus n{};
            if (dc::isMessage<dc::NodeStatus>(t) && dc::decode(t.payload, n) == dc::Error::None) status.push_back(n);
        });
    }
};

TEST(DronecanFcNodeRedundant, EveryTransferOnBothBusesEachTakenOnce) {
    TwoBusRig rig;
    for (std::uint64_t k = 1; k <= 600; ++k) rig.step(k);  // 1.2 s
    EXPECT_EQ(rig.fc.samples(), 600u);
    EXPECT_EQ(rig.arrays, 600u);  // the tool takes each ArrayCommand once
    ASSERT_EQ(rig.status.size(), 1u);
    EXPECT_EQ(rig.status[0].health, dc::NodeStatus::kHealthOk);
    EXPECT_EQ(rig.status[0].vendor_specific_status_code, node::iface_bits::kRedundant);
    const auto a = rig.fc.interfaceStatus(0).io;
    const auto b = rig.fc.interfaceStatus(1).io;
    // 600 ArrayCommand (2 frames), a NodeStatus, three SafetyState and three ArmingStatus (0, 0.5,
    // 1.0 s) on each bus.
    EXPECT_EQ(a.framesSent, 1207u);
    EXPECT_EQ(b.framesSent, 1207u);
    EXPECT_EQ(a.framesReceived, 3000u);
    EXPECT_EQ(b.framesReceived, 3000u);
    EXPECT_EQ(a.duplicatesDropped, 0u);
    EXPECT_EQ(b.duplicatesDropped, 3000u);  // each ahrs.Solution frame's copy
    EXPECT_EQ(rig.fc.rxCounters().otherInterface, 3000u);
    EXPECT_EQ(a.failures + b.failures, 0u);
    // The deadlines: a command one period (2 ms) from now, NodeStatus a second.
    ASSERT_FALSE(rig.s1.deadlines.empty());
    EXPECT_EQ(rig.s1.deadlines[0], 2000u + 500'000u);  // SafetyState at the first poll (2 ms): half a second
    EXPECT_EQ(rig.s1.deadlines[2], 2000u + 2000u);     // the first tick's command at 2 ms
    std::uint64_t statusDeadlines = 0;
    for (std::uint64_t d : rig.s1.deadlines) statusDeadlines += d == 1'000'000u + 1'000'000u ? 1u : 0u;
    EXPECT_EQ(statusDeadlines, 1u);
}

TEST(DronecanFcNodeRedundant, ASilentBusIsMarkedFailedAfter20Ms) {
    TwoBusRig rig;
    for (std::uint64_t k = 1; k <= 100; ++k) rig.step(k);
    // The AHRS stops sending on bus 1 (its interface 0 marked failed: it sends on bus 2 only).
    rig.ahrs.markFailed(0, rig.clock.nowMicros());
    const std::uint64_t silentFrom = rig.clock.nowMicros();  // the last frame on bus 1 came at 200 ms
    for (std::uint64_t k = 101; k <= 600; ++k) rig.step(k);
    EXPECT_EQ(rig.fc.samples(), 599u);  // one lost at the switch (2 ms of silence is not more than 2 ms)
    const node::InterfaceStatus a = rig.fc.interfaceStatus(0);
    EXPECT_TRUE(a.io.failed);
    EXPECT_EQ(a.lastFailure, node::InterfaceFailure::Silent);
    // Silent for more than 20 ms while bus 2 received: at the tick 22 ms after its last frame.
    EXPECT_EQ(a.io.failedAtUs, silentFrom + 22'000u);
    EXPECT_EQ(a.io.failures, 1u);
    EXPECT_FALSE(rig.fc.interfaceStatus(1).io.failed);
    // From then the FC sends on bus 2 only; the tool, listening to bus 1, loses one command at its
    // own switch (the same 2 ms rule).
    EXPECT_EQ(rig.arrays, 599u);
    const std::uint64_t sentOn1 = a.io.framesSent;
    rig.step(601);
    EXPECT_EQ(rig.fc.interfaceStatus(0).io.framesSent, sentOn1);
    ASSERT_EQ(rig.status.size(), 1u);
    // A degraded link that works: WARNING (not ERROR), interface 0's failed bit.
    EXPECT_EQ(rig.status[0].health, dc::NodeStatus::kHealthWarning);
    EXPECT_EQ(rig.status[0].vendor_specific_status_code, node::iface_bits::kRedundant | node::iface_bits::kFailed0);
    // Bus 1 comes back: taken back into use after 1 s of frames on it.
    rig.ahrs.restore(0);
    for (std::uint64_t k = 602; k <= 1101; ++k) rig.step(k);
    EXPECT_TRUE(rig.fc.interfaceStatus(0).io.failed);
    rig.step(1102);
    EXPECT_FALSE(rig.fc.interfaceStatus(0).io.failed);
    EXPECT_EQ(rig.fc.interfaceStatus(0).io.restorations, 1u);
}

TEST(DronecanFcNodeRedundant, ErrorPassiveOrRefusingBusIsFailedAtOnceNeverBoth) {
    TwoBusRig rig;
    for (std::uint64_t k = 1; k <= 10; ++k) rig.step(k);
    rig.s2.state = hal::BusErrorState::Passive;
    rig.step(11);
    EXPECT_TRUE(rig.fc.interfaceStatus(1).io.failed);
    EXPECT_EQ(rig.fc.interfaceStatus(1).io.failedAtUs, 22'000u);
    EXPECT_EQ(rig.fc.interfaceStatus(1).lastFailure, node::InterfaceFailure::ErrorPassive);
    EXPECT_EQ(rig.fc.nodeStatus().health, dc::NodeStatus::kHealthWarning);
    EXPECT_EQ(rig.fc.nodeStatus().vendor_specific_status_code,
              node::iface_bits::kRedundant | node::iface_bits::kFailed1 | node::iface_bits::kPassive1);
    // Bus 1 then refuses frames: it is the last one in use, so it is not marked failed.
    rig.s1.refuse = true;
    for (std::uint64_t k = 12; k <= 20; ++k) rig.step(k);
    EXPECT_FALSE(rig.fc.interfaceStatus(0).io.failed);
    // Bus 2 recovers (active, receiving): taken back after 1 s of it; then bus 1, refusing
    // frames for more than 3 ticks, fails at once.
    rig.s2.state = hal::BusErrorState::Active;
    rig.step(21);
    for (std::uint64_t k = 22; k <= 520; ++k) rig.step(k);
    EXPECT_TRUE(rig.fc.interfaceStatus(1).io.failed);  // 998 ms of health: not yet
    rig.step(521);                                      // 1 s after tick 21
    EXPECT_FALSE(rig.fc.interfaceStatus(1).io.failed);
    EXPECT_EQ(rig.fc.interfaceStatus(1).io.restorations, 1u);
    rig.step(522);
    EXPECT_TRUE(rig.fc.interfaceStatus(0).io.failed);
    EXPECT_EQ(rig.fc.interfaceStatus(0).lastFailure, node::InterfaceFailure::Refused);
    EXPECT_EQ(rig.fc.interfaceStatus(0).io.failedAtUs, 522u * 2000u);
    EXPECT_EQ(rig.fc.samples(), 522u);
}

TEST(DronecanFcNodeRedundant, OneBusNodeIsUnchanged) {
    Rig<float> rig;
    for (std::uint64_t k = 1; k <= 1000; ++k) rig.step(k);
    EXPECT_EQ(rig.fc.interfaceCount(), 1u);
    EXPECT_EQ(rig.fc.interfaceBits(), 0u);
    EXPECT_EQ(rig.fc.interfaceStatus(0).io.framesReceived, 5000u);
    EXPECT_EQ(rig.fc.rxCounters().otherInterface, 0u);
}

// ---- the nodes on the bus: allocation, monitoring, ESC telemetry --------------------------------

/// Every LogMessage text the tool received.
std::vector<std::string> logTexts(const Tool& t) {
    std::vector<std::string> out;
    for (const auto& m : t.all<dc::DebugLogMessage>(dc::DebugLogMessage::kDataTypeId, dc::TransferKind::Message)) {
        out.emplace_back(dc::textView(m.text));
    }
    return out;
}

TEST(DronecanFcNodeNodes, AllocatesAnAnonymousNodeItsPreferredId) {
    Rig<float> rig;
    static constexpr std::array kTypes{dc::messageType<dc::DynamicNodeIdAllocation>()};
    dc::NodeIo<1, 64> io(rig.toolPort, 0, kTypes);
    const std::array<std::uint8_t, 16> uid{0xA1, 0xA2, 0xA3, 0xA4, 0xA5, 0xA6, 0xA7, 0xA8,
                                           0xA9, 0xAA, 0xAB, 0xAC, 0xAD, 0xAE, 0xAF, 0xB0};
    dc::DnaClient client(uid, 42, 7);
    std::uint64_t at = 0;
    for (std::uint64_t k = 1; k <= 5000 && !client.allocated(); ++k) {
        rig.clock.set(k * 1000);
        rig.fc.poll();
        io.poll(k * 1000, [&](const dc::RxTransfer& t) { client.handle(t, k * 1000); });
        client.poll(io, k * 1000);
        if (client.allocated()) at = k * 1000;
    }
    ASSERT_TRUE(client.allocated());
    EXPECT_EQ(*client.allocated(), 42);
    // The first request at the client's random period (600..1000 ms), the two follow-ups within
    // 400 ms each: three requests answered three times.
    EXPECT_GE(at, 600'000u);
    EXPECT_LE(at, 1'000'000u + 2 * 400'000u + 3'000u);
    EXPECT_EQ(client.counters().requests + client.counters().followups, 3u);
    EXPECT_EQ(rig.fc.allocator().counters().answersSent, 3u);
    ASSERT_EQ(rig.fc.allocator().entries().size(), 1u);
    EXPECT_EQ(rig.fc.allocator().entries()[0].nodeId, 42);
    EXPECT_EQ(rig.fc.allocator().entries()[0].uniqueId, uid);
}

TEST(DronecanFcNodeNodes, WithoutTheAllocatorNoAnswer) {
    Rig<float> rig;
    rig.cfg.dronecan.allocator = false;
    node::DronecanFcNode<Rig<float>::C> fc(rig.cfg, rig.fcPort, rig.clock, rig.ctl, rig.hooks);
    static constexpr std::array kTypes{dc::messageType<dc::DynamicNodeIdAllocation>()};
    dc::NodeIo<1, 64> io(rig.toolPort, 0, kTypes);
    dc::DnaClient client(std::array<std::uint8_t, 16>{1, 2, 3}, 42, 7);
    for (std::uint64_t k = 1; k <= 5000; ++k) {
        rig.clock.set(k * 1000);
        fc.poll();
        io.poll(k * 1000, [&](const dc::RxTransfer& t) { client.handle(t, k * 1000); });
        client.poll(io, k * 1000);
    }
    EXPECT_FALSE(client.allocated());
    EXPECT_GE(client.counters().requests, 5u);  // one every 0.6..1 s
    EXPECT_EQ(fc.allocator().counters().answersSent, 0u);
}

TEST(DronecanFcNodeNodes, TheAhrsNodeSilentThreeSecondsIsTheFailsafe) {
    Rig<float> rig;
    dc::NodeStatus st{};
    std::vector<std::uint32_t> zeroFrom, backAt;
    bool zero = false;
    for (std::uint32_t k = 1; k <= 8000; ++k) {  // 1 kHz, 8 s
        rig.clock.set(static_cast<std::uint64_t>(k) * 1000);
        // The AHRS (node 20) sends nothing from 2.0 s to 5.5 s; its NodeStatus each second up to
        // 2.0 s and again from 6.0 s, its Solution every tick outside the silence.
        const bool silent = k > 2000 && k < 5500;
        if (k % 1000 == 0 && !silent) {
            st.uptime_sec = k / 1000;
            ASSERT_TRUE(rig.ahrs.publish(st, 16, rig.clock.nowMicros()));
        }
        if (!silent) rig.sendSolution(0.1, 0.0, 0.0, 0.0, 0.0, 0.0);
        rig.fc.poll();
        rig.fc.tick();
        rig.tool.drain(rig.clock.nowMicros());
        const bool z = static_cast<float>(rig.fc.loop().lastCommand()(0)) == 0.0f;
        if (z && !zero) zeroFrom.push_back(k);
        if (!z && zero) backAt.push_back(k);
        zero = z;
        if (k == 5000) {
            EXPECT_EQ(rig.fc.nodeBits(), 0u) << "3 s after its last transfer (2.0 s): not yet";
        }
        if (k == 5001) {
            EXPECT_EQ(rig.fc.nodeBits(), node::node_bits::kRequiredNodeLost);
            EXPECT_EQ(rig.fc.mode(), node::FcMode::Failsafe);
        }
    }
    // The samples stop: the sensor fail-safe after the timeout (3 ticks); the node is lost 3 s
    // after its last transfer; its first Solution at 5.5 s brings it back with the commands.
    ASSERT_EQ(zeroFrom.size(), 1u);
    ASSERT_EQ(backAt.size(), 1u);
    EXPECT_EQ(zeroFrom[0], 2004u);
    EXPECT_EQ(backAt[0], 5500u);
    EXPECT_EQ(rig.fc.nodeBits(), 0u);
    EXPECT_EQ(rig.fc.mode(), node::FcMode::Armed);
    const auto s = rig.tool.all<dc::NodeStatus>(dc::NodeStatus::kDataTypeId, dc::TransferKind::Message);
    ASSERT_EQ(s.size(), 8u);
    EXPECT_EQ(s[4].health, dc::NodeStatus::kHealthError);  // 5.0 s: the sensor fail-safe
    EXPECT_EQ(s[7].health, dc::NodeStatus::kHealthOk);  // 8.0 s: flying again, no fault since 7.0 s
    const auto logs = logTexts(rig.tool);
    EXPECT_NE(std::find(logs.begin(), logs.end(), "AHRS node 20 lost: fail-safe"), logs.end());
    EXPECT_NE(std::find(logs.begin(), logs.end(), "required nodes back"), logs.end());
    const auto* r = rig.fc.nodeMonitor().find(20);
    ASSERT_NE(r, nullptr);
    EXPECT_EQ(r->role, dc::NodeRole::Ahrs);
    EXPECT_TRUE(r->required);
    EXPECT_EQ(r->lastSeenUs, 8'000'000u);
}

TEST(DronecanFcNodeNodes, AnAhrsWhoseNodeStatusAloneStopsIsNotLost) {
    Rig<float> rig;
    dc::NodeStatus st{};
    for (std::uint32_t k = 1; k <= 6000; ++k) {
        rig.clock.set(static_cast<std::uint64_t>(k) * 1000);
        if (k % 1000 == 0 && k <= 2000) {
            st.uptime_sec = k / 1000;
            ASSERT_TRUE(rig.ahrs.publish(st, 16, rig.clock.nowMicros()));
        }
        rig.sendSolution(0.1, 0.0, 0.0, 0.0, 0.0, 0.0);
        rig.fc.poll();
        rig.fc.tick();
        rig.tool.drain(rig.clock.nowMicros());
    }
    // Offline by the specification's 3 s rule (the table says so), but not silent: its solutions
    // come every tick, so the flight goes on.
    const auto* r = rig.fc.nodeMonitor().find(20);
    ASSERT_NE(r, nullptr);
    EXPECT_FALSE(r->onlineAt(rig.clock.nowMicros()));
    EXPECT_EQ(r->lastHeardUs, 6'000'000u);
    EXPECT_EQ(rig.fc.nodeBits(), 0u);
    EXPECT_EQ(rig.fc.mode(), node::FcMode::Armed);
    EXPECT_NE(static_cast<float>(rig.fc.loop().lastCommand()(0)), 0.0f);
    // The rest of the tool's frames: the FC's GetNodeInfo requests to the AHRS (3 attempts).
    EXPECT_EQ(rig.tool.io.rxCounters().notForUs, 3u);
    EXPECT_EQ(rig.fc.nodeMonitor().counters().infoRequests, 3u);
}

TEST(DronecanFcNodeNodes, AnEscThatStopsReportingIsAFaultNotTheFailsafe) {
    Rig<float> rig;
    rig.cfg.actuators = fsmc::node::Actuators::Motors;
    node::DronecanFcNode<Rig<float>::C> fc(rig.cfg, rig.fcPort, rig.clock, rig.ctl, rig.hooks);
    dc::NodeIo<4, 400> esc(rig.toolPort, 30, {});
    const float rpmAtFull = static_cast<float>(std::sqrt(rig.cfg.mixer.maxThrust / rig.cfg.mixer.thrustCoefficient) *
                                               60.0 / (2.0 * 3.14159265358979323846));
    EXPECT_NEAR(fc.escMonitor().config().rpmAtFull, rpmAtFull, 1e-3f);
    EXPECT_NEAR(rpmAtFull, 7081.9f, 0.1f);  // sqrt(5.5 N / 1e-5 N s^2) = 741.6 rad/s
    for (std::uint32_t k = 1; k <= 2000; ++k) {
        const std::uint64_t now = static_cast<std::uint64_t>(k) * 1000;
        rig.clock.set(now);
        if (k % 1000 == 0) {
            dc::NodeStatus st{};
            st.uptime_sec = k / 1000;
            ASSERT_TRUE(esc.publish(st, 16, now));
        }
        // The ESCs report at 50 Hz what they were commanded, until 1.0 s.
        if (k % 20 == 0 && k <= 1000) {
            for (std::uint8_t i = 0; i < 4; ++i) {
                dc::EscStatus e{};
                e.esc_index = i;
                e.rpm = static_cast<std::int32_t>(std::lround(fc.lastMix().command[i] * rpmAtFull / 8191.0f));
                e.voltage = 16.0f;
                ASSERT_TRUE(esc.publish(e, 16, now));
            }
        }
        rig.sendSolution(0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        fc.poll();
        fc.tick();
        rig.tool.drain(now);
        if (k == 1400) {
            EXPECT_EQ(fc.nodeBits(), 0u) << "0.4 s after the last Status: within the 0.5 s timeout";
        }
        if (k == 1600) {
            EXPECT_EQ(fc.nodeBits(), node::node_bits::kEscFault);
        }
    }
    EXPECT_EQ(fc.mode(), node::FcMode::Armed);  // the ESC node is online: no fail-safe
    EXPECT_EQ(fc.escMonitor().faults(rig.clock.nowMicros()).silent, 0x0F);
    EXPECT_EQ(fc.escMonitor().esc(2).statusCount, 50u);
    EXPECT_FLOAT_EQ(fc.escMonitor().esc(2).voltage, 16.0f);
    const auto* r = fc.nodeMonitor().find(30);
    ASSERT_NE(r, nullptr);
    EXPECT_EQ(r->role, dc::NodeRole::Esc);
    rig.tool.drain(rig.clock.nowMicros());
    const auto logs = logTexts(rig.tool);
    ASSERT_FALSE(logs.empty());
    EXPECT_EQ(logs.back(), "ESC silent, mask 15");
    const auto s = rig.tool.all<dc::NodeStatus>(dc::NodeStatus::kDataTypeId, dc::TransferKind::Message);
    ASSERT_EQ(s.size(), 2u);
    EXPECT_EQ(s[1].health, dc::NodeStatus::kHealthWarning);
}

}  // namespace

// ---- sensors imu: ahrs.RawIMU and MagneticFieldStrength2 into the estimator -------------------------

namespace {

/// The DroneCAN FC with sensors imu; the test plays the IMU node (20) and a tool (127).
template <class T>
struct ImuRig {
    using C = control::FuzzySmc<T>;
    hal::host::SimClock clock;
    hal::host::VirtualCanNetwork net{&clock};
    hal::CanBus& fcPort = *net.attach();
    hal::CanBus& toolPort = *net.attach();
    node::FcConfig cfg;
    C ctl;
    Hooks hooks;
    node::DronecanFcNode<C> fc;
    Tool tool{toolPort};
    dc::NodeIo<4, 400> imuNode{toolPort, 20, {}};
    int k = 0;

    static node::FcConfig imuConfig(node::FcConfig c) {
        c.armAtStart = true;
        c.sensors = node::SensorSource::Imu;
        return c;
    }
    explicit ImuRig(node::FcConfig c = {})
        : cfg(imuConfig(c)), ctl(control::makeController<C>(cfg.controller)), fc(cfg, fcPort, clock, ctl, hooks) {}

    void sendRawImu(const std::array<float, 3>& gyro, const std::array<float, 3>& accel) {
        dc::AhrsRawIMU m{};
        m.timestamp.usec = clock.nowMicros();
        m.integration_interval = -1.0f;  // no integrals
        m.rate_gyro_latest = gyro;
        m.accelerometer_latest = accel;
        ASSERT_TRUE(imuNode.publish(m, 8, clock.nowMicros()));
    }
    /// At rest with attitude (phi, theta), dithered by one step (a repeat bit for bit is a stuck sensor).
    void sendRest(double phi, double theta, bool dither) {
        const double g = 9.80665;
        const float d = dither ? ((k % 2 == 0) ? 1e-3f : -1e-3f) : 0.0f;
        sendRawImu({d, -d, d}, {static_cast<float>(g * std::sin(theta)), static_cast<float>(-g * std::sin(phi) * std::cos(theta)),
                                static_cast<float>(-g * std::cos(phi) * std::cos(theta)) + 10.0f * d});
    }
    /// One period (1 ms): a RawIMU, poll, tick, the tool drains.
    void step(double phi = 0.0, double theta = 0.0, bool dither = true) {
        clock.set(static_cast<std::uint64_t>(k + 1) * 1000u);
        sendRest(phi, theta, dither);
        EXPECT_EQ(fc.poll(), 1u);
        fc.tick();
        tool.drain(clock.nowMicros());
        ++k;
    }
    std::vector<dc::ActuatorArrayCommand> arrays() const {
        return tool.all<dc::ActuatorArrayCommand>(dc::ActuatorArrayCommand::kDataTypeId, dc::TransferKind::Message);
    }
};

}  // namespace

TEST(DronecanFcNodeImu, RawImuDecodedIntoTheEstimator) {
    // Aligned at once and no gyro filter: the estimate's rates are the RawIMU's float16 gyro exactly.
    node::FcConfig c;
    c.estimator.align = false;
    c.estimator.gyroCutoffHz = 0.0;
    ImuRig<float> rig(c);
    rig.clock.set(1000);
    rig.sendRawImu({0.5f, -0.25f, 0.125f}, {0.0f, 0.0f, -9.80665f});
    EXPECT_EQ(rig.fc.poll(), 1u);
    // 47 bytes with the CRC: seven frames, one transfer.
    EXPECT_EQ(rig.fc.rxCounters().accepted, 7u);
    EXPECT_EQ(rig.fc.rxCounters().transfers, 1u);
    EXPECT_EQ(rig.fc.samples(), 1u);
    const auto& o = rig.fc.estimatedAttitude().estimate();
    EXPECT_EQ(o.rates(0), 0.5f);
    EXPECT_EQ(o.rates(1), -0.25f);
    EXPECT_EQ(o.rates(2), 0.125f);
    EXPECT_EQ(rig.fc.estimatedAttitude().estimator().counters().imuSamples, 1u);
    // The IMU node is the required AHRS: its NodeStatus and silence are watched.
    EXPECT_TRUE(rig.fc.nodeMonitor().find(20) != nullptr);
    // MagneticFieldStrength2 (one frame) goes to the estimator.
    dc::AhrsMagneticFieldStrength2 m{};
    m.magnetic_field_ga = {0.25f, 0.0f, 0.5f};
    ASSERT_TRUE(rig.imuNode.publish(m, 16, 1000));
    EXPECT_EQ(rig.fc.poll(), 0u);
    EXPECT_EQ(rig.fc.counters().magSamples, 1u);
    EXPECT_EQ(rig.fc.estimatedAttitude().estimator().counters().magSamples, 1u);
    // ahrs.Solution is not flown with sensors imu: ignored, counted, not decoded.
    dc::AhrsSolution s{};
    s.orientation_xyzw = {0.0f, 0.0f, 0.0f, 1.0f};
    ASSERT_TRUE(rig.imuNode.publish(s, 8, 1000));
    EXPECT_EQ(rig.fc.poll(), 0u);
    EXPECT_EQ(rig.fc.counters().sensorIgnored, 1u);
    EXPECT_EQ(rig.fc.counters().badSolutions + rig.fc.counters().decodeErrors, 0u);
}

TEST(DronecanFcNodeImu, RawImuIsIgnoredWithSensorsState) {
    Rig<float> rig;
    rig.clock.set(1000);
    dc::AhrsRawIMU m{};
    m.accelerometer_latest = {0.0f, 0.0f, -9.8f};
    ASSERT_TRUE(rig.ahrs.publish(m, 8, 1000));
    EXPECT_EQ(rig.fc.poll(), 0u);
    EXPECT_EQ(rig.fc.counters().sensorIgnored, 1u);
    EXPECT_EQ(rig.fc.samples(), 0u);
    EXPECT_FALSE(rig.fc.estimate().valid);
}

TEST(DronecanFcNodeImu, AlignsThenFliesTheTiltOfTheAccelerometer) {
    ImuRig<float> rig;
    // 100 samples of alignment (0.1 s at 1 kHz): zero moments, INITIALIZATION.
    for (int i = 0; i < 99; ++i) rig.step(0.3, -0.2);
    for (const auto& a : rig.arrays()) {
        for (std::size_t i = 0; i < 3; ++i) ASSERT_EQ(a.commands.items[i].command_value, 0.0f);
    }
    EXPECT_EQ(rig.fc.nodeStatus().mode, dc::NodeStatus::kModeInitialization);
    EXPECT_EQ(rig.fc.mode(), node::FcMode::Failsafe);
    rig.tool.clear();
    for (int i = 99; i < 150; ++i) rig.step(0.3, -0.2);
    EXPECT_EQ(rig.fc.mode(), node::FcMode::Armed);
    EXPECT_EQ(rig.fc.nodeStatus().mode, dc::NodeStatus::kModeOperational);
    const node::EstimateReport e = rig.fc.estimate();
    EXPECT_TRUE(e.valid && e.aligned);
    // float16 accelerometer (2^-7 m/s^2 at 9.8: 4e-4 rad of tilt) and the dither.
    EXPECT_NEAR(e.phi, 0.3, 3e-3);
    EXPECT_NEAR(e.theta, -0.2, 3e-3);
    EXPECT_NEAR(e.psi, 0.0, 3e-3);
    // The moments are the law's at that estimate (through float16).
    const auto a = rig.arrays();
    ASSERT_FALSE(a.empty());
    const auto& m = rig.fc.loop().lastCommand();
    for (std::size_t i = 0; i < 3; ++i) {
        EXPECT_NE(a.back().commands.items[i].command_value, 0.0f) << i;
        EXPECT_NEAR(a.back().commands.items[i].command_value, m(static_cast<Eigen::Index>(i)), 2e-3f) << i;
    }
    EXPECT_EQ(rig.fc.samples(), 150u);
}

TEST(DronecanFcNodeImu, AStuckGyroIsTheFailsafeHealthErrorAndALogMessage) {
    ImuRig<float> rig;
    for (int i = 0; i < 300; ++i) rig.step();
    ASSERT_EQ(rig.fc.mode(), node::FcMode::Armed);
    rig.tool.clear();
    // 1.1 s of a frozen sample: the estimator flags the gyro stuck after stuckTime (0.1 s).
    for (int i = 0; i < 1100; ++i) rig.step(0.0, 0.0, false);
    EXPECT_EQ(rig.fc.mode(), node::FcMode::Failsafe);
    EXPECT_NE(rig.fc.estimatedAttitude().faults() & estimation::kEstGyroStuck, 0);
    for (std::size_t i = 0; i < 3; ++i) EXPECT_EQ(rig.arrays().back().commands.items[i].command_value, 0.0f);
    const auto st = rig.tool.all<dc::NodeStatus>(dc::NodeStatus::kDataTypeId, dc::TransferKind::Message);
    ASSERT_FALSE(st.empty());
    EXPECT_EQ(st.back().health, dc::NodeStatus::kHealthError);
    EXPECT_NE(st.back().vendor_specific_status_code & node::kEstimatorFault, 0);
    const auto logs = rig.tool.all<dc::DebugLogMessage>(dc::DebugLogMessage::kDataTypeId, dc::TransferKind::Message);
    bool stuckLogged = false;
    for (const auto& l : logs) {
        if (dc::textView(l.text) == "estimator gyro stuck appeared: fail-safe") {
            stuckLogged = true;
            EXPECT_EQ(l.level.value, dc::DebugLogLevel::kError);
        }
    }
    EXPECT_TRUE(stuckLogged);
    EXPECT_GE(rig.fc.counters().estimatorFailsafeTicks, 99u + 999u);
    EXPECT_LE(rig.fc.counters().estimatorFailsafeTicks, 99u + 1002u);
}

TEST(DronecanFcNodeImu, AGetSetRetunesTheEstimatorKeepingItsEstimate) {
    ImuRig<float> rig;
    for (int i = 0; i < 200; ++i) rig.step(0.1, 0.05);
    const auto before = rig.fc.estimatedAttitude().estimate();
    dc::ParamGetSet::Request q{};
    q.value = dc::ParamValue::makeRealValue(0.5f);
    (void)dc::assignText(q.name, "fsmc.est.accel_weight");
    rig.tool.clear();
    ASSERT_TRUE(rig.tool.io.request<dc::ParamGetSet>(q, 10, 24, rig.clock.nowMicros()));
    rig.fc.poll();
    rig.tool.drain(rig.clock.nowMicros());
    const auto r = rig.tool.all<dc::ParamGetSet::Response>(dc::ParamGetSet::kDataTypeId, dc::TransferKind::Response);
    ASSERT_EQ(r.size(), 1u);
    EXPECT_EQ(r[0].value.real_value, 0.5f);
    EXPECT_EQ(r[0].default_value.real_value, 0.2f);
    EXPECT_EQ(rig.fc.counters().paramWrites, 1u);
    EXPECT_EQ(rig.fc.estimatedAttitude().estimator().config().accelWeight, 0.5);
    EXPECT_EQ(rig.fc.estimatedAttitude().estimate().euler, before.euler);  // not reset
    EXPECT_TRUE(rig.fc.estimatedAttitude().estimate().aligned);
    // A cut-off at or above 0.4/dt (400 Hz at 1 kHz) is refused by the host's validation.
    q.value = dc::ParamValue::makeRealValue(450.0f);
    (void)dc::assignText(q.name, "fsmc.est.gyro_cutoff");
    ASSERT_TRUE(rig.tool.io.request<dc::ParamGetSet>(q, 10, 24, rig.clock.nowMicros()));
    rig.fc.poll();
    EXPECT_EQ(rig.fc.counters().paramWritesRefused, 1u);
    EXPECT_EQ(rig.fc.config().estimator.gyroCutoffHz, 40.0);
}
