#include "fsmc/sim/board_run.hpp"

#include "fsmc/hal/host/sim_io.hpp"
#include "fsmc/hal/host/virtual_can_bus.hpp"
#include "fsmc/sim/board_run_detail.hpp"
#include "fsmc/sim/bxcan_model.hpp"
#include "fsmc/sim/host_board.hpp"
#include "fsmc/sim/lockstep.hpp"
#include "fsmc/sim/protocol_profile.hpp"
#include "fsmc/sim/vehicle_node.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace fsmc::sim {

namespace board_host {
namespace {
Peripherals* gCurrent = nullptr;
}  // namespace
Peripherals& current() noexcept { return *gCurrent; }
void setCurrent(Peripherals* p) noexcept { gCurrent = p; }
}  // namespace board_host

namespace detail {
namespace {

/// The model's wire: the frames the board puts on the bus, passed on, the time of each kept.
class TimedWire final : public hal::CanBus {
public:
    TimedWire(hal::CanBus& inner, const std::uint64_t& nowUs) noexcept : inner_(inner), now_(nowUs) {}
    hal::IoResult send(const hal::CanFrame& f) noexcept override {
        sentUs_.push_back(now_);
        return inner_.send(f);
    }
    hal::IoResult receive(hal::CanFrame& f) noexcept override { return inner_.receive(f); }
    [[nodiscard]] const hal::BusCounters& counters() const noexcept override { return inner_.counters(); }
    [[nodiscard]] const std::vector<std::uint64_t>& sentUs() const noexcept { return sentUs_; }

private:
    hal::CanBus& inner_;
    const std::uint64_t& now_;
    std::vector<std::uint64_t> sentUs_;
};

/// The board's free-running clock: the harness's time.
class BoardClock final : public hal::Clock {
public:
    explicit BoardClock(const std::uint64_t& nowUs) noexcept : now_(nowUs) {}
    [[nodiscard]] std::uint64_t nowMicros() const noexcept override { return now_; }

private:
    const std::uint64_t& now_;
};

/// Time slices per control period: the model runs frame by frame, the superloop polls between.
constexpr int kSlicesPerPeriod = 40;

}  // namespace

void requireImageConfig(const SilConfig& cfg, const node::FcConfig& image, bool q16) {
    const auto refuse = [](const std::string& what) {
        throw std::invalid_argument("board run: " + what + " (the image flies its compiled-in configuration, board::kFcConfig)");
    };
    if ((cfg.numeric == Numeric::Q16) != q16) refuse("numeric is not the image's");
    if (cfg.transport != Transport::Can) refuse("transport must be \"can\"");
    if (!cfg.setpoints.empty()) refuse("a setpoint schedule needs a ground station, which the board run has not");
    if (cfg.faults.any()) refuse("SIL faults act on the virtual bus; a board run's faults are BoardRunOptions::faults");
    if (!(cfg.fc == image)) refuse("the flight controller's configuration differs from the image's");
}

struct BoardHarness::Impl {
    Impl(const SilConfig& c, const BoardRunOptions& opts, const RunTaps& t, std::size_t interfaces,
         const hal::stm32f4::ClockPlan& p)
        : cfg(c), o(opts), taps(t), n(interfaces), plan(p), clock(nowUs) {
        board_host::setCurrent(&periph);
        for (std::size_t i = 0; i < n; ++i) {
            nets[i] = std::make_unique<hal::host::VirtualCanNetwork>(&simClock);
            vehiclePorts[i] = nets[i]->attach();
            boardPorts[i] = nets[i]->attach();  // no filters: the model's banks are the hardware's
            withProfile(cfg.protocol, [&]<class Profile>(Profile) { (void)vehiclePorts[i]->setFilters(Profile::kVehicleFilters); });
            if (i == 0 && taps.bus) nets[i]->setTap(taps.bus);
        }
        const std::uint32_t pclk1 = plan.pclk1Hz;
        for (std::size_t i = 0; i < n; ++i) wires[i] = std::make_unique<TimedWire>(*boardPorts[i], nowUs);
        models[0] = std::make_unique<BxCanModel>(periph.can1, *wires[0], pclk1);
        if (n == 2) {
            models[1] = std::make_unique<BxCanModel>(periph.can2, *wires[1], pclk1, BxCanModel::Controller::Can2,
                                                     &periph.can1);
        }
        // Two interfaces: the vehicle's nodes on both buses, as the redundant transport has them
        // (every transfer on both, each received once: DronecanVehicleIo over two buses).
        vehicle = std::make_unique<VehicleNode>(cfg, *vehiclePorts[0], nullptr, n == 2 ? vehiclePorts[1] : nullptr);
        vehicle->setCommandTap([this](const hal::CanFrame& f) {
            commandTimesUs.push_back(nowUs);
            if (taps.command) taps.command(f);
        });
        faultDone.assign(o.faults.size(), false);
    }
    ~Impl() { board_host::setCurrent(nullptr); }

