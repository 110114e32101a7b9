// The paper's scenario end to end in SIL, reproducibility, and the configuration's JSON form.
#include "fsmc/sim/config_json.hpp"
#include "fsmc/sim/metrics.hpp"
#include "fsmc/sim/run_outputs.hpp"
#include "fsmc/sim/sil_config.hpp"
#include "fsmc/sim/sil_runner.hpp"

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace {

using namespace fsmc::sim;
namespace fs = std::filesystem;

std::string slurp(const fs::path& p) {
    std::ifstream f(p, std::ios::binary);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
}

fs::path tempDir(const std::string& name) {
    const fs::path d = fs::temp_directory_path() / ("fsmc_test_sil_" + std::to_string(::getpid())) / name;
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
}

TEST(PaperScenario, FuzzySmcHoldsTwoPercentBySixSecondsOnTwentyOneSeeds) {
    SilConfig c = defaultConfig();
    ASSERT_TRUE(c.noiseDbw.has_value());
    ASSERT_EQ(*c.noiseDbw, 1.0);
    std::printf("seed | FSMC settle phi theta psi [s] | SMC settle phi theta psi [s]\n");
    int smcSettledPsi = 0;
    for (std::uint64_t seed = 1; seed <= 21; ++seed) {
        c.seed = seed;
        c.controller().kind = fsmc::control::ControllerKind::Fsmc;
        const RunMetrics f = computeMetrics(runSil(c).rows);
        c.controller().kind = fsmc::control::ControllerKind::Smc;
        const RunMetrics s = computeMetrics(runSil(c).rows);
        auto str = [](const std::optional<double>& t) { return t ? std::to_string(*t) : std::string("never"); };
        std::printf("%4llu | %s %s %s | %s %s %s\n", static_cast<unsigned long long>(seed),
                    str(f.axes[0].settlingTime).c_str(), str(f.axes[1].settlingTime).c_str(),
                    str(f.axes[2].settlingTime).c_str(), str(s.axes[0].settlingTime).c_str(),
                    str(s.axes[1].settlingTime).c_str(), str(s.axes[2].settlingTime).c_str());
        EXPECT_TRUE(f.allSettledBy6s) << "seed " << seed;
        for (const AxisMetrics& a : f.axes) {
            ASSERT_TRUE(a.settlingTime.has_value()) << "seed " << seed;
            EXPECT_LE(*a.settlingTime, 6.0) << "seed " << seed;
            EXPECT_LT(std::abs(a.finalError), bandHalfWidth(a.target));
        }
        // The constant bound eta = 0.05 reaches S = 0 only at |S0| / (eta + eps) = 6 / 0.55 = 10.9 s
        // on the heading axis (eq. 25): it cannot settle psi within the 10 s scenario.
        EXPECT_FALSE(s.allSettledBy6s) << "seed " << seed;
        if (s.axes[2].settlingTime) ++smcSettledPsi;
    }
    EXPECT_EQ(smcSettledPsi, 0);
}

TEST(PaperScenario, NoiseOffTracksToTheMicroradian) {
    SilConfig c = defaultConfig();
    c.noiseDbw.reset();
    const SilResult r = runSil(c);
    const RunMetrics m = computeMetrics(r.rows);
    for (const TrajectoryRow& row : r.rows) ASSERT_EQ(row.d, Eigen::Vector3d::Zero());
    for (const AxisMetrics& a : m.axes) {
        EXPECT_LT(std::abs(a.finalError), 1e-4);  // float arithmetic and 0.1 mN m moment steps
        EXPECT_LE(*a.settlingTime, 4.0);
    }
}

TEST(PaperScenario, RowsAreWhatTheyClaim) {
    SilConfig c = defaultConfig();
    c.duration = 2.0;
    const SilResult r = runSil(c);
    ASSERT_EQ(r.rows.size(), 2000u);
    EXPECT_EQ(r.rows.front().t, 0.0);
    EXPECT_EQ(r.rows.front().euler, Eigen::Vector3d::Zero());
    EXPECT_EQ(r.loopStatus.ticks, 2000u);
    EXPECT_EQ(r.vehicle.commandsApplied, 2000u);
    EXPECT_EQ(r.vehicle.stepsWithoutCommand, 0u);
    double sumSq = 0;
    for (const TrajectoryRow& row : r.rows) {
        for (int i = 0; i < 3; ++i) {
            // applied = the command after int16 encoding at 0.1 mN m
            ASSERT_LE(std::abs(row.applied(i) - row.cmd(i)), 0.5e-4 + 1e-9);
            ASSERT_EQ(std::fmod(std::round(row.applied(i) * 1e4), 1.0), 0.0);
            sumSq += row.d(i) * row.d(i);
        }
        ASSERT_EQ(row.ref, Eigen::Vector3d(0.3, 0.7, 1.2));
    }
    // 1 dBW: variance 10^0.1 = 1.2589 per axis, 6000 draws: within 5 %.
    EXPECT_NEAR(sumSq / 6000.0, 1.2589254117941673, 0.063);
    // S at t = 0 is Lambda (Theta - Theta0) = -5 * target.
    EXPECT_NEAR(r.rows.front().s(2), -6.0, 1e-6);
}

TEST(Reproducibility, SameSeedSameConfigGivesByteIdenticalTrajectory) {
    const SilConfig c = defaultConfig();
    const fs::path a = tempDir("a"), b = tempDir("b");
    writeRunOutputs(a, c, runSil(c));
    writeRunOutputs(b, c, runSil(c));
    const std::string ta = slurp(a / "trajectory.csv");
    EXPECT_GT(ta.size(), 1'000'000u);
    EXPECT_EQ(ta, slurp(b / "trajectory.csv"));
    SilConfig other = c;
    other.seed = 2;
    const fs::path o = tempDir("o");
    writeRunOutputs(o, other, runSil(other));
    EXPECT_NE(ta, slurp(o / "trajectory.csv"));
}

TEST(Reproducibility, ConfigJsonFedBackReproducesTheRun) {
    SilConfig c = defaultConfig();
    c.controller().kind = fsmc::control::ControllerKind::Smc;
    c.seed = 77;
    c.noiseDbw = -3.5;
    c.controller().switching = fsmc::control::Switching::Sign;
    c.duration = 3.0;
    c.plant.inertia = {0.017, 0.021, 0.035};
    c.plant.jxz = 0.001;
    const fs::path a = tempDir("cfg_a"), b = tempDir("cfg_b");
    writeRunOutputs(a, c, runSil(c));
    const SilConfig blank;  // every value comes from the file
    const SilConfig back = fromJson(nlohmann::json::parse(slurp(a / "config.json")), blank);
    writeRunOutputs(b, back, runSil(back));
    EXPECT_EQ(slurp(a / "config.json"), slurp(b / "config.json"));
    EXPECT_EQ(slurp(a / "trajectory.csv"), slurp(b / "trajectory.csv"));
}

TEST(Config, HasEveryDocumentedKey) {
    const nlohmann::json j = toJson(defaultConfig());
    for (const char* k : {"dt", "substeps", "inertia", "plant_inertia", "plant_jxz", "lambda", "epsilon",
                          "delta", "switching", "controller", "eta_const", "fuzzy", "target", "noise_dbw",
                          "seed", "numeric"}) {
        EXPECT_TRUE(j.contains(k)) << k;
    }
    for (const char* k : {"s_gain", "sdot_gain", "centres", "conjunction"}) EXPECT_TRUE(j["fuzzy"].contains(k)) << k;
    EXPECT_EQ(j["fuzzy"]["centres"].size(), 9u);
    EXPECT_EQ(j["numeric"], "float");
    SilConfig off = defaultConfig();
    off.noiseDbw.reset();
    EXPECT_TRUE(toJson(off)["noise_dbw"].is_null());
    EXPECT_FALSE(fromJson(toJson(off)).noiseDbw.has_value());
}

void expectRejected(const std::string& text, const std::string& needle) {
    try {
        (void)fromJson(nlohmann::json::parse(text));
        ADD_FAILURE() << "accepted: " << text;
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
}

TEST(Config, RejectsBadInputWithTheKeyNamed) {
    expectRejected(R"({"dtt": 0.001})", "unknown key 'dtt'");
    expectRejected(R"({"fuzzy": {"centers": []}})", "unknown key 'centers'");
    expectRejected(R"({"dt": "fast"})", "'dt' must be a number");
    expectRejected(R"({"dt": 0})", "'dt'");
    expectRejected(R"({"lambda": [5, 5]})", "'lambda' must be an array of 3");
    expectRejected(R"({"lambda": [5, -1, 5]})", "'lambda'");
    expectRejected(R"({"controller": "lqr"})", "'controller'");
    expectRejected(R"({"switching": "sat"})", "'switching'");
    expectRejected(R"({"target": [0, 1.5707963, 0]})", "pitch target");
    expectRejected(R"({"plant_jxz": 1.0})", "plant_jxz");
    expectRejected(R"({"seed": -1})", "'seed'");
    expectRejected(R"({"substeps": 2.5})", "'substeps'");
    expectRejected(R"({"fuzzy": {"centres": [1,2,3,4,5,6,7,8]}})", "'fuzzy.centres' must be an array of 9");
    expectRejected(R"([1, 2])", "object");
}

TEST(Setpoints, ConfigReadsWritesAndChecksTheSchedule) {
    const SilConfig c = fromJson(nlohmann::json::parse(R"({"setpoints": [[2.5, 0.1, -0.2, 3.0], [4, 0, 0, 0]]})"));
    ASSERT_EQ(c.setpoints.size(), 2u);
    EXPECT_EQ(c.setpoints[0], (TimedTarget{2.5, {0.1, -0.2, 3.0}}));
    EXPECT_EQ(fromJson(toJson(c)).setpoints, c.setpoints);
    EXPECT_TRUE(defaultConfig().setpoints.empty());
    expectRejected(R"({"setpoints": [[0, 0, 0, 0]]})", "'setpoints[0]' must take effect at a time t with 0 < t < duration");
    expectRejected(R"({"setpoints": [[10, 0, 0, 0]]})", "'setpoints[0]' must take effect");
    expectRejected(R"({"setpoints": [[3, 0, 0, 0], [3, 0.1, 0, 0]]})", "'setpoints[1]' must come after");
    expectRejected(R"({"setpoints": [[3, 0, 1.4, 0]]})", "'setpoints[0]': the pitch target must lie strictly inside +-pitch_limit");
    expectRejected(R"({"setpoints": [[3, 0, 0, 3.2]]})", "'setpoints[0]': the bank and heading targets must lie in [-pi, pi]");
    expectRejected(R"({"setpoints": [[3, 0, 0]]})", "'setpoints[0]' must be an array of 4 numbers");
    expectRejected(R"({"transport": "can", "protocol": "dronecan", "dt": 0.002, "dronecan": {"node_id": 127},
                       "setpoints": [[1, 0, 0, 0]]})",
                   "'setpoints' come from DroneCAN node 127");
    expectRejected(R"({"setpoints": {"t": 3}})", "'setpoints' must be a list of [t, phi, theta, psi] setpoints");
}

