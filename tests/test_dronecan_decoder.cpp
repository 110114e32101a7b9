// fsmc::sim DroneCAN decoder (sim_host/formats/include/fsmc/sim/dronecan_decoder.hpp): the frames
// of the independent vectors (docs/dronecan.md, "Test vectors": an independent implementation's
// frames), reassembled by a promiscuous Reassembler over dronecanLogTable(), decode to
// the stated values, field by field.
#include "fsmc/sim/dronecan_decoder.hpp"

#include "fsmc/dronecan/node_io.hpp"
#include "fsmc/dronecan/rx.hpp"
#include "fsmc/dronecan/transport.hpp"
#include "fsmc/dronecan/types.hpp"
#include "fsmc/sim/log_decoders.hpp"
#include "support/read_back.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

namespace {

using namespace fsmc::dronecan;
using fsmc::hal::CanFrame;
using fsmc::sim::decodeDronecanTransfer;
using fsmc::sim::DronecanDecoded;

CanFrame cansend(std::string_view line) {
    const auto hash = line.find('#');
    CanFrame f{};
    f.extended = hash == 8;
    f.id = static_cast<std::uint32_t>(std::stoul(std::string(line.substr(0, hash)), nullptr, 16));
    const std::string d(line.substr(hash + 1));
    f.dlc = static_cast<std::uint8_t>(d.size() / 2);
    for (std::size_t i = 0; i < f.dlc; ++i) f.data[i] = static_cast<std::uint8_t>(std::stoul(d.substr(2 * i, 2), nullptr, 16));
    return f;
}

struct Got {
    RxTransfer transfer;
    DronecanDecoded decoded;
    std::map<std::string, std::string> field;
};

/// Feed the frames to a fresh promiscuous reassembler: exactly one transfer, decoded.
Got receive(const std::vector<const char*>& frames) {
    auto rx = Reassembler<8, 400>::promiscuous();
    const auto table = fsmc::sim::dronecanLogTable();
    Got g{};
    int done = 0;
    for (const char* s : frames) {
        const RxResult r = rx.feed(cansend(s), 1000, table);
        EXPECT_TRUE(r.accepted()) << s << " status " << static_cast<int>(r.status);
        if (r.complete()) {
            ++done;
            g.transfer = r.transfer;
            const auto d = decodeDronecanTransfer(r.transfer.dataTypeId, r.transfer.kind, r.transfer.payload);
            EXPECT_TRUE(d.has_value());
            if (d) g.decoded = *d;
        }
    }
    EXPECT_EQ(done, 1);
    EXPECT_EQ(g.decoded.error, "");
    for (const auto& f : g.decoded.fields) g.field[f.name] = f.value;
    return g;
}

double num(const Got& g, const std::string& name) {
    const auto it = g.field.find(name);
    EXPECT_NE(it, g.field.end()) << name;
    return it == g.field.end() ? NAN : std::stod(it->second);
}

// float16 carries 11 significant bits: a relative error up to 2^-11.
void expectHalf(const Got& g, const std::string& name, double want) {
    EXPECT_NEAR(num(g, name), want, std::max(1e-6, std::fabs(want) * 1e-3)) << name;
}

TEST(DronecanDecoder, NodeStatus) {
    const Got g = receive({"0801550A#0C000000003412C3"});
    EXPECT_EQ(g.decoded.typeName, "uavcan.protocol.NodeStatus");
    EXPECT_EQ(g.transfer.source, 10u);
    EXPECT_EQ(g.field.at("uptime_sec"), "12");
    EXPECT_EQ(g.field.at("health"), "0");
    EXPECT_EQ(g.field.at("mode"), "0");
    EXPECT_EQ(g.field.at("sub_mode"), "0");
    EXPECT_EQ(g.field.at("vendor_specific_status_code"), "4660");  // 0x1234
    const Got h = receive({"1001550A#70110100550000DF"});
    EXPECT_EQ(h.field.at("uptime_sec"), "70000");
    EXPECT_EQ(h.field.at("health"), "1");  // WARNING
    EXPECT_EQ(h.field.at("mode"), "2");    // MAINTENANCE
    EXPECT_EQ(h.field.at("sub_mode"), "5");
    EXPECT_EQ(h.field.at("vendor_specific_status_code"), "0");
    EXPECT_EQ(h.transfer.transferId, 31u);
}

TEST(DronecanDecoder, ArrayCommand) {
    const Got g = receive({"0803F20A#D3C60002742A0185", "0803F20A#02512F02027EB065"});
    EXPECT_EQ(g.decoded.typeName, "uavcan.equipment.actuator.ArrayCommand");
    EXPECT_EQ(g.decoded.fields.size(), 9u);
    const double values[] = {0.0504, 0.1143, -0.1404};
    for (int k = 0; k < 3; ++k) {
        const std::string p = "commands[" + std::to_string(k) + "].";
        EXPECT_EQ(g.field.at(p + "actuator_id"), std::to_string(k));
        EXPECT_EQ(g.field.at(p + "command_type"), "2");  // FORCE
        expectHalf(g, p + "command_value", values[k]);
    }
}

TEST(DronecanDecoder, RawCommand) {
    const Got g = receive({"0804060A#E80F407D4FBFDFC7"});
    EXPECT_EQ(g.decoded.typeName, "uavcan.equipment.esc.RawCommand");
    ASSERT_EQ(g.decoded.fields.size(), 4u);
    EXPECT_EQ(g.field.at("cmd0"), "1000");
    EXPECT_EQ(g.field.at("cmd1"), "2000");
    EXPECT_EQ(g.field.at("cmd2"), "-300");
    EXPECT_EQ(g.field.at("cmd3"), "8191");
}

TEST(DronecanDecoder, AhrsSolution) {
    const Got g = receive({"0803E814#4A74E80300000081", "0803E814#0000662E6632CD21", "0803E814#346A3B0000380001",
                           "0803E814#B4003C0000000021", "0803E814#00E8C841"});
    EXPECT_EQ(g.decoded.typeName, "uavcan.equipment.ahrs.Solution");
    EXPECT_EQ(g.transfer.source, 20u);
    EXPECT_EQ(g.decoded.fields.size(), 11u);  // no covariances
    EXPECT_EQ(g.field.at("timestamp_usec"), "1000");
    expectHalf(g, "orientation.x", 0.1);
    expectHalf(g, "orientation.y", 0.2);
    expectHalf(g, "orientation.z", 0.3);
    expectHalf(g, "orientation.w", 0.927);
    expectHalf(g, "angular_velocity.x", 0.5);
    expectHalf(g, "angular_velocity.y", -0.25);
    expectHalf(g, "angular_velocity.z", 1.0);
    expectHalf(g, "linear_acceleration.x", 0.0);
    expectHalf(g, "linear_acceleration.y", 0.0);
    expectHalf(g, "linear_acceleration.z", -9.81);
}

TEST(DronecanDecoder, ArmingStatus) {
    const Got g = receive({"10044C1E#FFC0"});
    EXPECT_EQ(g.decoded.typeName, "uavcan.equipment.safety.ArmingStatus");
    EXPECT_EQ(g.field.at("status"), "255");  // FULLY_ARMED
}

TEST(DronecanDecoder, GetSetRequestBetweenOtherNodes) {
    const Got g = receive({"180B8AFF#F79600020000A082", "180B8AFF#4066736D632E6C22", "180B8AFF#616D6264615F7842"});
    EXPECT_EQ(g.decoded.typeName, "uavcan.protocol.param.GetSet");
    EXPECT_EQ(g.transfer.kind, TransferKind::Request);
    EXPECT_EQ(g.transfer.source, 127u);
    EXPECT_EQ(g.transfer.destination, 10u);
    EXPECT_EQ(g.field.at("index"), "0");
    EXPECT_EQ(g.field.at("name"), "fsmc.lambda_x");
    EXPECT_EQ(g.field.at("value_type"), "real");
    EXPECT_EQ(g.field.at("value"), "5");
}

TEST(DronecanDecoder, GetNodeInfoRequestIsEmpty) {
    const Got g = receive({"18018AFF#C9"});
    EXPECT_EQ(g.decoded.typeName, "uavcan.protocol.GetNodeInfo");
    EXPECT_TRUE(g.decoded.fields.empty());
}

TEST(DronecanDecoder, EncodedResponsesAndVendorTypesRoundTrip) {
    // GetNodeInfo response, GetSet response and fsmc.AttitudeTarget: encode, then decode by name.
    GetNodeInfo::Response info{};
    info.status.uptime_sec = 42;
    info.software_version.major = 1;
    info.software_version.minor = 2;
    info.software_version.optional_field_flags = SoftwareVersion::kOptionalFieldFlagVcsCommit;
    info.software_version.vcs_commit = 0x42f32e5u;
    assignText(info.name, "org.fsmc.fc");
    Payload<GetNodeInfo::Response> p1;
    ASSERT_EQ(encode(info, p1).error, Error::None);
    auto d = decodeDronecanTransfer(GetNodeInfo::kDataTypeId, TransferKind::Response, p1.view());
    ASSERT_TRUE(d && d->error.empty());
    std::map<std::string, std::string> f;
    for (const auto& x : d->fields) f[x.name] = x.value;
    EXPECT_EQ(f["name"], "org.fsmc.fc");
    EXPECT_EQ(f["software_version"], "1.2");
    EXPECT_EQ(f["vcs_commit"], "042f32e5");
    EXPECT_EQ(f["status.uptime_sec"], "42");

    ParamGetSet::Response gs{};
    gs.value = ParamValue::makeRealValue(6.0f);
    gs.default_value = ParamValue::makeRealValue(5.0f);
    assignText(gs.name, "fsmc.lambda_x");
    Payload<ParamGetSet::Response> p2;
    ASSERT_EQ(encode(gs, p2).error, Error::None);
    d = decodeDronecanTransfer(ParamGetSet::kDataTypeId, TransferKind::Response, p2.view());
    ASSERT_TRUE(d && d->error.empty());
    f.clear();
    for (const auto& x : d->fields) f[x.name] = x.value;
    EXPECT_EQ(f["name"], "fsmc.lambda_x");
    EXPECT_EQ(f["value"], "6");
    EXPECT_EQ(f["default_value"], "5");

    AttitudeTarget t{0.1f, -0.2f, 0.5f};
    Payload<AttitudeTarget> p3;
    ASSERT_EQ(encode(t, p3).error, Error::None);
    d = decodeDronecanTransfer(AttitudeTarget::kDataTypeId, TransferKind::Message, p3.view());
    ASSERT_TRUE(d && d->error.empty());
    ASSERT_EQ(d->fields.size(), 3u);
    EXPECT_EQ(d->fields[0].name, "roll");
    EXPECT_FLOAT_EQ(std::stof(d->fields[0].value), 0.1f);
    EXPECT_FLOAT_EQ(std::stof(d->fields[1].value), -0.2f);
    EXPECT_FLOAT_EQ(std::stof(d->fields[2].value), 0.5f);
}

TEST(DronecanDecoder, UnknownTypeAndBadPayload) {
    const std::uint8_t junk[] = {1, 2, 3};
    EXPECT_FALSE(decodeDronecanTransfer(4242, TransferKind::Message, junk).has_value());
    EXPECT_FALSE(fsmc::sim::dronecanTypeName(341, TransferKind::Request).has_value());
    // NodeStatus is 7 bytes: 3 are truncated.
    const auto d = decodeDronecanTransfer(341, TransferKind::Message, junk);
    ASSERT_TRUE(d.has_value());
    EXPECT_EQ(d->error, "truncated");
    EXPECT_TRUE(d->fields.empty());
}

/// The fields of one payload decoded as (data type ID, message), by name.
template <class T>
std::map<std::string, std::string> fieldsOf(const T& v, const fsmc::sim::DronecanDecodeContext& ctx = {},
                                            std::uint16_t id = T::kDataTypeId, const fsmc::sim::DronecanTypeIds& ids = {}) {
    Payload<T> p;
    EXPECT_EQ(encode(v, p).error, Error::None);
    const auto d = decodeDronecanTransfer(id, TransferKind::Message, p.view(), ids, ctx);
    EXPECT_TRUE(d.has_value());
    std::map<std::string, std::string> f;
    if (!d) return f;
    EXPECT_EQ(d->error, "");
    EXPECT_EQ(d->typeName, T::kFullName);
    for (const auto& x : d->fields) f[x.name] = x.value;
    return f;
}

TEST(DronecanDecoder, EscStatusOneFieldSetPerEscIndex) {
    EscStatus e{};
    e.error_count = 7;
    e.voltage = 16.5f;       // float16 exact
    e.current = -2.25f;      // regenerative braking
    e.temperature = 313.15f; // K; float16 has 0.25 K steps here: 313.25
    e.rpm = -12345;
    e.power_rating_pct = 42;
    e.esc_index = 3;
    const auto f = fieldsOf(e);
    EXPECT_EQ(f.size(), 8u);
    EXPECT_EQ(f.at("esc_index"), "3");
    EXPECT_EQ(f.at("esc3.error_count"), "7");
    EXPECT_EQ(f.at("esc3.voltage"), "16.5");
    EXPECT_EQ(f.at("esc3.current"), "-2.25");
    EXPECT_EQ(f.at("esc3.temperature"), "313.25");
    EXPECT_EQ(f.at("esc3.temperature_c"), "40.1");
    EXPECT_EQ(f.at("esc3.rpm"), "-12345");
    EXPECT_EQ(f.at("esc3.power_rating_pct"), "42");
    e.esc_index = 0;
    e.rpm = 131071;  // int18's largest
    const auto g = fieldsOf(e);
    EXPECT_EQ(g.at("esc0.rpm"), "131071");
    EXPECT_EQ(g.count("esc3.rpm"), 0u);
}

TEST(DronecanDecoder, ArmingSafetyLogAndTimeSync) {
    EXPECT_EQ(fieldsOf(SafetyArmingStatus{255}).at("status_name"), "FULLY_ARMED");
    EXPECT_EQ(fieldsOf(SafetyArmingStatus{0}).at("status_name"), "DISARMED");
    EXPECT_EQ(fieldsOf(SafetyArmingStatus{7}).at("status_name"), "other");
    const auto s = fieldsOf(IndicationSafetyState{255});
    EXPECT_EQ(s.at("status"), "255");
    EXPECT_EQ(s.at("status_name"), "SAFETY_OFF");
    EXPECT_EQ(fieldsOf(IndicationSafetyState{0}).at("status_name"), "SAFETY_ON");

    DebugLogMessage m{};
    m.level.value = DebugLogLevel::kWarning;
    assignText(m.source, "fsmc.fc");
    assignText(m.text, "setpoint refused: pitch 1.5 rad");
    const auto l = fieldsOf(m);
    EXPECT_EQ(l.at("level"), "2");
    EXPECT_EQ(l.at("level_name"), "WARNING");
    EXPECT_EQ(l.at("source"), "fsmc.fc");
    EXPECT_EQ(l.at("text"), "setpoint refused: pitch 1.5 rad");

    GlobalTimeSync ts{};
    ts.previous_transmission_timestamp_usec = 72057594037927935ull;  // uint56's largest
    EXPECT_EQ(fieldsOf(ts).at("previous_transmission_timestamp_usec"), "72057594037927935");
}

TEST(DronecanDecoder, AllocationRequestStagesAndTheAllocatorsAnswer) {
    DynamicNodeIdAllocation a{};
    a.node_id = 42;  // preferred
    a.first_part_of_unique_id = true;
    for (std::uint8_t b : {0x01, 0x23, 0x45, 0x67, 0x89, 0xAB}) a.unique_id.items[a.unique_id.size++] = b;
    fsmc::sim::DronecanDecodeContext anon;
    anon.anonymous = true;
    auto f = fieldsOf(a, anon);
    EXPECT_EQ(f.at("role"), "request");
    EXPECT_EQ(f.at("stage"), "1");
    EXPECT_EQ(f.at("preferred_node_id"), "42");
    EXPECT_EQ(f.at("first_part_of_unique_id"), "1");
    EXPECT_EQ(f.at("unique_id"), "0123456789ab");
    // Follow-ups: the stage from the allocator's last answer (6 bytes echoed: 2; 12: 3).
    a.first_part_of_unique_id = false;
    anon.allocatorUidBytes = 6;
    EXPECT_EQ(fieldsOf(a, anon).at("stage"), "2");
    anon.allocatorUidBytes = 12;
    EXPECT_EQ(fieldsOf(a, anon).at("stage"), "3");
    // From the allocator (a node): the allocated ID (0 while it still collects) and the bytes so far.
    a.node_id = 0;
    f = fieldsOf(a);
    EXPECT_EQ(f.at("role"), "allocator");
    EXPECT_EQ(f.at("allocated_node_id"), "0");
    EXPECT_EQ(f.at("unique_id_bytes"), "6");
    EXPECT_EQ(f.count("stage"), 0u);
}

TEST(DronecanDecoder, TheVendorTypeAtItsConfiguredId) {
    using fsmc::sim::DronecanTypeIds;
    DronecanTypeIds ids;
    EXPECT_EQ(ids.attitudeTarget, 20720u);
    std::string err;
    ASSERT_TRUE(fsmc::sim::parseDronecanTypeId("fsmc.AttitudeTarget=20780", ids, err)) << err;
    EXPECT_EQ(ids.attitudeTarget, 20780u);
    const AttitudeTarget t{0.25f, -0.5f, 1.0f};
    EXPECT_EQ(fieldsOf(t, {}, 20780, ids).at("pitch"), "-0.5");
    Payload<AttitudeTarget> p;
    ASSERT_EQ(encode(t, p).error, Error::None);
    EXPECT_FALSE(decodeDronecanTransfer(20720, TransferKind::Message, p.view(), ids).has_value());
    const auto rows = fsmc::sim::dronecanLogTypes(ids);
    std::size_t at = 0;
    for (const auto& r : rows) at += r.dataTypeId == 20780 && r.kind == TransferKind::Message ? 1u : 0u;
    EXPECT_EQ(at, 1u);
    for (const auto& r : rows) EXPECT_NE(r.dataTypeId, 20720u);

    DronecanTypeIds keep;
    EXPECT_FALSE(fsmc::sim::parseDronecanTypeId("fsmc.AttitudeTarget=1034", keep, err));
    EXPECT_EQ(err, "--dronecan-type-id 'fsmc.AttitudeTarget=1034': 1034 is uavcan.equipment.esc.Status's ID");
    EXPECT_FALSE(fsmc::sim::parseDronecanTypeId("fsmc.AttitudeTarget=-1", keep, err));
    EXPECT_EQ(err, "--dronecan-type-id 'fsmc.AttitudeTarget=-1': the ID must be a message data type ID 0..65535");
    EXPECT_FALSE(fsmc::sim::parseDronecanTypeId("fsmc.AttitudeTarget", keep, err));
    EXPECT_EQ(keep.attitudeTarget, 20720u);  // untouched by the refusals
    // A service ID is another space: 11 is param.GetSet's service ID, free as a message ID.
    EXPECT_TRUE(fsmc::sim::parseDronecanTypeId("fsmc.AttitudeTarget=11", keep, err));
}

/// A transfer's frames from node `source`.
template <class T>
std::vector<CanFrame> framesOf(const T& v, TransferKind kind, std::uint16_t id, std::uint64_t signature,
                               std::uint8_t source, std::uint8_t destination, std::uint8_t tid) {
    Payload<T> p;
    EXPECT_EQ(encode(v, p).error, Error::None);
    TxTransfer t{kind, id, signature, 16, source, destination, tid, p.view()};
    std::vector<CanFrame> out;
    const auto r = emitTransfer(t, [&](const CanFrame& f) {
        out.push_back(f);
        return fsmc::hal::IoResult::Done;
    });
    EXPECT_TRUE(r.ok());
    return out;
}

TEST(DronecanLogDecoder, NodeTableFromNodeStatusAndGetNodeInfo) {
    fsmc::sim::DronecanLogDecoder dec;
    const std::string csv = (std::filesystem::temp_directory_path() / "fsmc_dronecan_log_decoder_test.csv").string();
    std::string err;
    ASSERT_TRUE(dec.openCsv(csv, err)) << err;
    NodeStatus ns{};
    ns.uptime_sec = 100;
    ns.health = NodeStatus::kHealthWarning;
    ns.mode = NodeStatus::kModeOperational;
    ns.sub_mode = 2;
    ns.vendor_specific_status_code = 0x8001;
    GetNodeInfo::Response info{};
    assignText(info.name, "org.fsmc.fc");
    for (std::uint8_t k = 0; k < 16; ++k) info.hardware_version.unique_id[k] = static_cast<std::uint8_t>(0xA0 + k);
    info.status = ns;
    std::uint8_t tid = 0;
    // NodeStatus from node 10 every second for 3 s, then a 3.5 s gap, then one more; GetNodeInfo's
    // response (to node 127) at 2.5 s; node 20 until 9 s.
    for (std::uint64_t at : {1'000'000ull, 2'000'000ull, 3'000'000ull, 6'500'000ull}) {
        if (at == 3'000'000) {
            const auto resp = framesOf(info, TransferKind::Response, 1, GetNodeInfo::kSignature, 10, 127, 9);
            EXPECT_EQ(resp.size(), 8u);  // 52 B (name 11 B, tail array) + the CRC: 54 B, 7 a frame
            for (const auto& f : resp) ASSERT_TRUE(dec.take(f, "vcan0", 2'500'000));
        }
        for (const auto& f : framesOf(ns, TransferKind::Message, 341, NodeStatus::kSignature, 10, 0, tid++)) {
            ASSERT_TRUE(dec.take(f, "vcan0", at));
        }
    }
    NodeStatus other{};
    other.uptime_sec = 5;
    for (const auto& f : framesOf(other, TransferKind::Message, 341, NodeStatus::kSignature, 20, 0, 0)) {
        ASSERT_TRUE(dec.take(f, "vcan0", 9'600'000));
    }
    // An anonymous Allocation request (single frame, source 0): no node; stage 1 in the CSV.
    DynamicNodeIdAllocation a{};
    a.first_part_of_unique_id = true;
    for (std::uint8_t b : {1, 2, 3, 4, 5, 6}) a.unique_id.items[a.unique_id.size++] = b;
    Payload<DynamicNodeIdAllocation> ap;
    ASSERT_EQ(encode(a, ap).error, Error::None);
    ASSERT_EQ(ap.view().size(), 7u);
    CanId anon{};
    anon.priority = 30;
    anon.dataTypeId = 1;
    anon.source = 0;
    anon.discriminator = 0x1234;
    CanFrame af{};
    af.extended = true;
    af.id = composeId(anon);
    af.dlc = 8;
    for (std::size_t k = 0; k < 7; ++k) af.data[k] = ap.view()[k];
    af.data[7] = 0xC0;
    ASSERT_TRUE(dec.take(af, "vcan0", 9'700'000));
    ASSERT_TRUE(dec.closeCsv(err)) << err;

    const auto& nodes = dec.nodes();
    ASSERT_EQ(nodes.size(), 2u);
    const auto& n = nodes.at(10);
    EXPECT_EQ(n.firstUs, 1'000'000u);
    EXPECT_EQ(n.lastUs, 6'500'000u);
    EXPECT_EQ(n.statusCount, 4u);
    EXPECT_EQ(n.silences, 1u);  // 3 s -> 6.5 s
    EXPECT_EQ(n.longestGapUs, 3'500'000u);
    EXPECT_EQ(n.uptimeSec, 100u);
    EXPECT_EQ(n.health, NodeStatus::kHealthWarning);
    EXPECT_EQ(n.subMode, 2u);
    EXPECT_EQ(n.vendorStatus, 0x8001u);
    EXPECT_EQ(n.name, "org.fsmc.fc");
    EXPECT_EQ(n.uniqueId, "a0a1a2a3a4a5a6a7a8a9aaabacadaeaf");
    EXPECT_EQ(n.frames, 4u + 8u);  // 4 NodeStatus, GetNodeInfo's response
    EXPECT_EQ(nodes.at(20).statusCount, 1u);
    EXPECT_EQ(dec.rxCounters().transfers, 7u);

    std::FILE* out = std::tmpfile();
    ASSERT_NE(out, nullptr);
    dec.reportNodes(out);
    std::rewind(out);
    std::string text;
    for (int c = std::fgetc(out); c != EOF; c = std::fgetc(out)) text += static_cast<char>(c);
    std::fclose(out);
    EXPECT_NE(text.find("  node  10: frames 12, first 1.000000 s, last 6.500000 s; NodeStatus 4: health WARNING, mode "
                        "OPERATIONAL, sub_mode 2, uptime 100 s, vendor code 0x8001; silent > 3 s 1 times (longest gap "
                        "3.500000 s), offline at the end (silent 3.200000 s); name org.fsmc.fc, unique_id "
                        "a0a1a2a3a4a5a6a7a8a9aaabacadaeaf\n"),
              std::string::npos)
        << text;

    std::ifstream in(csv);
    std::string line, all;
    while (std::getline(in, line)) all += line + "\n";
    EXPECT_NE(all.find("9.700000,vcan0,0,0,message,uavcan.protocol.dynamic_node_id.Allocation,0,stage,1\n"), std::string::npos)
        << all.substr(0, 400);
    EXPECT_NE(all.find(",uavcan.protocol.dynamic_node_id.Allocation,0,unique_id,010203040506\n"), std::string::npos);
    std::filesystem::remove(csv);
}

// ahrs.RawIMU: timestamp 1000 µs, integration_interval -1 (no integrals), gyro (0.5, -0.25, 1.0)
// rad/s, accelerometer (0.1, -0.2, -9.81) m/s^2, integrals zero, no covariance (47 bytes); node 20,
// transfer ID 4, priority 16. The frames computed independently (Python: struct's IEEE half and
// single, CRC-16-CCITT from 0xFFFF over the signature 0x8280632C40E574B5 little-endian, then the
// payload; the tail bytes start, end, toggle and transfer ID).
const std::vector<const char*> kRawImuFrames{"1003EB14#5265E80300000084", "1003EB14#0000000080BF0024",
                                             "1003EB14#3800B4003C000004", "1003EB14#0000000000000024",
                                             "1003EB14#000000662E66B204", "1003EB14#E8C8000000000024",
                                             "1003EB14#0000000000000044"};

TEST(DronecanDecoder, RawImuFramesFromAKnownPayloadAndItsFields) {
    AhrsRawIMU v{};
    v.timestamp.usec = 1000;
    v.integration_interval = -1.0f;
    v.rate_gyro_latest = {0.5f, -0.25f, 1.0f};
    v.accelerometer_latest = {0.1f, -0.2f, -9.81f};
    const auto frames = framesOf(v, TransferKind::Message, AhrsRawIMU::kDataTypeId, AhrsRawIMU::kSignature, 20, 0, 4);
    ASSERT_EQ(frames.size(), kRawImuFrames.size());  // 47 bytes + the CRC: 7 frames of 7 + the tail
    for (std::size_t k = 0; k < frames.size(); ++k) {
        const CanFrame want = cansend(kRawImuFrames[k]);
        EXPECT_TRUE(frames[k].extended);
        EXPECT_EQ(frames[k].id, want.id) << k;
        EXPECT_EQ(frames[k].dlc, want.dlc) << k;
        EXPECT_EQ(frames[k].data, want.data) << k;
    }
    EXPECT_EQ(AhrsRawIMU::kCrcSeed, 0x4E3E);  // the independent CRC of the signature
    const Got g = receive(kRawImuFrames);
    EXPECT_EQ(g.decoded.typeName, "uavcan.equipment.ahrs.RawIMU");
    EXPECT_EQ(g.transfer.source, 20u);
    EXPECT_EQ(g.transfer.payload.size(), 47u);
    EXPECT_EQ(g.decoded.fields.size(), 14u);  // no covariance
    EXPECT_EQ(g.field.at("timestamp_usec"), "1000");
    EXPECT_EQ(g.field.at("integration_interval"), "-1");
    EXPECT_EQ(g.field.at("rate_gyro_latest.x"), "0.5");
    EXPECT_EQ(g.field.at("rate_gyro_latest.y"), "-0.25");
    EXPECT_EQ(g.field.at("rate_gyro_latest.z"), "1");
    // float16: 0.1 -> 0.0999755859375, -9.81 -> -9.8125 (the resolution at 9.8 is 2^-7 = 0.0078 m/s^2)
    EXPECT_EQ(g.field.at("accelerometer_latest.x"), "0.0999755859");
    EXPECT_EQ(g.field.at("accelerometer_latest.y"), "-0.199951172");
    EXPECT_EQ(g.field.at("accelerometer_latest.z"), "-9.8125");
    EXPECT_EQ(g.field.at("rate_gyro_integral.x"), "0");
    EXPECT_EQ(g.field.at("accelerometer_integral.z"), "0");
}

TEST(DronecanDecoder, MagneticFieldStrength2OneFrame) {
    // sensor 0, (0.215, -0.0412, 0.433) G, no covariance: 7 bytes, one frame, tail 0xC9 (start,
    // end, transfer ID 9); node 20, priority 16.
    AhrsMagneticFieldStrength2 v{};
    v.magnetic_field_ga = {0.215f, -0.0412f, 0.433f};
    const auto frames = framesOf(v, TransferKind::Message, AhrsMagneticFieldStrength2::kDataTypeId,
                                 AhrsMagneticFieldStrength2::kSignature, 20, 0, 9);
    ASSERT_EQ(frames.size(), 1u);
    const CanFrame want = cansend("1003EA14#00E13246A9EE36C9");
    EXPECT_EQ(frames[0].id, want.id);
    EXPECT_EQ(frames[0].dlc, 8);
    EXPECT_EQ(frames[0].data, want.data);
    const Got g = receive({"1003EA14#00E13246A9EE36C9"});
    EXPECT_EQ(g.decoded.typeName, "uavcan.equipment.ahrs.MagneticFieldStrength2");
    ASSERT_EQ(g.decoded.fields.size(), 4u);
    EXPECT_EQ(g.field.at("sensor_id"), "0");
    EXPECT_EQ(g.field.at("magnetic_field_ga.x"), "0.21496582");
    EXPECT_EQ(g.field.at("magnetic_field_ga.y"), "-0.0411987305");
    EXPECT_EQ(g.field.at("magnetic_field_ga.z"), "0.433105469");
    // A covariance after the field (TAO: no length prefix): decoded by index.
    v.magnetic_field_covariance.size = 1;
    v.magnetic_field_covariance.items[0] = 0.5f;
    const auto two = framesOf(v, TransferKind::Message, AhrsMagneticFieldStrength2::kDataTypeId,
                              AhrsMagneticFieldStrength2::kSignature, 20, 0, 10);
    ASSERT_EQ(two.size(), 2u);  // 9 bytes + CRC
    auto rx = Reassembler<8, 400>::promiscuous();
    std::optional<DronecanDecoded> d;
    for (const auto& f : two) {
        const RxResult r = rx.feed(f, 1000, fsmc::sim::dronecanLogTable());
        if (r.complete()) d = decodeDronecanTransfer(r.transfer.dataTypeId, r.transfer.kind, r.transfer.payload);
    }
    ASSERT_TRUE(d.has_value());
    ASSERT_EQ(d->fields.size(), 5u);
    EXPECT_EQ(d->fields[4].name, "magnetic_field_covariance[0]");
    EXPECT_EQ(d->fields[4].value, "0.5");
}

TEST(DronecanLogDecoder, RawImuAndMagneticFieldInTheCsv) {
    // fsmc-log --protocol dronecan: the RawIMU transfer of the vector and a MagneticFieldStrength2,
    // one CSV row per field.
    fsmc::sim::DronecanLogDecoder dec;
    const std::string csv = (std::filesystem::temp_directory_path() / "fsmc_dronecan_raw_imu_test.csv").string();
    std::string err;
    ASSERT_TRUE(dec.openCsv(csv, err)) << err;
    for (const char* s : kRawImuFrames) ASSERT_TRUE(dec.take(cansend(s), "vcan0", 2'000'000));
    ASSERT_TRUE(dec.take(cansend("1003EA14#00E13246A9EE36C9"), "vcan0", 2'010'000));
    ASSERT_TRUE(dec.closeCsv(err)) << err;
    const std::string all = fsmc::test::readBackAndRemove(csv);
    for (const char* row : {"2.000000,vcan0,20,0,message,uavcan.equipment.ahrs.RawIMU,4,timestamp_usec,1000\n",
                            "2.000000,vcan0,20,0,message,uavcan.equipment.ahrs.RawIMU,4,integration_interval,-1\n",
                            "2.000000,vcan0,20,0,message,uavcan.equipment.ahrs.RawIMU,4,rate_gyro_latest.y,-0.25\n",
                            "2.000000,vcan0,20,0,message,uavcan.equipment.ahrs.RawIMU,4,accelerometer_latest.z,-9.8125\n",
                            "2.010000,vcan0,20,0,message,uavcan.equipment.ahrs.MagneticFieldStrength2,9,magnetic_field_ga.z,0.433105469\n"}) {
        EXPECT_NE(all.find(row), std::string::npos) << row << all;
    }
}

}  // namespace
