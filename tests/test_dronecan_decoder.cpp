// fsmc::sim DroneCAN decoder (sim_host/formats/include/fsmc/sim/dronecan_decoder.hpp): the frames
// of the independent vectors (docs/dronecan.md, "Test vectors": an independent implementation's
// frames), reassembled by a promiscuous Reassembler over dronecanLogTable(), decode to
// the stated values, field by field.
#include "fsmc/sim/dronecan_decoder.hpp"

#include "fsmc/dronecan/rx.hpp"
#include "fsmc/dronecan/types.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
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

}  // namespace