// One actuator authority for every law: actuators "airframe" and "motors" hold the moments to what
// the mixer's four rotors give at hover; an explicit moment_limit then contradicts them.
TEST(Config, TheAirframesLimitsAndWhatContradictsThem) {
    SilConfig c = fromJson(nlohmann::json::parse(R"({"actuators": "airframe"})"));
    EXPECT_EQ(c.fc.actuators, fsmc::node::Actuators::Airframe);
    const auto limit = fsmc::node::momentLimitsInForce(c.fc);
    EXPECT_NEAR(limit[0], 1.7336, 1e-4);
    EXPECT_NEAR(limit[2], 0.15691, 1e-5);
    EXPECT_EQ(fsmc::node::momentLimitsInForce(defaultConfig().fc), defaultConfig().fc.momentLimit);
    expectRejected(R"({"actuators": "airframe", "moment_limit": [1, 1, 1]})",
                   "'moment_limit' applies with 'actuators' \"moments\" only: with \"airframe\" the limits are the "
                   "airframe's at hover, from 'mixer.*' (1.7336, 1.7336, 0.15691 N m)");
    expectRejected(R"({"actuators": "motors", "moment_limit": [1, 1, 1]})", "with \"motors\" the limits");
    expectRejected(R"({"actuators": "rotors"})", R"('actuators' must be "moments", "airframe" or "motors")");
    expectRejected(R"({"pid": {"moment_limit": [1, 1, 1]}})", "unknown key 'moment_limit' in 'pid'");
    // A lighter arm: the authority follows the mixer.
    c = fromJson(nlohmann::json::parse(R"({"actuators": "airframe", "mixer": {"arm_length": 0.2}})"));
    EXPECT_NEAR(fsmc::node::momentLimitsInForce(c.fc)[0], 1.7336 * 0.2 / 0.25, 1e-4);
}

