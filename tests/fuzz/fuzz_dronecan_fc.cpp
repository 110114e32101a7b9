// libFuzzer harness: the flight controller as a DroneCAN node
// (firmware/include/fsmc/node/dronecan_fc_node.hpp) on the in-process bus, driven by a sequence of
// steps: raw extended frames, whole transfers from a tool node, clock steps, polls and ticks.
//
// Input layout (at most kMaxSteps steps are read): an optional prefix "IM" (0x49 0x4D): the FC
// flies sensors imu (ahrs.RawIMU and MagneticFieldStrength2 into its estimator; alignment and the
// stuck check shortened to 10 samples so that kMaxTicks reach a flight and a stuck sensor); then byte 0 = options (bit 0: Q16 instead of float; bit 1: armed at start; bit 2: motors
// (esc.RawCommand through the mixer); bit 3: NodeStatus, SafetyState and ArmingStatus every tick;
// bit 4: the hooks' SAVE fails; bit 5: ArrayCommand UNITLESS; bit 6: node 20 a command source too;
// bit 7: the hooks' defaults differ from the start configuration),
// then steps of 14 bytes (a short last step is zero-padded), r0 bits 0-2 the kind:
//   0, 1  one frame from the tool's port: r0 bit 3 standard (11-bit) instead of extended (the FC's
//         filter drops it); r1 bit 7: the identifier from the table kRows (r1 & 0x0F: the node's own
//         messages and services to node 10, and a few it does not take), r2 source, r3 bits 0-4
//         priority, r3 bit 7 a service addressed to node r2 ^ 0x55 instead; else raw: r1..r4
//         big-endian, masked to 29 bits. r5 bits 0-3 DLC (above 8: 8), bit 4: a single-frame tail
//         (start, end, transfer ID r5 >> 5) in the last byte, bit 5 (without 4): a start-of-transfer
//         tail. r6..r13 data.
//   2     a whole transfer from the tool (node 127, or node 20 with r2 bit 0) through NodeIo, of the
//         type r1 % 11 (ahrs.Solution, ArmingStatus, AttitudeTarget, GetNodeInfo, RestartNode,
//         param.ExecuteOpcode, param.GetSet, GlobalTimeSync, NodeStatus, esc.Status,
//         dynamic_node_id.Allocation; with sensors imu type 0 is ahrs.RawIMU, or with r4 bit 1
//         ahrs.MagneticFieldStrength2), priority r3 & 0x1F; r4 bit 0 clear: the struct decoded
//         from the next r5 input bytes (consumed after the step; a payload the codec refuses sends
//         nothing), set: built from r6..r13 (Solution: Euler angles and rates; GetSet: a parameter
//         of the table by r6 (or none / an index / a bad name), a value of tag r7 % 5 from a table of
//         edge values or raw bits; the others: their fields).
//   3     advance the clock by ((r1 << 8) | r2) * 64 us (0 .. 4.2 s: transfer timeouts)
//   4     fc.poll()
//   5     1 + (r1 & 0x07) control periods: clock + dt, (r2 bit 0) an ahrs.Solution from r3..r8
//         (encoded once per step, each period's copy with the next transfer ID; sensors imu: an
//         ahrs.RawIMU from r3..r10, dithered per period unless r2 bit 2, and with r2 bit 1 a
//         MagneticFieldStrength2 from r11..r13), poll, tick (at most kMaxTicks ticks an input:
//         the rest are skipped)
//   6     poll and tick once (no clock step)
//   7     a service shortcut from the tool: RestartNode with the magic (r1 % 4 == 0), SAVE (1),
//         ERASE (2), RestartNode with a wrong magic (3)
// After every step the tool drains and checks what the FC sent.
// Checks (abort on failure): the FC's reassembler counted every frame its port handed over
// (rxCounters().total() == the port's rxFrames); every ArrayCommand decodes, has three finite
// FORCE values within the limits in force of the configuration flown (momentLimitsInForce; and 3.2767 N m) plus float16
// rounding (UNITLESS: within -1 .. 1, IDs servoIds); NodeStatus, esc.RawCommand, SafetyState,
// ArmingStatus (both 255 exactly while armed, else 0), LogMessage (source "fsmc.fc") and every
// response decode; the configuration flown always passes node::paramsInRange and the hooks'
// accept; a restart returns to what a start reads (the last SAVE the hooks stored, the hooks'
// defaults after ERASE); the loop's command is never NaN or Inf; with sensors imu the estimate is
// finite once aligned, and the loop has a sample only while the estimator holds no fail-safe fault.
//
// Speed: at most kMaxTicks control periods per input and the
// flight step's ahrs.Solution encoded once per step, so an input is well under a millisecond;
// time-driven behaviour (NodeStatus, transfer timeouts, the sensor timeout, LogMessage's rate
// limit) is reached by clock steps (kind 3), not by ticking through it.
#include "fsmc/control/controller_config.hpp"
#include "fsmc/dronecan/frame.hpp"
#include "fsmc/dronecan/node_io.hpp"
#include "fsmc/dronecan/types.hpp"
#include "fsmc/hal/host/sim_io.hpp"
#include "fsmc/hal/host/virtual_can_bus.hpp"
#include "fsmc/math/q16.hpp"
#include "fsmc/math/quaternion.hpp"
#include "fsmc/node/dronecan_fc_node.hpp"
#include "fsmc/node/fc_params.hpp"