    void applyFaults() {
        const double t = static_cast<double>(nowUs) * 1e-6;
        for (std::size_t j = 0; j < o.faults.size(); ++j) {
            const BoardBusFault& f = o.faults[j];
            const auto i = static_cast<std::size_t>(f.interface);
            if (i >= n) throw std::invalid_argument("board run: fault on interface " + std::to_string(f.interface) + ", which this image does not have");
            BxCanModel& m = *models[i];
            const bool in = t >= f.t0 && t < f.t1;
            switch (f.kind) {
                case BoardBusFault::Kind::BitErrors:
                    if (!faultDone[j] && t >= f.t0) {
                        m.injectTransmitBitErrors(f.count);
                        faultDone[j] = true;
                    }
                    break;
                case BoardBusFault::Kind::StuckDominant: m.setStuckDominant(in); break;
                case BoardBusFault::Kind::Disconnected: m.setConnected(!in); break;
            }
        }
    }

    void service(const Irqs& irqs) {
        for (std::size_t i = 0; i < n; ++i) {
            for (int guard = 0; guard < 16; ++guard) {
                const BxCanIrqs p = models[i]->pendingIrqs();
                if (!p.any()) break;
                irqs(i, (p.tx ? BxCanIrq::kTx : 0u) | (p.rx0 ? BxCanIrq::kRx0 : 0u) | (p.rx1 ? BxCanIrq::kRx1 : 0u) |
                            (p.sce ? BxCanIrq::kSce : 0u));
            }
            maxTec[i] = std::max(maxTec[i], models[i]->transmitErrorCounter());
        }
    }

