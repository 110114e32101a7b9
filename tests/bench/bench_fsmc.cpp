// Google Benchmark: one controller step, one attitude-estimator update, one loop tick over the virtual bus, one plant step, and the
// whole 10 s paper scenario at 1 kHz. Run with tools/bench; the figures go into the README.
#include "fsmc/control/sliding_mode.hpp"
#include "fsmc/estimation/attitude_estimator.hpp"
#include "fsmc/hal/host/sim_io.hpp"
#include "fsmc/hal/host/virtual_can_bus.hpp"
#include "fsmc/loop/attitude_loop.hpp"
#include "fsmc/math/q16.hpp"
#include "fsmc/sim/noise.hpp"
#include "fsmc/sim/plant.hpp"
#include "fsmc/sim/sil_config.hpp"
#include "fsmc/sim/sil_runner.hpp"

#include <benchmark/benchmark.h>

namespace {

using namespace fsmc;

template <class T>
math::Vec3<T> v3(double a, double b, double c) {
    return math::Vec3<T>(static_cast<T>(a), static_cast<T>(b), static_cast<T>(c));
}

template <class T>
control::SmcParams<T> params() {
    control::SmcParams<T> p{};
    p.inertia = v3<T>(0.0144, 0.0254, 0.0312);
    p.lambda = v3<T>(5, 5, 5);
    p.epsilon = v3<T>(0.5, 0.5, 0.5);
    p.delta = static_cast<T>(0.1);
    p.switching = control::Switching::Tanh;
    p.dt = static_cast<T>(1e-3);
    p.sdotFilterTau = static_cast<T>(0.02);
    p.pitchLimit = static_cast<T>(1.396);
    return p;
}

template <class T>
control::FuzzyParams<T> fuzzy() {
    control::FuzzyParams<T> f{};
    f.sGain = v3<T>(4, 4, 4);
    f.sdotGain = v3<T>(1, 1, 1);
    const double c[9] = {6, 4, 2, 1, 0, -1, -2, -4, -6};
    for (std::size_t i = 0; i < 9; ++i) f.centres[i] = static_cast<T>(c[i]);
    return f;
}

// A precomputed, slowly varying trajectory so every numeric type sees the same inputs and the
// conversion of the inputs is not timed.
template <class T>
struct Inputs {
    std::vector<math::Vec3<T>> euler, omega;
    Inputs() {
        for (int k = 0; k < 1000; ++k) {
            const double t = k * 1e-3;
            euler.push_back(v3<T>(0.3 * t, 0.7 * 0.3 * t, 1.2 * 0.3 * t));
            omega.push_back(v3<T>(t, 0.7 * t, 1.2 * t));
        }
    }
};

/// The bound of each controller under test: the fuzzy mechanism, or the paper's constant 0.05.
template <class T>
control::FuzzyBound<T> boundFor(const control::FuzzySmc<T>*) {
    return control::FuzzyBound<T>(fuzzy<T>());
}
template <class T>
control::ConstantBound<T> boundFor(const control::Smc<T>*) {
    return control::ConstantBound<T>(v3<T>(0.05, 0.05, 0.05));
}

/// One controller update on a precomputed trajectory.
template <class Controller>
void BM_Update(benchmark::State& st) {
    using T = typename Controller::Scalar;
    const Inputs<T> in;
    Controller ctl(params<T>(), boundFor(static_cast<const Controller*>(nullptr)));
    ctl.setTarget(v3<T>(0.3, 0.7, 1.2));
    std::size_t k = 0;
    for (auto _ : st) {
        const auto& o = ctl.update(in.euler[k], in.omega[k]);
        benchmark::DoNotOptimize(o.moment.data());
        k = (k + 1) % in.euler.size();
    }
}
BENCHMARK(BM_Update<control::FuzzySmc<float>>)->Name("BM_FuzzySmcUpdate/float");
BENCHMARK(BM_Update<control::FuzzySmc<Q16>>)->Name("BM_FuzzySmcUpdate/q16");
BENCHMARK(BM_Update<control::Smc<float>>)->Name("BM_SmcUpdate/float");
BENCHMARK(BM_Update<control::Smc<Q16>>)->Name("BM_SmcUpdate/q16");

// One attitude-estimator update (issue 24): updateImu from the HAL's float arrays (the conversion
// into T, the fault checks, both corrections, the bias, the integration, the Euler angles and the
// gyro low-pass), aligned, the magnetometer's heading error held; one updateMag per 10 samples.
template <class T>
void BM_EstimatorUpdateImu(benchmark::State& st) {
    estimation::EstimatorConfig c;
    c.align = false;
    c.initialAttitude = {0.1, -0.05, 0.3};
    estimation::AttitudeEstimator<T> e(c, 1e-3);
    std::array<float, 3> g{0.01f, -0.02f, 0.03f}, a{0.5f, -1.0f, -9.7f};
    const std::array<float, 3> m{0.25f, 0.01f, 0.43f};
    std::uint32_t n = 0;
    for (auto _ : st) {
        g[0] = (n & 1u) != 0 ? 0.011f : 0.009f;  // never stuck
        if (++n % 10 == 0) e.updateMag(m);
        e.updateImu(g, a);
        benchmark::DoNotOptimize(e.output().euler);
    }
}
BENCHMARK(BM_EstimatorUpdateImu<float>)->Name("BM_EstimatorUpdateImu/float");
BENCHMARK(BM_EstimatorUpdateImu<Q16>)->Name("BM_EstimatorUpdateImu/q16");

// One loop tick: float sample in (converted at the HAL boundary), controller, encode, bus.
template <class T>
void BM_LoopTick(benchmark::State& st) {
    hal::host::SimClock clock;
    hal::host::VirtualCanNetwork net(&clock);
    auto* fc = net.attach();
    auto* act = net.attach();
    hal::host::SimAttitudeSensor sensor;
    control::FuzzySmc<T> ctl(params<T>(), control::FuzzyBound<T>(fuzzy<T>()));
    ctl.setTarget(v3<T>(0.3, 0.7, 1.2));
    loop::AttitudeLoop<control::FuzzySmc<T>> lp(loop::LoopConfig{}, sensor, *fc, clock, ctl);
    hal::CanFrame f;
    int k = 0;
    for (auto _ : st) {
        const float t = static_cast<float>(k % 1000) * 1e-3f;
        sensor.publish(hal::AttitudeSample{0.3f * t, 0.21f * t, 0.36f * t, t, 0.7f * t, 1.2f * t, 0});
        lp.tick();
        while (act->receive(f) == hal::IoResult::Done) benchmark::DoNotOptimize(f);
        ++k;
    }
}
BENCHMARK(BM_LoopTick<float>)->Name("BM_LoopTick/float");
BENCHMARK(BM_LoopTick<Q16>)->Name("BM_LoopTick/q16");

void BM_PlantStepRk4(benchmark::State& st) {
    sim::Plant plant(sim::PlantParams{});
    const int substeps = static_cast<int>(st.range(0));
    const Eigen::Vector3d u(0.01, -0.02, 0.005), d(0.1, 0.2, -0.3);
    // Back to rest after every simulated second: held moments spin the airframe up without
    // bound, and angles of thousands of radians would time libm's slow range reduction instead
    // of the plant (the paper's angles stay within 2 rad).
    int k = 0;
    for (auto _ : st) {
        if (++k == 1000) {
            k = 0;
            plant.setState(sim::Vector6d::Zero());
        }
        plant.step(1e-3, substeps, u, d);
        benchmark::DoNotOptimize(plant.state().data());
    }
}
BENCHMARK(BM_PlantStepRk4)->Arg(1)->Arg(4);

void BM_Disturbance(benchmark::State& st) {
    sim::DisturbanceGenerator g(1, 1.0);
    for (auto _ : st) benchmark::DoNotOptimize(g.next());
}
BENCHMARK(BM_Disturbance);

// The whole paper scenario: 10 s at 1 kHz, FSMC or SMC, 1 dBW noise, rows not kept (no file output).
void BM_PaperRun(benchmark::State& st) {
    sim::SilConfig c = sim::defaultConfig();
    c.controller().kind = st.range(0) == 0 ? control::ControllerKind::Fsmc : control::ControllerKind::Smc;
    c.substeps = static_cast<int>(st.range(1));
    c.numeric = st.range(2) == 0 ? sim::Numeric::Float : sim::Numeric::Q16;
    for (auto _ : st) {
        const sim::SilResult r = sim::runSil(c, false);
        benchmark::DoNotOptimize(r.loopStatus.ticks);
    }
    st.counters["realtime_factor"] =
        benchmark::Counter(c.duration * static_cast<double>(st.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_PaperRun)
    ->ArgNames({"smc", "substeps", "q16"})
    ->Args({0, 1, 0})
    ->Args({0, 1, 1})
    ->Args({1, 1, 0})
    ->Args({1, 1, 1})
    ->Args({0, 4, 0})
    ->Unit(benchmark::kMillisecond);

// The same with the trajectory kept in memory, as fsmc-sil does before writing it.
void BM_PaperRunKeepRows(benchmark::State& st) {
    const sim::SilConfig c = sim::defaultConfig();
    for (auto _ : st) {
        const sim::SilResult r = sim::runSil(c, true);
        benchmark::DoNotOptimize(r.rows.data());
    }
}
BENCHMARK(BM_PaperRunKeepRows)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