#include <array>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <span>

namespace {

using namespace fsmc;
namespace dc = fsmc::dronecan;

[[noreturn]] void die(const char* what) {
    std::fprintf(stderr, "fuzz_dronecan_fc: %s\n", what);
    std::abort();
}

constexpr std::uint8_t kFcNode = 10;
constexpr std::uint8_t kToolNode = 127;
constexpr std::uint8_t kPeerNode = 20;

/// Identifier rows: a message (type ID) or a service (type ID, request) the FC is addressed with.
struct Row {
    bool service;
    std::uint16_t type;
    bool request;
};
constexpr std::array<Row, 16> kRows{{
    {false, dc::AhrsSolution::kDataTypeId, false},
    {false, dc::SafetyArmingStatus::kDataTypeId, false},
    {false, dc::AttitudeTarget::kDataTypeId, false},
    {true, dc::GetNodeInfo::kDataTypeId, true},
    {true, dc::RestartNode::kDataTypeId, true},
    {true, dc::ParamExecuteOpcode::kDataTypeId, true},
    {true, dc::ParamGetSet::kDataTypeId, true},
    {false, dc::GlobalTimeSync::kDataTypeId, false},
    {true, dc::ParamGetSet::kDataTypeId, true},
    {false, dc::EscStatus::kDataTypeId, false},
    {true, dc::RestartNode::kDataTypeId, true},
    // Types the FC does not take (or not in this direction).
    {false, dc::NodeStatus::kDataTypeId, false},
    {false, dc::ActuatorArrayCommand::kDataTypeId, false},
    {true, dc::ParamGetSet::kDataTypeId, false},
    {true, dc::GetNodeInfo::kDataTypeId, false},
    {false, 2, false},  // the anonymous range when the source is 0
}};

/// The hooks: the table's ranges and a host rule the table lacks (as tests/test_dronecan_fc_node.cpp).
class Hooks final : public node::ParamHooks {
public:
    static bool rule(const node::FcConfig& c) noexcept {
        return node::paramsInRange(c) && !(c.controller.lambda[1] > 40.0);
    }
    bool accept(const node::FcConfig& c) noexcept override { return rule(c); }
    bool save(const node::FcConfig& c) noexcept override {
        if (saveOk) start = c;
        return saveOk;
    }
    bool erase() noexcept override {
        start = defaultsCfg;
        return true;
    }
    node::FcConfig defaults(const node::FcConfig& /*built*/) const noexcept override { return defaultsCfg; }
    bool saveOk = true;
    node::FcConfig defaultsCfg{};  ///< a start without storage (ERASE's, GetSet's default_value)
    node::FcConfig start{};        ///< what the next start reads: the last SAVE, the defaults after ERASE
};

/// At most this many control periods (ticks) and steps per input (the rest is ignored): an input
/// stays well under a millisecond, so the fuzzer explores by many short inputs.
constexpr unsigned kMaxTicks = 32;
constexpr unsigned kMaxSteps = 96;


constexpr std::array<float, 20> kReals{0.0f,    -0.0f,   1.0f,      -1.0f,  0.5f,   4.5f,   40.0f,
                                       40.5f,   1000.0f, 1000.5f,   1e-30f, 1e30f,  3.2767f, 3.2768f,
                                       2.0f,    1.3962634f, std::numeric_limits<float>::max(),
                                       std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::infinity(),
                                       std::numeric_limits<float>::quiet_NaN()};
constexpr std::array<std::int64_t, 16> kIntegers{0, 1, -1, 2, 3, 5, 1000, 1001, 4294967295LL, 4294967296LL,
                                                 -4294967296LL, 9007199254740993LL,
                                                 std::numeric_limits<std::int64_t>::max(),
                                                 std::numeric_limits<std::int64_t>::min(), 2147483648LL, -2147483649LL};

std::uint32_t le32(const std::uint8_t* p) {
    return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
           (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

template <class T>
class Run {
public:
    using C = control::FuzzySmc<T>;

    Run(std::uint8_t opts, bool imu)
        : cfg_(configOf(opts, imu)), ctl_(control::makeController<C>(cfg_.controller)) {
        hooks_.saveOk = (opts & 0x10u) == 0;
        hooks_.start = cfg_;
        hooks_.defaultsCfg = cfg_;
        if ((opts & 0x80u) != 0) hooks_.defaultsCfg.controller.delta = 0.2;  // config.json's, say
        fc_.emplace(cfg_, *fcPort_, clock_, ctl_, hooks_);
        checked_ = fc_->config();
        if (!Hooks::rule(checked_)) die("the start configuration fails the hooks");
    }

    void step(const std::array<std::uint8_t, 14>& r, std::span<const std::uint8_t> tail, std::size_t& consumed) {
        consumed = 0;
        switch (r[0] & 0x07u) {
            case 0:
            case 1: rawFrame(r); break;
            case 2: consumed = transfer(r, tail); break;
            case 3: advance(((static_cast<std::uint64_t>(r[1]) << 8) | r[2]) * 64u); break;
            case 4: poll(); break;
            case 5: {
                const unsigned n = 1u + (r[1] & 0x07u);
                std::size_t frames = 0;
                if ((r[2] & 1u) != 0 && !imu()) frames = solutionFrames(r);
                for (unsigned k = 0; k < n && ticks_ < kMaxTicks; ++k) {
                    advance(periodUs_);
                    if (imu()) {
                        if ((r[2] & 1u) != 0) rawImu(r, (r[2] & 4u) != 0 ? 0u : k, peer_, 8);
                        if ((r[2] & 2u) != 0) mag(r, 11, peer_, 16);
                    }
                    for (std::size_t i = 0; i < frames; ++i) {
                        hal::CanFrame f = solution_[i];
                        f.data[f.dlc - 1] = static_cast<std::uint8_t>((f.data[f.dlc - 1] & ~0x1Fu) | (solutionTid_ & 0x1Fu));
                        (void)tool_.send(f);
                    }
                    if (frames > 0) ++solutionTid_;
                    poll();
                    tick();
                    drain();
                }
                break;
            }
            case 6:
                poll();
                if (ticks_ < kMaxTicks) tick();
                break;
            default: shortcut(r); break;
        }
        drain();
        checkState();
        checkEstimate();
        lastImuSamples_ = fc_->estimatedAttitude().imuSamples();
        lastTicks_ = ticks_;
    }

    void finish() {
        poll();
        tick();
        drain();
        checkState();
    }

private:
    [[nodiscard]] bool imu() const noexcept { return cfg_.sensors == node::SensorSource::Imu; }

    static node::FcConfig configOf(std::uint8_t opts, bool imu) {
        node::FcConfig c{};
        if (imu) {
            c.sensors = node::SensorSource::Imu;
            c.estimator.alignTime = c.estimator.stuckTime = 10 * c.controller.dt;
        }
        c.armAtStart = (opts & 0x02u) != 0;
        c.actuators = (opts & 0x04u) != 0 ? fsmc::node::Actuators::Motors : fsmc::node::Actuators::Moments;
        if ((opts & 0x08u) != 0) c.dronecan.nodeStatusHz = c.dronecan.armingStatusHz = 1.0 / c.controller.dt;
        if ((opts & 0x20u) != 0) c.dronecan.arrayMode = node::ArrayMode::Unitless;
        if ((opts & 0x40u) != 0) c.dronecan.commandSources = {kToolNode, kPeerNode, 0, 0};
        return c;
    }

    void advance(std::uint64_t us) {
        now_ += us;
        clock_.set(now_);
    }

    void poll() {
        (void)fc_->poll();
        if (fc_->counters().restarts != restarts_) {
            restarts_ = fc_->counters().restarts;
            if (!(fc_->config() == hooks_.start)) die("a restart did not return to what a start reads");
        }
        checkState();
    }

    void tick() {
        ++ticks_;
        fc_->tick();
        const auto& cmd = fc_->loop().lastCommand();
        for (int i = 0; i < 3; ++i) {
            if (!std::isfinite(static_cast<float>(cmd(i)))) die("the loop commanded a non-finite moment");
        }
    }

    void checkState() {
        if (fc_->rxCounters().total() != fcPort_->counters().rxFrames) {
            die("rxCounters().total() != frames the FC port received");
        }
        // Only a poll changes it: check each new one once. (A byte compare: operator== under the
        // fuzzer's comparison tracing was a tenth of the run; padding that differs only costs a
        // check more.)
        if (std::memcmp(&fc_->config(), &checked_, sizeof(node::FcConfig)) == 0) return;
        checked_ = fc_->config();
        if (!node::paramsInRange(checked_)) die("the node flies a configuration out of range");
        if (!Hooks::rule(checked_)) die("the node flies a configuration the hooks refuse");
    }

    void rawFrame(const std::array<std::uint8_t, 14>& r) {
        hal::CanFrame f{};
        f.extended = (r[0] & 0x08u) == 0;
        if ((r[1] & 0x80u) != 0) {
            const Row& row = kRows[r[1] & 0x0Fu];
            const auto src = static_cast<std::uint8_t>(r[2] & 0x7Fu);
            const auto prio = static_cast<std::uint8_t>(r[3] & 0x1Fu);
            if (row.service) {
                const auto dst = (r[3] & 0x80u) != 0 ? static_cast<std::uint8_t>((r[2] ^ 0x55u) & 0x7Fu) : kFcNode;
                f.id = dc::composeServiceId(prio, static_cast<std::uint8_t>(row.type), row.request, dst, src);
            } else {
                f.id = dc::composeMessageId(prio, row.type, src);
            }
        } else {
            f.id = ((static_cast<std::uint32_t>(r[1]) << 24) | (static_cast<std::uint32_t>(r[2]) << 16) |
                    (static_cast<std::uint32_t>(r[3]) << 8) | r[4]) & dc::kMaxExtendedId;
        }
        if (!f.extended) f.id &= 0x7FFu;
        f.dlc = static_cast<std::uint8_t>(r[5] & 0x0Fu);
        if (f.dlc > 8) f.dlc = 8;
        for (std::size_t i = 0; i < 8; ++i) f.data[i] = r[6 + i];
        if (f.dlc > 0 && (r[5] & 0x30u) != 0) {
            dc::Tail t{};
            t.start = true;
            t.end = (r[5] & 0x10u) != 0;
            t.transferId = static_cast<std::uint8_t>(r[5] >> 5);
            f.data[f.dlc - 1] = dc::composeTail(t);
        }
        (void)tool_.send(f);  // a full FC queue drops it (and counts it there)
    }

    template <class V>
    static bool decodeFrom(std::span<const std::uint8_t> bytes, V& v) {
        return dc::decode(bytes, v) == dc::Error::None;
    }

    /// A whole transfer through NodeIo; returns the input bytes it consumed.
    std::size_t transfer(const std::array<std::uint8_t, 14>& r, std::span<const std::uint8_t> tail) {
        dc::NodeIo<4, 400>& io = (r[2] & 1u) != 0 ? peer_ : toolIo_;
        const auto prio = static_cast<std::uint8_t>(r[3] & 0x1Fu);
        const bool built = (r[4] & 1u) != 0;
        const std::size_t n = built ? 0 : (r[5] < tail.size() ? r[5] : tail.size());
        const std::span<const std::uint8_t> bytes = tail.first(n);
        const std::uint64_t t = now_;
        switch (r[1] % 11u) {
            case 0: {
                if (imu()) {
                    const bool isMag = (r[4] & 2u) != 0;
                    if (built) {
                        if (isMag) {
                            mag(r, 6, io, prio);
                        } else {
                            rawImu(r, 0, io, prio);
                        }
                    } else if (dc::AhrsMagneticFieldStrength2 m{}; isMag && decodeFrom(bytes, m)) {
                        (void)io.publish(m, prio, t);
                    } else if (dc::AhrsRawIMU m2{}; !isMag && decodeFrom(bytes, m2)) {
                        (void)io.publish(m2, prio, t);
                    }
                } else if (built) {
                    solution(r, 0, &io, prio);
                } else if (dc::AhrsSolution s{}; decodeFrom(bytes, s)) {
                    (void)io.publish(s, prio, t);
                }
                break;
            }
            case 1: {
                dc::SafetyArmingStatus a{};
                if (built) a.status = (r[6] & 1u) != 0 ? dc::SafetyArmingStatus::kStatusFullyArmed : r[7];
                if (built || decodeFrom(bytes, a)) (void)io.publish(a, prio, t);
                break;
            }
            case 2: {
                dc::AttitudeTarget a{};
                if (built) {
                    a.roll = static_cast<float>(static_cast<std::int8_t>(r[6])) * (3.1415927f / 128.0f);
                    a.pitch = static_cast<float>(static_cast<std::int8_t>(r[7])) * (1.5707964f / 100.0f);
                    a.yaw = (r[8] & 0x80u) != 0 ? kReals[r[8] % kReals.size()]
                                                : static_cast<float>(static_cast<std::int8_t>(r[9])) * 0.05f;
                }
                if (built || decodeFrom(bytes, a)) (void)io.publish(a, prio, t);
                break;
            }
            case 3: {
                dc::GetNodeInfo::Request q{};
                if (built || decodeFrom(bytes, q)) (void)io.template request<dc::GetNodeInfo>(q, kFcNode, prio, t);
                break;
            }
            case 4: {
                dc::RestartNode::Request q{};
                if (built) q.magic_number = (r[6] & 1u) != 0 ? dc::RestartNode::Request::kMagicNumber : le32(&r[7]);
                if (built || decodeFrom(bytes, q)) (void)io.template request<dc::RestartNode>(q, kFcNode, prio, t);
                break;
            }
            case 5: {
                dc::ParamExecuteOpcode::Request q{};
                if (built) {
                    q.opcode = static_cast<std::uint8_t>(r[6] % 3u);
                    q.argument = static_cast<std::int8_t>(r[7]);
                }
                if (built || decodeFrom(bytes, q)) {
                    (void)io.template request<dc::ParamExecuteOpcode>(q, kFcNode, prio, t);
                }
                break;
            }
            case 6: {
                dc::ParamGetSet::Request q{};
                if (built) q = getSetOf(r);
                if (built || decodeFrom(bytes, q)) (void)io.template request<dc::ParamGetSet>(q, kFcNode, prio, t);
                break;
            }
            case 7: {  // a time master: the previous transmission's time, or 0
                dc::GlobalTimeSync m{};
                if (built) m.previous_transmission_timestamp_usec = (r[6] & 1u) != 0 ? 0u : (std::uint64_t{le32(&r[7])} << 8) | r[11];
                if (built || decodeFrom(bytes, m)) (void)io.publish(m, prio, t);
                break;
            }
            case 8: {  // another node's NodeStatus
                dc::NodeStatus m{};
                if (built) {
                    m.uptime_sec = le32(&r[6]);
                    m.health = static_cast<std::uint8_t>(r[10] & 3u);
                    m.mode = static_cast<std::uint8_t>((r[10] >> 2) & 7u);
                    m.vendor_specific_status_code = static_cast<std::uint16_t>(r[11] | (r[12] << 8));
                }
                if (built || decodeFrom(bytes, m)) (void)io.publish(m, prio, t);
                break;
            }
            case 9: {  // an ESC's telemetry
                dc::EscStatus m{};
                if (built) {
                    m.error_count = le32(&r[6]);
                    m.rpm = static_cast<std::int32_t>(static_cast<std::int16_t>(r[10] | (r[11] << 8)));
                    m.esc_index = static_cast<std::uint8_t>(r[12] & 0x1Fu);
                    m.voltage = kReals[r[13] % kReals.size()];
                }
                if (built || decodeFrom(bytes, m)) (void)io.publish(m, prio, t);
                break;
            }
            default: {  // dynamic node ID allocation (from a node with an ID: the allocator's answer)
                dc::DynamicNodeIdAllocation m{};
                if (built) {
                    m.node_id = static_cast<std::uint8_t>(r[6] & 0x7Fu);
                    m.first_part_of_unique_id = (r[7] & 1u) != 0;
                    for (std::size_t i = 0; i < (r[7] >> 4) && i < 6; ++i) (void)m.unique_id.push_back(r[8 + i]);
                }
                if (built || decodeFrom(bytes, m)) (void)io.publish(m, prio, t);
                break;
            }
        }
        return n;
    }

    /// A GetSet request from r6..r13: which parameter, which value.
    static dc::ParamGetSet::Request getSetOf(const std::array<std::uint8_t, 14>& r) {
        dc::ParamGetSet::Request q{};
        const std::size_t which = r[6] % (node::kParams.size() + 3);
        if (which < node::kParams.size()) {
            (void)dc::assignText(q.name, node::kParams[which].name);
        } else if (which == node::kParams.size()) {
            // By index: one the node serves or one of the two past them.
            constexpr std::size_t kIndices = node::DronecanFcNode<C>::kServed.size() + 2;
            q.index = static_cast<std::uint16_t>(static_cast<std::size_t>((r[13] | (r[12] << 8)) & 0x1FFFu) % kIndices);
        } else if (which == node::kParams.size() + 1) {
            q.index = static_cast<std::uint16_t>((r[13] | (r[12] << 8)) & 0x1FFFu);
        } else {
            (void)dc::assignText(q.name, "fsmc.lambda");  // a prefix of real names: unknown
        }
        switch (r[7] % 5u) {
            case 0: q.value = dc::ParamValue::makeEmpty(); break;
            case 1:
                q.value = dc::ParamValue::makeIntegerValue((r[8] & 0x80u) != 0
                                                      ? kIntegers[r[8] % kIntegers.size()]
                                                      : static_cast<std::int64_t>(static_cast<std::int32_t>(le32(&r[9]))));
                break;
            case 2: {
                float v = 0.0f;
                if ((r[8] & 0x80u) != 0) {
                    v = kReals[r[8] % kReals.size()];
                } else if ((r[8] & 0x40u) != 0) {
                    v = std::bit_cast<float>(le32(&r[9]));
                } else {
                    // Near the parameter's default: the default times (r9 - 64) / 32.
                    const double d = which < node::kParams.size() ? node::kParams[which].get(node::FcConfig{}) : 1.0;
                    v = static_cast<float>(d * (static_cast<double>(r[9]) - 64.0) / 32.0);
                }
                q.value = dc::ParamValue::makeRealValue(v);
                break;
            }
            case 3: q.value = dc::ParamValue::makeBooleanValue((r[8] & 1u) != 0); break;
            default: q.value = dc::ParamValue::makeStringValue("0.5"); break;
        }
        return q;
    }

    /// An ahrs.Solution from r3..r8 (Euler angles, rates), drifting with k.
    void solution(const std::array<std::uint8_t, 14>& r, unsigned k, dc::NodeIo<4, 400>* io = nullptr,
                  std::uint8_t prio = 8) {
        const auto s8 = [&](std::size_t i) { return static_cast<float>(static_cast<std::int8_t>(r[i])); };
        const float drift = static_cast<float>(k) * s8(9) * 1e-3f;
        math::EulerAngles<float> e{s8(3) * (3.1415927f / 128.0f) + drift, s8(4) * (1.5f / 128.0f),
                                   s8(5) * (3.1415927f / 128.0f) - drift};
        const auto q = math::quaternionFromEuler<float>(e);
        dc::AhrsSolution s{};
        s.timestamp.usec = now_;
        s.orientation_xyzw = {q.x, q.y, q.z, q.w};
        if ((r[10] & 0x80u) != 0) s.orientation_xyzw[r[10] & 3u] = kReals[r[11] % kReals.size()];  // a bad one
        s.angular_velocity = {s8(6) * 0.05f, s8(7) * 0.05f, s8(8) * 0.05f + drift};
        (void)(io != nullptr ? io : &peer_)->publish(s, prio, now_);
    }

    /// An ahrs.RawIMU from r3..r10: the rest specific force of the Euler angles r3, r4 (|a| = g),
    /// the gyro r6..r8 * 0.05 rad/s dithered by k (a repeat bit for bit is a stuck gyro), r9 bit 7 a
    /// bad value (kReals by r10) in one of the six.
    void rawImu(const std::array<std::uint8_t, 14>& r, unsigned k, dc::NodeIo<4, 400>& io, std::uint8_t prio) {
        const auto s8 = [&](std::size_t i) { return static_cast<float>(static_cast<std::int8_t>(r[i])); };
        const float phi = s8(3) * (3.1415927f / 128.0f), theta = s8(4) * (1.5f / 128.0f);
        const float dither = (k % 2u == 0) ? 1e-3f : -1e-3f;
        dc::AhrsRawIMU m{};
        m.timestamp.usec = now_;
        m.integration_interval = -1.0f;
        m.rate_gyro_latest = {s8(6) * 0.05f + dither, s8(7) * 0.05f, s8(8) * 0.05f};
        const float g = 9.80665f;
        m.accelerometer_latest = {g * std::sin(theta), -g * std::sin(phi) * std::cos(theta),
                                  -g * std::cos(phi) * std::cos(theta) + 10.0f * dither};
        if ((r[9] & 0x80u) != 0) {
            const float bad = kReals[r[10] % kReals.size()];
            const unsigned at = r[9] % 6u;
            (at < 3 ? m.rate_gyro_latest[at] : m.accelerometer_latest[at - 3]) = bad;
        }
        (void)io.publish(m, prio, now_);
    }

    /// An ahrs.MagneticFieldStrength2 from r[at..at+2] (each * 0.01 gauss).
    void mag(const std::array<std::uint8_t, 14>& r, std::size_t at, dc::NodeIo<4, 400>& io, std::uint8_t prio) {
        dc::AhrsMagneticFieldStrength2 m{};
        for (std::size_t i = 0; i < 3; ++i) {
            m.magnetic_field_ga[i] = static_cast<float>(static_cast<std::int8_t>(r[at + i])) * 0.01f;
        }
        (void)io.publish(m, prio, now_);
    }

    /// The estimate is finite once aligned; the loop flew a sample only without a fail-safe fault.
    void checkEstimate() const {
        if (!imu()) {
            if (fc_->estimate().valid) die("an estimate with sensors state");
            return;
        }
        const node::EstimateReport e = fc_->estimate();
        if (e.aligned && !(std::isfinite(e.phi) && std::isfinite(e.theta) && std::isfinite(e.psi) &&
                           std::isfinite(e.bp) && std::isfinite(e.bq) && std::isfinite(e.br))) {
            die("a non-finite estimate");
        }
        // Only for a step that ticked: lastTickHadSample() is an earlier step's otherwise, and a
        // fault raised since (a NaN magnetometer sample, a retune) is then no contradiction.
        if (fc_->loop().lastTickHadSample() && ticks_ != lastTicks_ &&
            (fc_->estimatedAttitude().faults() & estimation::kEstFailsafeFaults) != 0 &&
            fc_->estimatedAttitude().imuSamples() == lastImuSamples_) {
            die("the loop flew an estimate in a fail-safe fault");
        }
    }

    /// solution()'s ahrs.Solution from node 20 framed once into solution_; returns its frame count.
    std::size_t solutionFrames(const std::array<std::uint8_t, 14>& r) {
        const auto s8 = [&](std::size_t i) { return static_cast<float>(static_cast<std::int8_t>(r[i])); };
        const auto q = math::quaternionFromEuler<float>(
            math::EulerAngles<float>{s8(3) * (3.1415927f / 128.0f), s8(4) * (1.5f / 128.0f), s8(5) * (3.1415927f / 128.0f)});
        dc::AhrsSolution s{};
        s.timestamp.usec = now_;
        s.orientation_xyzw = {q.x, q.y, q.z, q.w};
        if ((r[10] & 0x80u) != 0) s.orientation_xyzw[r[10] & 3u] = kReals[r[11] % kReals.size()];  // a bad one
        s.angular_velocity = {s8(6) * 0.05f, s8(7) * 0.05f, s8(8) * 0.05f};
        dc::Payload<dc::AhrsSolution> p;
        if (!dc::encode(s, p).ok()) return 0;
        dc::TxTransfer t{};
        t.dataTypeId = dc::AhrsSolution::kDataTypeId;
        t.signature = dc::AhrsSolution::kSignature;
        t.priority = 8;
        t.source = kPeerNode;
        t.payload = p.view();
        const auto res = dc::encodeTransfer(t, solution_);
        return res.ok() ? res.frames : 0;
    }

    void shortcut(const std::array<std::uint8_t, 14>& r) {
        switch (r[1] % 4u) {
            case 0:
            case 3: {
                dc::RestartNode::Request q{};
                q.magic_number = r[1] % 4u == 0 ? dc::RestartNode::Request::kMagicNumber : dc::RestartNode::Request::kMagicNumber ^ 1u;
                (void)toolIo_.template request<dc::RestartNode>(q, kFcNode, 24, now_);
                break;
            }
            default: {
                dc::ParamExecuteOpcode::Request q{};
                q.opcode = r[1] % 4u == 1 ? dc::ParamExecuteOpcode::Request::kOpcodeSave : dc::ParamExecuteOpcode::Request::kOpcodeErase;
                (void)toolIo_.template request<dc::ParamExecuteOpcode>(q, kFcNode, 24, now_);
                break;
            }
        }
    }

    template <class V>
    static V mustDecode(const dc::RxTransfer& t, const char* what) {
        V v{};
        if (dc::decode(t.payload, v) != dc::Error::None) die(what);
        return v;
    }

    /// What the FC sent since the last drain: each transfer decodes; the commands are sane.
    void drain() {
        (void)toolIo_.poll(now_, [&](const dc::RxTransfer& t) noexcept {
            if (t.source != kFcNode) die("a transfer from another node than the FC");
            if (dc::isMessage<dc::NodeStatus>(t)) {
                const auto s = mustDecode<dc::NodeStatus>(t, "NodeStatus does not decode");
                if (s.health > 3 || s.mode > 7) die("NodeStatus out of its fields");
            } else if (dc::isMessage<dc::ActuatorArrayCommand>(t)) {
                checkArray(mustDecode<dc::ActuatorArrayCommand>(t, "ArrayCommand does not decode"));
            } else if (dc::isMessage<dc::EscRawCommand>(t)) {
                const auto e = mustDecode<dc::EscRawCommand>(t, "esc.RawCommand does not decode");
                if (!fsmc::node::drivesMotors(fc_->config())) die("esc.RawCommand without motors");
                if (e.cmd.size != control::kMotorCount) die("esc.RawCommand: not one value per motor");
            } else if (dc::isMessage<dc::IndicationSafetyState>(t)) {
                const auto m = mustDecode<dc::IndicationSafetyState>(t, "SafetyState does not decode");
                const bool armed = fc_->mode() == node::FcMode::Armed || fc_->mode() == node::FcMode::Failsafe;
                if (m.status != (armed ? 255 : 0)) die("SafetyState is not SAFETY_OFF exactly while armed");
            } else if (dc::isMessage<dc::SafetyArmingStatus>(t)) {
                const auto m = mustDecode<dc::SafetyArmingStatus>(t, "ArmingStatus does not decode");
                const bool armed = fc_->mode() == node::FcMode::Armed || fc_->mode() == node::FcMode::Failsafe;
                if (m.status != (armed ? 255 : 0)) die("ArmingStatus is not FULLY_ARMED exactly while armed");
            } else if (dc::isMessage<dc::DebugLogMessage>(t)) {
                const auto m = mustDecode<dc::DebugLogMessage>(t, "LogMessage does not decode");
                if (dc::textView(m.source) != "fsmc.fc" || m.text.empty() || m.level.value > 3) die("LogMessage malformed");
            } else if (dc::isResponse<dc::GetNodeInfo>(t)) {
                (void)mustDecode<dc::GetNodeInfo::Response>(t, "GetNodeInfo response does not decode");
            } else if (dc::isResponse<dc::ParamGetSet>(t)) {
                const auto g = mustDecode<dc::ParamGetSet::Response>(t, "GetSet response does not decode");
                if (g.value.tag == dc::ParamValue::Tag::RealValue && !std::isfinite(g.value.real_value)) {
                    die("GetSet response with a non-finite value");
                }
                if (!g.name.empty() && !node::findParam(dc::textView(g.name))) die("GetSet response names no parameter");
            } else if (dc::isResponse<dc::ParamExecuteOpcode>(t)) {
                (void)mustDecode<dc::ParamExecuteOpcode::Response>(t, "ExecuteOpcode response does not decode");
            } else if (dc::isResponse<dc::RestartNode>(t)) {
                (void)mustDecode<dc::RestartNode::Response>(t, "RestartNode response does not decode");
            } else {
                die("the tool delivered a type it does not take");
            }
        });
    }

    void checkArray(const dc::ActuatorArrayCommand& a) const {
        if (a.commands.size != 3) die("ArrayCommand: not three commands");
        for (std::size_t i = 0; i < 3; ++i) {
            const auto& c = a.commands.items[i];
            const float v = c.command_value;
            if (!std::isfinite(v)) die("ArrayCommand: non-finite value");
            if (fc_->config().dronecan.arrayMode == node::ArrayMode::Unitless) {
                if (c.command_type != dc::ActuatorCommand::kCommandTypeUnitless) die("ArrayCommand: not UNITLESS");
                if (c.actuator_id != fc_->config().dronecan.servoIds[i]) die("ArrayCommand: wrong servo ID");
                if (std::fabs(v) > 1.0f) die("ArrayCommand: UNITLESS beyond -1 .. 1");
                continue;
            }
            if (c.command_type != dc::ActuatorCommand::kCommandTypeForce) die("ArrayCommand: not FORCE");
            if (c.actuator_id != fc_->config().dronecan.actuatorIds[i]) die("ArrayCommand: wrong actuator ID");
            // float16 rounds to 11 significant bits (half an ulp: 2^-11 relative), its subnormals to
            // 2^-25; Q16 adds half of 2^-16 to the limit.
            const double lim = std::fmin(node::momentLimitsInForce(fc_->config())[i], can::kMomentFrameHi<double>);
            const double slack = lim * 0x1p-11 + 0x1p-17 + 0x1p-24;
            if (std::fabs(static_cast<double>(v)) > lim + slack) die("ArrayCommand: beyond the moment limit");
            if (std::fabs(v) > 3.2767f * (1.0f + 0x1p-11f)) die("ArrayCommand: beyond 3.2767 N m");
        }
    }

    node::FcConfig cfg_;
    hal::host::SimClock clock_;
    hal::host::VirtualCanNetwork net_{&clock_};
    hal::host::VirtualCanPort* fcPort_ = net_.attach();
    hal::host::VirtualCanPort* toolPort_ = net_.attach();
    hal::CanBus& tool_ = *toolPort_;
    C ctl_;
    Hooks hooks_;
    std::optional<node::DronecanFcNode<C>> fc_;
    dc::NodeIo<4, 400> toolIo_{*toolPort_, kToolNode, node::kFcNodeSentTypes};
    dc::NodeIo<4, 400> peer_{*toolPort_, kPeerNode, {}};  // sends only
    node::FcConfig checked_{};  ///< the last configuration checked
    std::uint64_t restarts_ = 0;
    std::uint64_t now_ = 0;
    unsigned ticks_ = 0;
    std::array<hal::CanFrame, 8> solution_{};  ///< the flight step's ahrs.Solution, framed
    std::uint8_t solutionTid_ = 0;
    std::uint64_t lastImuSamples_ = 0;  ///< IMU samples at the end of the last step
    unsigned lastTicks_ = 0;             ///< ticks at the end of the last step
    std::uint64_t periodUs_ = static_cast<std::uint64_t>(std::llround(cfg_.controller.dt * 1e6));
};

template <class T>
void fuzz(std::uint8_t opts, bool imu, const std::uint8_t* data, std::size_t size) {
    Run<T> run{opts, imu};
    constexpr std::size_t kStep = 14;
    std::size_t at = 0;
    for (unsigned steps = 0; at < size && steps < kMaxSteps; ++steps) {
        std::array<std::uint8_t, kStep> r{};
        for (std::size_t i = 0; i < kStep && at + i < size; ++i) r[i] = data[at + i];
        at = at + kStep < size ? at + kStep : size;
        std::size_t consumed = 0;
        run.step(r, std::span<const std::uint8_t>(data + at, size - at), consumed);
        at += consumed;
    }
    run.finish();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const bool imu = size >= 2 && data[0] == 'I' && data[1] == 'M';
    if (imu) {
        data += 2;
        size -= 2;
    }
    if (size == 0) return 0;
    const std::uint8_t opts = data[0];
    if ((opts & 1u) != 0) {
        fuzz<Q16>(opts, imu, data + 1, size - 1);
    } else {
        fuzz<float>(opts, imu, data + 1, size - 1);
    }
    return 0;
}