// --print-config's "in_force" comes back as it went out; an edited one is refused.
TEST(Config, InForceIsReadOnly) {
    const SilConfig c = fromJson(nlohmann::json::parse(R"({"actuators": "airframe"})"));
    const nlohmann::json printed = toJsonWithInForce(c);
    EXPECT_EQ(printed["in_force"]["actuator_limits"]["source"], "airframe");
    EXPECT_NEAR(printed["in_force"]["actuator_limits"]["moment_limit"][2].get<double>(), 0.15691, 1e-5);
    EXPECT_EQ(toJson(fromJson(printed)), toJson(c));
    nlohmann::json edited = printed;
    edited["in_force"]["actuator_limits"]["moment_limit"][2] = 1.0;
    try {
        (void)fromJson(edited);
        ADD_FAILURE() << "an edited in_force was accepted";
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("'in_force' is what the rest of the configuration gives (read-only)"),
                  std::string::npos)
            << e.what();
    }
    EXPECT_EQ(toJsonWithInForce(defaultConfig())["in_force"]["actuator_limits"]["source"], "moment_limit");
}

TEST(Config, PartialFilesOverrideOnlyWhatTheyName) {
    const SilConfig c = fromJson(nlohmann::json::parse(R"({"seed": 9, "fuzzy": {"conjunction": "min"}})"));
    EXPECT_EQ(c.seed, 9u);
    EXPECT_EQ(c.controller().fuzzy.conjunction, fsmc::control::Conjunction::Min);
    EXPECT_EQ(c.controller().fuzzy.centres, defaultConfig().controller().fuzzy.centres);
    EXPECT_EQ(c.controller().target, defaultConfig().controller().target);
}

