#include "fsmc/sim/fault_injection.hpp"

#include "fsmc/can/protocol.hpp"

#include <cmath>

namespace fsmc::sim {

namespace {

std::string messageName(std::uint32_t id) {
    for (const auto& f : can::kFrames) {
        if (f.id == id) return std::string(f.name);
    }
    return {};
}

/// First tick at or after time t [s]: ceil(t / dt), with 1e-9 tick of slack for t/dt's rounding.
std::int64_t firstTickAtOrAfter(double t, double dt) noexcept {
    return static_cast<std::int64_t>(std::ceil(t / dt - 1e-9));
}

}  // namespace

bool tickInWindow(std::int64_t k, double dt, const TimeWindow& w) noexcept {
    return k >= firstTickAtOrAfter(w.first, dt) && k < firstTickAtOrAfter(w.second, dt);
}

bool FaultConfig::busOffAt(std::int64_t k, double dt) const noexcept {
    for (const TimeWindow& w : busOff) {
        if (tickInWindow(k, dt, w)) return true;
    }
    return false;
}

FaultyBus::FaultyBus(hal::CanBus& inner, const FaultConfig& cfg, std::uint64_t stream, double dt, int busIndex)
    : inner_(inner), cfg_(cfg), rng_(faultStreamSeed(cfg.seed, stream)), dt_(dt), busOff_(cfg_.busOffAt(0, dt)),
      busOffEntries_(busOff_ ? 1 : 0), busIndex_(busIndex) {  // tick 0 until the first beginTick
    if (cfg_.busKill.interface == busIndex_) killTick_ = firstTickAtOrAfter(cfg_.busKill.t, dt_);
}

hal::IoResult FaultyBus::receive(hal::CanFrame& frame) noexcept {
    if (!killed_) return inner_.receive(frame);
    while (inner_.receive(frame) == hal::IoResult::Done) ++faults_.killedReceived;
    return hal::IoResult::WouldBlock;
}

bool FaultyBus::roll(const std::map<std::string, double>& table, const std::string& name) noexcept {
    const auto it = table.find(name);
    return it != table.end() && rng_.uniform01() < it->second;
}

void FaultyBus::beginTick(std::int64_t k) {
    tick_ = k;
    if (killTick_ >= 0 && k >= killTick_) killed_ = true;
    const bool busOff = cfg_.busOffAt(k, dt_);
    if (busOff && !busOff_) ++busOffEntries_;
    busOff_ = busOff;
    while (!delayed_.empty() && delayed_.front().first <= k) {
        // A frame that comes due while the controller is bus-off is lost with the rest of its
        // transmit queue (as a CAN controller entering bus-off aborts its pending requests).
        if (busOff) {
            ++faults_.busOffLost;
        } else {
            (void)inner_.send(delayed_.front().second);
        }
        delayed_.pop_front();
    }
}

const hal::BusCounters& FaultyBus::counters() const noexcept {
    counters_ = inner_.counters();
    counters_.busOffEntries += busOffEntries_;
    if (busOff_) {
        counters_.errorState = hal::BusErrorState::BusOff;
    } else if (killed_) {
        counters_.errorState = hal::BusErrorState::Passive;  // no acknowledgement: TEC at 128 and above
        counters_.txErrorCount = 128;
    }
    return counters_;
}

hal::IoResult FaultyBus::send(const hal::CanFrame& frame) noexcept {
    ++faults_.sent;
    if (killed_) {
        ++faults_.killedSent;
        return hal::IoResult::Done;  // the controller takes it; no one acknowledges, it never arrives
    }
    const std::string name = messageName(frame.id);
    if (cfg_.sensorBlackout && (frame.id == can::kAttitudeId || frame.id == can::kRatesId) &&
        tickInWindow(tick_, dt_, *cfg_.sensorBlackout)) {
        ++faults_.blackedOut;
        return hal::IoResult::Done;  // the sender cannot tell: the sensor is silent
    }
    if (cfg_.busOffAt(tick_, dt_)) {
        ++faults_.busOffRefused;
        return hal::IoResult::Error;  // the controller refuses, as bxCAN / SocketCAN in bus-off
    }
    if (roll(cfg_.loss, name)) {
        ++faults_.dropped;
        return hal::IoResult::Done;
    }
    hal::CanFrame f = frame;
    if (roll(cfg_.corrupt, name)) {
        const auto bit = static_cast<unsigned>(rng_.next() % (8u * f.dlc));
        f.data[bit / 8] = static_cast<std::uint8_t>(f.data[bit / 8] ^ (1u << (bit % 8)));
        ++faults_.corrupted;
    }
    const int copies = roll(cfg_.duplicate, name) ? 2 : 1;
    if (copies == 2) ++faults_.duplicated;
    const auto d = cfg_.delayTicks.find(name);
    for (int c = 0; c < copies; ++c) {
        if (d != cfg_.delayTicks.end() && d->second > 0) {
            delayed_.emplace_back(tick_ + d->second, f);
            ++faults_.delayed;
        } else {
            (void)inner_.send(f);
        }
    }
    return hal::IoResult::Done;
}

bool NodeSilence::silentAt(SilentNode n, std::int64_t k, double dt) const noexcept {
    return any() && n == node && tickInWindow(k, dt, TimeWindow{start, start + duration});
}

}  // namespace fsmc::sim
