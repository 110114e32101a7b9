// The protocol profiles (protocol_profile.hpp): one type per protocol carrying what differs, and
// the configuration read in layers whose unset keys take the profile's defaults. DroneCAN's
// defaults and the rule behind them, a layer's value kept or refused with its reason, the
// defaults as the programs say them, each profile's bus-load rows.
#include "fsmc/sim/config_fields.hpp"
#include "fsmc/sim/config_json.hpp"
#include "fsmc/sim/protocol_profile.hpp"
#include "fsmc/sim/sil_runner.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

namespace {

using namespace fsmc::sim;
using nlohmann::json;

std::string errorOf(const ConfigLayers& layers) {
    try {
        (void)layers.resolve();
    } catch (const std::invalid_argument& e) {
        return e.what();
    }
    return "";
}

TEST(Profiles, OnePlaceMapsEachProtocolToItsProfile) {
    EXPECT_EQ(withProfile(Protocol::Fsmc, [](auto p) { return decltype(p)::kName; }), "fsmc");
    EXPECT_EQ(withProfile(Protocol::Dronecan, [](auto p) { return decltype(p)::kName; }), "dronecan");
    EXPECT_EQ(parseProtocol("dronecan"), Protocol::Dronecan);
    EXPECT_EQ(parseProtocol("fsmc"), Protocol::Fsmc);
    EXPECT_THROW((void)parseProtocol("mavlink"), std::invalid_argument);
    EXPECT_EQ(nameOf(Protocol::Dronecan), DronecanProfile::kName);
    EXPECT_FALSE(DronecanProfile::kHalTransport);
    EXPECT_TRUE(FsmcProfile::kHalTransport);
}

TEST(Profiles, DronecanFillsTheKeysNoLayerSet) {
    ConfigLayers layers;
    layers.add(json::parse(R"({"protocol": "dronecan"})"));
    const SilConfig c = layers.resolve();
    EXPECT_EQ(c.transport, Transport::Can);
    EXPECT_EQ(c.dt(), 0.002);
    EXPECT_EQ(c.substeps, 2);
    const auto applied = layers.profileDefaults();
    ASSERT_EQ(applied.size(), 3u);
    EXPECT_EQ(applied[0].key, "transport");
    EXPECT_EQ(applied[0].value, "can");
    EXPECT_EQ(applied[1].key, "dt");
    EXPECT_EQ(applied[1].value, "0.002 s");
    EXPECT_EQ(applied[2].key, "substeps");
    EXPECT_EQ(applied[2].value, "2");
    // fromJson takes its base as the defaults layer: the same.
    EXPECT_EQ(toJson(fromJson(json::parse(R"({"protocol": "dronecan"})"))), toJson(c));
}

TEST(Profiles, AValueALayerSetIsKept) {
    ConfigLayers layers;
    layers.add(json::parse(R"({"dt": 0.004})"));  // a file
    layers.add(json::parse(R"({"protocol": "dronecan"})"));  // the command line
    const SilConfig c = layers.resolve();
    EXPECT_EQ(c.dt(), 0.004);
    EXPECT_EQ(c.substeps, 2);
    EXPECT_TRUE(layers.sets("dt"));
    EXPECT_FALSE(layers.sets("substeps"));
    const auto applied = layers.profileDefaults();
    ASSERT_EQ(applied.size(), 2u);
    EXPECT_EQ(applied[0].key, "transport");
    EXPECT_EQ(applied[1].key, "substeps");
}

TEST(Profiles, AValueThatBreaksTheProfilesRuleIsRefusedWithItsReason) {
    // A whole fsmc run's config.json sets every key: transport hal, dt 1 ms. Switching its
    // protocol changes none of them; the first that breaks DroneCAN's rules is refused.
    const json fsmcRun = toJson(defaultConfig());
    ConfigLayers a;
    a.add(fsmcRun).add(json::parse(R"({"protocol": "dronecan"})"));
    EXPECT_EQ(errorOf(a),
              "config: protocol \"dronecan\" needs transport \"can\": DroneCAN's transfers travel as CAN frames, "
              "transport \"hal\" has none (leave 'transport' unset: the DroneCAN profile's default is \"can\")");
    ConfigLayers b;
    b.add(fsmcRun).add(json::parse(R"({"protocol": "dronecan", "transport": "can"})"));
    EXPECT_EQ(errorOf(b),
              "config: DroneCAN at 'dt' 0.001 s and these rates loads a 1 Mbit/s bus to 112 % in the worst case "
              "(docs/dronecan.md), above 60 %: lengthen 'dt' (the DroneCAN profile's default 0.002 s fits) or lower "
              "the rates");
    // The same keys left unset take the defaults, and fit.
    ConfigLayers c;
    c.add(json::parse(R"({"protocol": "dronecan"})"));
    EXPECT_EQ(errorOf(c), "");
}

TEST(Profiles, TheFsmcProtocolHasNoDefaultsOfItsOwn) {
    ConfigLayers layers;
    layers.add(json::parse(R"({"seed": 3})"));
    EXPECT_TRUE(layers.profileDefaults().empty());
    SilConfig want = defaultConfig();
    want.seed = 3;
    EXPECT_EQ(toJson(layers.resolve()), toJson(want));
    EXPECT_EQ(profileDefaultsLine(Protocol::Fsmc, layers.profileDefaults()), "");
}

TEST(Profiles, TheDefaultsLineSaysEachValueAndWhy) {
    ConfigLayers layers;
    layers.add(json::parse(R"({"protocol": "dronecan", "substeps": 4})"));
    EXPECT_EQ(profileDefaultsLine(Protocol::Dronecan, layers.profileDefaults()),
              "protocol dronecan: transport can (DroneCAN's transfers travel as CAN frames), dt 0.002 s (500 Hz: the "
              "five-frame ahrs.Solution alone would load a 1 Mbit/s bus to 76 % at 1 kHz in the worst case, the limit "
              "is 60 %): the profile's defaults for what the configuration does not set");
}

TEST(Profiles, TheDtReasonIsTheBusLoadTablesOwnFigure) {
    // "76 % at 1 kHz": the ahrs.Solution row of the table at dt 1 ms; "60 %": the rule's limit.
    SilConfig c = fromJson(json::parse(R"({"protocol": "dronecan"})"));
    c.fc.controller.dt = 0.001;
    const auto rows = DronecanProfile::busLoad(c);
    ASSERT_FALSE(rows.empty());
    EXPECT_EQ(rows[0].what, "ahrs.Solution (vehicle)");
    EXPECT_NEAR(rows[0].share, 0.76, 1e-12);
    EXPECT_EQ(DronecanProfile::kMaxLoad, 0.60);
    const std::string reason(DronecanProfile::kDefaults[1].reason);
    EXPECT_NE(reason.find("76 % at 1 kHz"), std::string::npos) << reason;
    EXPECT_NE(reason.find("the limit is 60 %"), std::string::npos) << reason;
    EXPECT_EQ(std::get<double>(DronecanProfile::kDefaults[1].value), 0.002);
}

TEST(Profiles, TheFsmcRowsAreCanProtocolMdsTable) {
    // docs/can-protocol.md, "Bus load": 135 bits per 8-byte frame worst case; at 1 kHz with the
    // five status frames at 10 Hz, telemetry at 100 Hz and a tool at 10/s the total is 45.5 %.
    EXPECT_EQ(standardFrameBitsWorst(8), 135u);
    const SilConfig c = defaultConfig();
    const auto rows = FsmcProfile::busLoad(c);
    ASSERT_EQ(rows.size(), 13u);
    EXPECT_EQ(rows[2].what, "MOMENT_CMD (FC)");
    EXPECT_NEAR(rows[2].share, 0.135, 1e-12);
    EXPECT_NEAR(totalLoad(rows), 0.45495, 1e-12);
    const std::string md = busLoadMarkdown(rows, FsmcProfile::kBusLoadUnit);
    EXPECT_EQ(md.substr(0, 9), "| frame |");
    EXPECT_NE(md.find("| **all** | | | | | **45.5 %** |"), std::string::npos) << md;
    // Telemetry at the control rate: 81.9 % (the document's warning), no telemetry: 41.4 %.
    SilConfig fast = c;
    fast.fc.telemetryHz = 1000;
    EXPECT_NEAR(totalLoad(FsmcProfile::busLoad(fast)), 0.81945, 1e-12);
    SilConfig off = c;
    off.fc.telemetryHz = 0;
    EXPECT_NEAR(totalLoad(FsmcProfile::busLoad(off)), 0.41445, 1e-12);
}

TEST(Profiles, WithSensorsImuTheRawSampleRowsReplaceTheAttitudesOnes) {
    // fsmc protocol: IMU_GYRO and IMU_ACCEL every tick instead of ATTITUDE and RATES (13.5 % each),
    // MAG at 100 Hz (1.35 %): 46.8 % worst case at the defaults (docs/can-protocol.md).
    SilConfig c = defaultConfig();
    c.fc.sensors = fsmc::node::SensorSource::Imu;
    const auto rows = FsmcProfile::busLoad(c);
    ASSERT_EQ(rows.size(), 14u);
    EXPECT_EQ(rows[0].what, "IMU_GYRO (vehicle)");
    EXPECT_EQ(rows[1].what, "IMU_ACCEL (vehicle)");
    EXPECT_EQ(rows[2].what, "MAG (vehicle)");
    EXPECT_DOUBLE_EQ(rows[2].hz, 100.0);
    EXPECT_NEAR(rows[2].share, 0.0135, 1e-12);
    EXPECT_NEAR(rows[0].share, 0.135, 1e-12);
    EXPECT_NEAR(totalLoad(rows), 0.46845, 1e-12);
    EXPECT_NE(busLoadMarkdown(rows, FsmcProfile::kBusLoadUnit).find("| **all** | | | | | **46.8 %** |"),
              std::string::npos);

    // DroneCAN: RawIMU (47 bytes, 7 frames of 8 bytes: 1,120 bits) instead of ahrs.Solution (29
    // bytes, 5 frames: 760 bits), MagneticFieldStrength2 (7 bytes, one frame of 8: 160 bits).
    SilConfig d = fromJson(json::parse(R"({"protocol": "dronecan"})"));
    d.fc.sensors = fsmc::node::SensorSource::Imu;
    const auto drows = DronecanProfile::busLoad(d);
    ASSERT_GE(drows.size(), 2u);
    EXPECT_EQ(drows[0].what, "ahrs.RawIMU (vehicle)");
    EXPECT_EQ(drows[0].payload, 47u);
    EXPECT_EQ(drows[0].frames, 7u);
    EXPECT_EQ(drows[0].bits, 7u * 160u);
    EXPECT_DOUBLE_EQ(drows[0].hz, 500.0);
    EXPECT_NEAR(drows[0].share, 0.56, 1e-12);
    EXPECT_EQ(drows[1].what, "ahrs.MagneticFieldStrength2 (vehicle)");
    EXPECT_EQ(drows[1].payload, 7u);
    EXPECT_EQ(drows[1].frames, 1u);
    EXPECT_NEAR(drows[1].share, 0.016, 1e-12);
    // 58.0 % on the solution - 38 % + 56 % + 1.6 %: 77.6 %, above the 60 % rule: refused.
    EXPECT_NEAR(totalLoad(drows), 0.77578, 1e-12);
    EXPECT_THROW(DronecanProfile::validate(d), std::invalid_argument);
    try {
        DronecanProfile::validate(d);
    } catch (const std::invalid_argument& e) {
        EXPECT_EQ(std::string(e.what()),
                  "config: DroneCAN at 'dt' 0.002 s and these rates loads a 1 Mbit/s bus to 78 % in the worst case "
                  "(docs/dronecan.md), above 60 %: lower 'dronecan.ahrs_hz', the rate of the 7-frame ahrs.RawIMU, "
                  "and 'estimator.imu_rate_hz' with it (250 Hz fits), or lengthen 'dt'");
    }
    // RawIMU every second period (250 Hz, 28 %): 49.6 %, accepted; with motors and esc.Status at
    // 25 Hz 49.1 %.
    d.vehicleDronecan.ahrsHz = 250;
    EXPECT_NEAR(totalLoad(DronecanProfile::busLoad(d)), 0.49578, 1e-12);
    EXPECT_NO_THROW(DronecanProfile::validate(d));
    d.fc.actuators = fsmc::node::Actuators::Motors;
    EXPECT_NEAR(totalLoad(DronecanProfile::busLoad(d)), 0.49078, 1e-12);
    EXPECT_NO_THROW(DronecanProfile::validate(d));
    // The magnetometer's row follows mag.rate_hz: 250 Hz in the fsmc protocol, 2.5 x 135 bits.
    c.mag.rateHz = 250;
    EXPECT_NEAR(FsmcProfile::busLoad(c)[2].share, 250.0 * 135 / 1e6, 1e-15);
    d.mag.rateHz = 500;
    EXPECT_NEAR(DronecanProfile::busLoad(d)[1].share, 500.0 * 160 / 1e6, 1e-15);
}

// docs/dronecan.md's tables with sensors imu are the code's (paste `--print-bus-load` of the
// configuration with `sensors` `imu`, and with `dronecan.ahrs_hz` 250).
TEST(Profiles, TheDronecanDocumentsImuTablesAreTheCode) {
    std::ifstream f(std::string(FSMC_SOURCE_DIR) + "/docs/dronecan.md");
    std::stringstream ss;
    ss << f.rdbuf();
    const std::string doc = ss.str();
    const auto table = [&](const std::string& marker) {
        const auto a = doc.find(marker);
        if (a == std::string::npos) return "(no " + marker + ")";
        const auto from = doc.find('\n', a) + 1;
        return doc.substr(from, doc.find("<!-- /bus-load -->", from) - from);
    };
    SilConfig d = fromJson(json::parse(R"({"protocol": "dronecan"})"));
    d.fc.sensors = fsmc::node::SensorSource::Imu;
    EXPECT_EQ(table("<!-- bus-load imu -->"), busLoadMarkdown(DronecanProfile::busLoad(d), DronecanProfile::kBusLoadUnit));
    d.vehicleDronecan.ahrsHz = 250;
    EXPECT_EQ(table("<!-- bus-load imu 250 -->"),
              busLoadMarkdown(DronecanProfile::busLoad(d), DronecanProfile::kBusLoadUnit));
}

TEST(Profiles, EachProfilesVehicleAndNodeFlyTheSameScenario) {
    // The one runner over a profile: the paper's scenario settles in both protocols, and each
    // vehicle's I/O says who mixes.
    SilConfig fsmc = defaultConfig();
    fsmc.transport = Transport::Can;
    fsmc.duration = 1.0;
    const SilConfig dronecan = fromJson(json::parse(R"({"protocol": "dronecan", "duration": 1})"));
    const SilResult a = runSil(fsmc);
    const SilResult b = runSil(dronecan);
    EXPECT_EQ(a.vehicle.commandsApplied, 1000u);
    EXPECT_EQ(b.vehicle.commandsApplied, 500u);
    EXPECT_GT(a.commandE2e.ok, 0u);
    EXPECT_EQ(b.commandE2e.ok, 0u);  // DroneCAN's transfers carry a CRC, not the E2E counters
}

}  // namespace