TEST(Metrics, SettlingIsTheLastExitFromTheBand) {
    std::vector<TrajectoryRow> rows(5);
    const double errs[5] = {0.1, 0.001, 0.03, 0.001, 0.001};  // band for target 1 is 0.02
    for (int k = 0; k < 5; ++k) {
        rows[k].t = k;
        rows[k].ref = Eigen::Vector3d(1, 1, 1);
        rows[k].euler = Eigen::Vector3d(1 + errs[k], 1, 1.5);
        rows[k].cmd = Eigen::Vector3d(k % 2, 0, 0);
    }
    const RunMetrics m = computeMetrics(rows);
    EXPECT_EQ(*m.axes[0].settlingTime, 3.0);  // outside last at t = 2, so settled from t = 3
    EXPECT_EQ(*m.axes[1].settlingTime, 0.0);
    EXPECT_FALSE(m.axes[2].settlingTime.has_value());
    EXPECT_EQ(m.axes[0].momentTotalVariation, 4.0);
    EXPECT_EQ(m.axes[0].peakMoment, 1.0);
}

// An error must be seen inside its band for kSettleHold (1 s) before the end to count as settled.
TEST(Metrics, SettlingMustHoldBeforeTheEnd) {
    std::vector<TrajectoryRow> rows(30);  // 3 s at 0.1 s: the run ends at 3.0
    for (int k = 0; k < 30; ++k) {
        rows[k].t = 0.1 * k;
        rows[k].ref = Eigen::Vector3d(1, 1, 1);
        // phi enters its 0.02 band at 2.0 s (exactly 1 s before the end), theta at 2.1 s.
        rows[k].euler = Eigen::Vector3d(k < 20 ? 1.1 : 1.0, k < 21 ? 1.1 : 1.0, 1.0);
        rows[k].cmd = Eigen::Vector3d::Zero();
    }
    const RunMetrics m = computeMetrics(rows);
    ASSERT_TRUE(m.axes[0].settlingTime.has_value());
    EXPECT_NEAR(*m.axes[0].settlingTime, 2.0, 1e-12);
    EXPECT_FALSE(m.axes[1].settlingTime.has_value());  // 0.9 s inside at the end: not seen to stay
    EXPECT_FALSE(m.axes[1].rmsErrorAfterSettling.has_value());
    EXPECT_EQ(*m.axes[2].settlingTime, 0.0);
    EXPECT_EQ(kSettleHold, 1.0);
}

