// The in-process runs with sensors imu: the FC flies its estimator's attitude, made from the
// vehicle's sensor models (docs/sensors.md). The ideal IMU (imu.errors false) flies the paper's
// scenario as the truth does, within the gyro filter's lag; with the datasheet errors the estimate
// converges and its tilt error sits at the accelerometer bias's floor; the rows carry the estimate.
#include "fsmc/sim/metrics.hpp"
#include "fsmc/sim/run_outputs.hpp"
#include "fsmc/sim/sil_config.hpp"
#include "fsmc/sim/sil_runner.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

namespace {

using namespace fsmc::sim;
namespace fs = std::filesystem;

SilConfig imuConfig(bool errors) {
    SilConfig c = defaultConfig();
    c.fc.sensors = fsmc::node::SensorSource::Imu;
    c.imu.errors = errors;
    return c;
}

SilConfig dronecan(SilConfig c) {
    c.protocol = Protocol::Dronecan;
    c.transport = Transport::Can;
    // One RawIMU per tick at 250 Hz: the FC's estimator steps once per tick (the bus takes
    // RawIMU at 500 Hz only above its 60 % rule).
    c.fc.controller.dt = 0.004;
    return c;
}

double maxEulerDifference(const SilResult& a, const SilResult& b) {
    double m = 0.0;
    const std::size_t n = std::min(a.rows.size(), b.rows.size());
    for (std::size_t k = 0; k < n; ++k) m = std::max(m, (a.rows[k].euler - b.rows[k].euler).cwiseAbs().maxCoeff());
    return m;
}

void expectLikeTheTruth(const SilConfig& state, const SilConfig& imu) {
    const SilResult truth = runSil(state);
    const SilResult est = runSil(imu);
    ASSERT_EQ(truth.rows.size(), est.rows.size());
    // The gyro's 40 Hz low-pass and the 0.1 s alignment (no command while aligning) delay the
    // paper's large initial response: the two flights differ by up to 0.07 rad on the way (0.068
    // measured) and end within 2 mrad of the target.
    EXPECT_LT(maxEulerDifference(truth, est), 0.1);
    EXPECT_GT(maxEulerDifference(truth, est), 1e-4);  // not the same flight: the estimate flew it
    const RunMetrics mt = computeMetrics(truth.rows), me = computeMetrics(est.rows);
    for (std::size_t a = 0; a < 3; ++a) {
        EXPECT_LT(std::abs(me.axes[a].finalError), 2e-3) << a;
        ASSERT_TRUE(me.axes[a].settlingTime.has_value()) << a;
        EXPECT_NEAR(*me.axes[a].settlingTime, *mt.axes[a].settlingTime, 0.25) << a;
    }
    const EstimatorMetrics e = estimatorMetrics(est.rows);
    EXPECT_EQ(e.rows, est.rows.size());
    ASSERT_TRUE(e.convergeS.has_value());
    EXPECT_LT(*e.convergeS, 0.2);
    EXPECT_LT(e.tiltMax, 3e-3);     // the ideal IMU: the filter's own error only
    EXPECT_LT(e.headingMax, 3e-3);
    EXPECT_EQ(e.finalTrueBias, Eigen::Vector3d::Zero());
    EXPECT_LT(e.finalBiasEstimate.norm(), 1e-3);
    // While the estimator aligns the loop has no sample: the first 0.1 s (estimator.align_time).
    EXPECT_GT(est.loopStatus.sensorMisses, 0u);
    EXPECT_LT(est.loopStatus.sensorMisses, static_cast<std::uint64_t>(0.15 / imu.dt()));
    EXPECT_EQ(truth.loopStatus.sensorMisses, 0u);
}

TEST(SilImu, IdealImuOnTheHalTransportFliesLikeTheTruth) {
    SilConfig state = defaultConfig();
    expectLikeTheTruth(state, imuConfig(false));
}

TEST(SilImu, IdealImuOnDronecanFliesLikeTheTruth) {
    expectLikeTheTruth(dronecan(defaultConfig()), dronecan(imuConfig(false)));
}

TEST(SilImu, WithTheDatasheetErrorsTheEstimateConvergesToTheAccelerometerBiasFloor) {
    const SilConfig c = imuConfig(true);
    const SilResult r = runSil(c);
    const EstimatorMetrics e = estimatorMetrics(r.rows);
    ASSERT_TRUE(e.convergeS.has_value());
    EXPECT_LT(*e.convergeS, 1.0);
    // The accelerometer's bias (0.1, -0.1) m/s^2 horizontal tilts the estimate by about
    // |b_h| / g = 0.0144 rad, which the complementary filter cannot tell from gravity.
    ASSERT_TRUE(e.tiltRmsAfterConvergence.has_value());
    EXPECT_GT(*e.tiltRmsAfterConvergence, 0.008);
    EXPECT_LT(*e.tiltRmsAfterConvergence, 0.017453);
    ASSERT_TRUE(e.headingRmsAfterConvergence.has_value());
    EXPECT_LT(*e.headingRmsAfterConvergence, 0.06);
    // The bias estimate has learnt part of the gyro's bias (0.5, -0.3, 0.2 dps and its walk).
    EXPECT_LT((e.finalBiasEstimate - e.finalTrueBias).norm(), 0.75 * e.finalTrueBias.norm());
    EXPECT_GT(e.finalTrueBias.norm(), 0.008);
    // The loop flew it: no miss after the alignment, and the vehicle published every sample.
    EXPECT_LT(r.loopStatus.sensorMisses, 150u);
    EXPECT_EQ(r.vehicle.imuSamples, static_cast<std::uint64_t>(tickCount(c)));
    EXPECT_EQ(r.vehicle.magSamples, 1000u);  // 100 Hz for 10 s
}

TEST(SilImu, TheSameSeedFliesTheSameRunAndAnotherSeedAnother) {
    SilConfig c = imuConfig(true);
    c.duration = 1.0;
    const SilResult a = runSil(c), b = runSil(c);
    ASSERT_EQ(a.rows.size(), b.rows.size());
    for (std::size_t k = 0; k < a.rows.size(); ++k) {
        ASSERT_EQ(a.rows[k].euler, b.rows[k].euler) << k;
        ASSERT_EQ(a.rows[k].estEuler, b.rows[k].estEuler) << k;
    }
    c.seed = 2;
    const SilResult d = runSil(c);
    EXPECT_NE(a.rows.back().estEuler, d.rows.back().estEuler);
}

TEST(SilImu, TheEstimateColumnsInTrajectoryCsv) {
    SilConfig c = imuConfig(false);
    c.duration = 0.2;
    const fs::path d = fs::temp_directory_path() / ("fsmc_test_sil_imu_" + std::to_string(::getpid()));
    writeRunOutputs(d, c, runSil(c));
    std::ifstream f(d / "trajectory.csv");
    std::string header, row;
    std::getline(f, header);
    std::getline(f, row);
    EXPECT_NE(header.find(",d3,phi_est,theta_est,psi_est,bp_est,bq_est,br_est"), std::string::npos) << header;
    const auto cells = [](const std::string& s) { return std::count(s.begin(), s.end(), ',') + 1; };
    EXPECT_EQ(cells(header), 34);
    EXPECT_EQ(cells(row), 34);
    std::stringstream summary;
    summary << std::ifstream(d / "summary.json").rdbuf();
    EXPECT_NE(summary.str().find("\"converge_s\""), std::string::npos);
    // With sensors state: no such column, no estimator block.
    c.fc.sensors = fsmc::node::SensorSource::State;
    writeRunOutputs(d, c, runSil(c));
    std::ifstream g(d / "trajectory.csv");
    std::getline(g, header);
    EXPECT_EQ(header.find("phi_est"), std::string::npos);
    std::stringstream s2;
    s2 << std::ifstream(d / "summary.json").rdbuf();
    EXPECT_EQ(s2.str().find("\"estimator\""), std::string::npos);
    fs::remove_all(d);
}

TEST(SilImu, EstimatorMetricsConvergence) {
    // A synthetic run: the estimate 2° off in roll until 0.5 s, then 0.5° off; 2 s at 1 kHz.
    std::vector<TrajectoryRow> rows;
    for (int k = 0; k < 2000; ++k) {
        TrajectoryRow r;
        r.rates = r.ref = r.s = r.sdot = r.eta = r.cmd = r.applied = r.d = Eigen::Vector3d::Zero();
        r.t = k * 0.001;
        r.euler = Eigen::Vector3d(0.1, 0.0, 0.3);
        const double off = (r.t < 0.5 ? 2.0 : 0.5) * 0.017453292519943295;
        r.estEuler = r.euler + Eigen::Vector3d(off, 0.0, 0.01);
        r.hasEstimate = true;
        r.estBias = Eigen::Vector3d(0.01, 0.0, 0.0);
        r.gyroBias = Eigen::Vector3d(0.012, 0.0, 0.0);
        rows.push_back(r);
    }
    EstimatorMetrics e = estimatorMetrics(rows);
    ASSERT_TRUE(e.convergeS.has_value());
    EXPECT_NEAR(*e.convergeS, 0.5, 1e-9);
    EXPECT_NEAR(*e.tiltRmsAfterConvergence, 0.5 * 0.017453292519943295, 1e-4);
    EXPECT_NEAR(*e.headingRmsAfterConvergence, 0.01, 1e-3);
    EXPECT_NEAR(e.tiltMax, 2.0 * 0.017453292519943295, 1e-4);
    EXPECT_NEAR((e.finalBiasEstimate - e.finalTrueBias).norm(), 0.002, 1e-12);
    // Below 1° for less than 1 s before the end: not converged.
    rows.resize(1400);
    EXPECT_FALSE(estimatorMetrics(rows).convergeS.has_value());
}

TEST(SilImu, FsmcOverTransportCanIsRefusedUntilItsNodeTakesTheFrames) {
    SilConfig c = imuConfig(true);
    c.transport = Transport::Can;
    EXPECT_THROW(validate(c), std::invalid_argument);
    c.transport = Transport::Hal;
    EXPECT_NO_THROW(validate(c));
}

}  // namespace