    const SilConfig& cfg;
    BoardRunOptions o;
    RunTaps taps;
    std::size_t n;
    hal::stm32f4::ClockPlan plan;
    board_host::Peripherals periph{};
    hal::host::SimClock simClock;
    std::uint64_t nowUs = 0;
    BoardClock clock;
    std::array<std::unique_ptr<hal::host::VirtualCanNetwork>, 2> nets{};
    std::array<hal::host::VirtualCanPort*, 2> vehiclePorts{};
    std::array<hal::host::VirtualCanPort*, 2> boardPorts{};
    std::array<std::unique_ptr<TimedWire>, 2> wires{};
    std::array<std::unique_ptr<BxCanModel>, 2> models{};
    std::unique_ptr<VehicleNode> vehicle;
    std::vector<bool> faultDone;
    std::array<unsigned, 2> maxTec{};
    std::vector<std::uint64_t> commandTimesUs;
    BoardRunResult result;
    LoopStatusOf status;
    BusCountersOf counters;
};

BoardHarness::BoardHarness(const SilConfig& cfg, const BoardRunOptions& o, const RunTaps& taps, std::size_t interfaces,
                           const hal::stm32f4::ClockPlan& plan)
    : impl_(std::make_unique<Impl>(cfg, o, taps, interfaces, plan)) {}
BoardHarness::~BoardHarness() = default;

hal::stm32f4::ClockResult BoardHarness::clocks() const noexcept {
    const hal::stm32f4::ClockPlan& p = impl_->plan;
    return hal::stm32f4::ClockResult{p.sysclkHz, p.sysclkHz, p.pclk1Hz, p.pclk2Hz, true};
}
const hal::Clock& BoardHarness::nodeClock() const noexcept { return impl_->clock; }
void BoardHarness::requireUp(bool up) const {
    if (!up) throw std::runtime_error("board run: the bxCAN link did not start (a controller stayed in initialisation mode)");
}
void BoardHarness::noteTick(bool withSample, bool failsafe) noexcept {
    ++impl_->result.ticks;
    if (!withSample) ++impl_->result.sampleLessTicks;
    if (failsafe) ++impl_->result.failsafeTicks;
}

void BoardHarness::noteEstimate(const node::EstimateReport& e) noexcept { impl_->vehicle->setEstimate(e); }

void BoardHarness::fly(const Superloop& superloop, const Irqs& irqs, const LoopStatusOf& status,
                       const BusCountersOf& counters) {
    Impl& m = *impl_;
    m.status = status;
    m.counters = counters;
    const SilConfig& cfg = m.cfg;
    const std::uint64_t periodUs = stepMicros(cfg, 1);
    (void)runSteps(
        *m.vehicle, tickCount(cfg),
        [&](std::int64_t k) {
            m.nowUs = stepMicros(cfg, k);
            m.simClock.set(m.nowUs);
        },
        [&](std::int64_t k) {
            const std::uint64_t t0 = stepMicros(cfg, k);
            for (int s = 0; s < kSlicesPerPeriod; ++s) {
                m.nowUs = t0 + periodUs * static_cast<std::uint64_t>(s) / kSlicesPerPeriod;
                m.applyFaults();
                for (std::size_t i = 0; i < m.n; ++i) m.models[i]->step(m.nowUs);
                m.service(irqs);
                superloop();
                m.service(irqs);
            }
        },
        kNoWait);
}

BoardRunResult BoardHarness::finish() {
    Impl& m = *impl_;
    BoardRunResult r = std::move(m.result);
    r.sil.loopStatus = m.status();
    r.sil.framesOnWire = m.nets[0]->framesOnWire();
    takeVehicleResults(*m.vehicle, r.sil, true);
    for (std::size_t i = 0; i < m.n; ++i) {
        BoardInterfaceReport rep;
        rep.driver = m.counters(i);
        const auto& mc = m.models[i]->counters();
        rep.framesSent = mc.framesSent;
        rep.framesReceived = mc.framesReceived;
        rep.busOffEntries = mc.busOffEntries;
        rep.recoveries = mc.recoveries;
        rep.maxTec = static_cast<std::uint8_t>(std::min(m.maxTec[i], 255u));
        r.interfaces.push_back(rep);
    }
    double faultEnd = -1.0;
    for (const BoardBusFault& f : m.o.faults) {
        faultEnd = std::max(faultEnd, f.kind == BoardBusFault::Kind::BitErrors ? f.t0 : f.t1);
    }
    r.commandsApplied = m.commandTimesUs.size();
    if (faultEnd >= 0.0) {
        const auto endUs = static_cast<std::uint64_t>(std::llround(faultEnd * 1e6));
        const auto it = std::lower_bound(m.commandTimesUs.begin(), m.commandTimesUs.end(), endUs);
        if (it != m.commandTimesUs.end()) r.recoverySeconds = static_cast<double>(*it - endUs) * 1e-6;
        for (std::size_t i = 0; i < m.n; ++i) {
            const auto& sent = m.wires[i]->sentUs();
            const auto w = std::lower_bound(sent.begin(), sent.end(), endUs);
            if (w == sent.end()) continue;
            const double s = static_cast<double>(*w - endUs) * 1e-6;
            r.interfaces[i].firstFrameSeconds = s;
            if (r.firstFrameSeconds < 0.0 || s < r.firstFrameSeconds) r.firstFrameSeconds = s;
        }
    }
    return r;
}

}  // namespace detail

BoardRunResult runBoard(const SilConfig& cfg, const BoardRunOptions& o, const RunTaps& taps) {
    validate(cfg);
    const bool q16 = cfg.numeric == Numeric::Q16;
    if (cfg.fc.sensors == node::SensorSource::Imu) {
        // On raw samples the host builds the flight image's composition (fsmc-fw-bxcan-dronecan-q16-imu).
        if (o.board != BoardKind::Stm32f405 || cfg.protocol != Protocol::Dronecan || !q16) {
            throw std::invalid_argument("board run: sensors \"imu\" is flown by the STM32F405's DroneCAN Q16 "
                                        "composition only (fsmc-fw-bxcan-dronecan-q16-imu)");
        }
        return detail::runBoardDronecanQ16Imu(cfg, o, taps);
    }
    if (o.board == BoardKind::Stm32f205) {
        // The F205's composition is the F405's but for the clock plan: its Q16 images are flown.
        if (!q16) throw std::invalid_argument("board run: the STM32F205's composition is flown in Q16 only");
        return cfg.protocol == Protocol::Dronecan ? detail::runBoardDronecanQ16F205(cfg, o, taps)
                                                  : detail::runBoardFsmcQ16F205(cfg, o, taps);
    }
    if (cfg.protocol == Protocol::Dronecan) {
        return q16 ? detail::runBoardDronecanQ16(cfg, o, taps) : detail::runBoardDronecanFloat(cfg, o, taps);
    }
    return q16 ? detail::runBoardFsmcQ16(cfg, o, taps) : detail::runBoardFsmcFloat(cfg, o, taps);
}

}  // namespace fsmc::sim