// The frame-free errors (metrics.hpp): the tilt between the thrust axes, the heading about it.
TEST(Metrics, TiltAndYawErrorsSplitTheAttitudeErrorAtTheThrustAxis) {
    using V = Eigen::Vector3d;
    auto near = [](const TiltYaw& e, double tilt, double yaw) {
        EXPECT_NEAR(e.tilt, tilt, 1e-12);
        EXPECT_NEAR(e.yaw, yaw, 1e-12);
    };
    near(tiltYawError(V(0.3, 0.7, 1.2), V(0.3, 0.7, 1.2)), 0.0, 0.0);
    near(tiltYawError(V(0, 0, 0.3), V(0, 0, 0)), 0.0, 0.3);     // heading only: measured - target
    near(tiltYawError(V(0, 0, -3.0), V(0, 0, 3.0)), 0.0, 2 * M_PI - 6.0);  // the short way across pi
    near(tiltYawError(V(0.2, 0, 0), V(0, 0, 0)), 0.2, 0.0);     // roll only
    near(tiltYawError(V(0, -0.4, 0), V(0, 0, 0)), 0.4, 0.0);    // pitch only
    // The initial error of the paper's step: cos(tilt) = cos(phi0) cos(theta0).
    EXPECT_NEAR(tiltYawError(V::Zero(), V(0.3, 0.7, 1.2)).tilt, std::acos(std::cos(0.3) * std::cos(0.7)), 1e-12);
    // The target turned about its own thrust axis by 0.01 rad: no tilt, a 0.01 rad yaw error, and
    // an Euler phi error beyond phi0's +-6 mrad band (the ruler a thrust-axis-first law fails).
    const Eigen::Quaterniond qd = Eigen::AngleAxisd(1.2, V::UnitZ()) * Eigen::AngleAxisd(0.7, V::UnitY()) *
                                  Eigen::AngleAxisd(0.3, V::UnitX());
    const Eigen::Matrix3d turned = (qd * Eigen::AngleAxisd(0.01, V::UnitZ())).toRotationMatrix();
    const V euler(std::atan2(turned(2, 1), turned(2, 2)), -std::asin(turned(2, 0)), std::atan2(turned(1, 0), turned(0, 0)));
    near(tiltYawError(euler, V(0.3, 0.7, 1.2)), 0.0, 0.01);
    EXPECT_GT(std::abs(euler(0) - 0.3), bandHalfWidth(0.3));
    // Tilted about a body axis perpendicular to the thrust axis: tilt only.
    const Eigen::Matrix3d rolled = (qd * Eigen::AngleAxisd(0.05, V::UnitX())).toRotationMatrix();
    const V e2(std::atan2(rolled(2, 1), rolled(2, 2)), -std::asin(rolled(2, 0)), std::atan2(rolled(1, 0), rolled(0, 0)));
    near(tiltYawError(e2, V(0.3, 0.7, 1.2)), 0.05, 0.0);
}

TEST(Metrics, TiltAndYawSettleInTheirOwnBands) {
    // Level target, from a 0.1 rad roll and 0.2 rad heading error: bands 2e-3 and 4e-3 rad. The
    // roll decays first (inside from t = 0.5), the heading at t = 1.2.
    std::vector<TrajectoryRow> rows(40);
    for (int k = 0; k < 40; ++k) {
        rows[k].t = 0.1 * k;
        rows[k].ref = Eigen::Vector3d::Zero();
        rows[k].euler = Eigen::Vector3d(k < 5 ? 0.1 : 0.001, 0.0, k < 12 ? 0.2 : -0.003);
        rows[k].cmd = Eigen::Vector3d::Zero();
    }
    const RunMetrics m = computeMetrics(rows);
    EXPECT_NEAR(m.tilt.initial, 0.1, 1e-12);
    EXPECT_NEAR(m.tilt.band, 2e-3, 1e-15);
    EXPECT_NEAR(*m.tilt.settlingTime, 0.5, 1e-12);
    EXPECT_NEAR(m.yaw.initial, 0.2, 1e-12);
    EXPECT_NEAR(m.yaw.band, 4e-3, 1e-15);
    EXPECT_NEAR(*m.yaw.settlingTime, 1.2, 1e-12);
    EXPECT_NEAR(m.yaw.finalError, -0.003, 1e-9);
    EXPECT_NEAR(*m.yaw.rmsAfterSettling, 0.003, 1e-9);
    EXPECT_NEAR(m.tilt.peak, 0.1, 1e-12);
}

TEST(Metrics, RmsAfterSettlingCountsTheRowsFromTheSettlingTimeOn) {
    std::vector<TrajectoryRow> rows(6);
    const double errs[6] = {0.1, 0.03, 0.01, -0.01, 0.01, 0.0};  // band for target 1 is 0.02
    for (int k = 0; k < 6; ++k) {
        rows[k].t = 0.5 * k;
        rows[k].ref = Eigen::Vector3d(1, 1, 1);
        rows[k].euler = Eigen::Vector3d(1 + errs[k], 1, 1.5);
        rows[k].cmd = Eigen::Vector3d::Zero();
    }
    const RunMetrics m = computeMetrics(rows);
    ASSERT_EQ(*m.axes[0].settlingTime, 1.0);
    EXPECT_NEAR(*m.axes[0].rmsErrorAfterSettling, std::sqrt(3e-4 / 4.0), 1e-15);  // 0.01, -0.01, 0.01, 0
    EXPECT_EQ(*m.axes[1].rmsErrorAfterSettling, 0.0);
    EXPECT_FALSE(m.axes[2].rmsErrorAfterSettling.has_value());  // never settled
    EXPECT_EQ(*m.axes[0].momentHfShare, 0.0);                  // a constant moment
    EXPECT_FALSE(m.axes[2].momentHfShare.has_value());
}

TEST(Metrics, HfShareIsThePowerAboveFiftyHertz) {
    // 1 s at 1,024 Hz: 10 Hz of amplitude 1 plus 100 Hz of amplitude 0.1 on a 0.3 offset: the
    // 100 Hz line has 1 % of the 10 Hz line's power, so 0.01 / 1.01 of the whole.
    const double dt = 1.0 / 1024.0;
    std::vector<double> x(1024);
    for (std::size_t k = 0; k < x.size(); ++k) {
        const double t = dt * static_cast<double>(k);
        x[k] = 0.3 + std::sin(2 * M_PI * 10 * t) + 0.1 * std::sin(2 * M_PI * 100 * t);
    }
    EXPECT_NEAR(powerShareAbove(x, dt, 50.0), 0.01 / 1.01, 1e-12);
    EXPECT_NEAR(powerShareAbove(x, dt, 5.0), 1.0, 1e-12);      // both lines above 5 Hz
    EXPECT_NEAR(powerShareAbove(x, dt, 100.0), 0.0, 1e-12);    // the 100 Hz bin is not above 100 Hz
    // 1,000 samples (padded to 1,024): no whole periods, so the 10 Hz line leaks a little above
    // 50 Hz (measured 1.18 % against 0.99 %).
    x.resize(1000);
    EXPECT_NEAR(powerShareAbove(x, dt, 50.0), 0.01 / 1.01, 3e-3);
    // A sign flip every tick (the worst chattering, 500 Hz) is all high frequency.
    std::vector<double> flip(501);
    for (std::size_t k = 0; k < flip.size(); ++k) flip[k] = (k % 2 == 0) ? 0.2 : -0.2;
    EXPECT_GT(powerShareAbove(flip, 1e-3, 50.0), 0.99);
    EXPECT_EQ(powerShareAbove(std::vector<double>(7, 2.0), 1e-3, 50.0), 0.0);
    EXPECT_EQ(powerShareAbove({1.0}, 1e-3, 50.0), 0.0);
}

TEST(Metrics, ThePaperRunsMomentsHaveLittlePowerAboveFiftyHertz) {
    // After settling, the FSMC without noise holds a slowly varying moment (0.05-0.75 % of its
    // power above 50 Hz); the paper's white noise (1 dBW) puts 4-6 % there (measured).
    SilConfig c = defaultConfig();
    c.noiseDbw.reset();
    const RunMetrics quiet = computeMetrics(runSil(c).rows);
    c.noiseDbw = 1.0;
    const RunMetrics noisy = computeMetrics(runSil(c).rows);
    for (std::size_t a = 0; a < 3; ++a) {
        std::printf("axis %zu: HF share after settling %.3g without noise, %.3g at 1 dBW\n", a,
                    *quiet.axes[a].momentHfShare, *noisy.axes[a].momentHfShare);
        EXPECT_LT(*quiet.axes[a].momentHfShare, 0.01) << a;
        EXPECT_GT(*noisy.axes[a].momentHfShare, 0.03) << a;
        EXPECT_GT(*noisy.axes[a].momentHfShare, 5.0 * *quiet.axes[a].momentHfShare) << a;
    }
}

}  // namespace
