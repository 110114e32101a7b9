#include "fsmc/sim/dronecan_tool.hpp"

#include "fsmc/dronecan/node_io.hpp"
#include "fsmc/hal/linux/socketcan_bus.hpp"
#include "fsmc/sim/candump_log.hpp"
#include "fsmc/sim/cli_common.hpp"
#include "fsmc/sim/number_parse.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <stdexcept>

namespace fsmc::sim {

namespace dc = fsmc::dronecan;

namespace {

/// The tool's side of the bus: frames printed or sent on SocketCAN; responses read from it.
class ToolBus final : public hal::CanBus {
public:
    explicit ToolBus(hal::linux_can::SocketCanBus* bus) : bus_(bus) {}
    hal::IoResult send(const hal::CanFrame& f) noexcept override {
        if (bus_ == nullptr) {
            try {
                std::printf("%s\n", frameText(f).c_str());
            } catch (const std::exception&) {  // an invalid frame (emitTransfer makes none)
                ++counters_.txErrors;
                return hal::IoResult::Error;
            }
            ++counters_.txFrames;
            return hal::IoResult::Done;
        }
        for (int tries = 0; tries < 100; ++tries) {
            const auto r = bus_->send(f);
            if (r != hal::IoResult::WouldBlock) return r;
            (void)bus_->waitWritable(10);
        }
        return hal::IoResult::WouldBlock;
    }
    hal::IoResult receive(hal::CanFrame& f) noexcept override {
        return bus_ == nullptr ? hal::IoResult::WouldBlock : bus_->receive(f);
    }
    [[nodiscard]] const hal::BusCounters& counters() const noexcept override {
        return bus_ == nullptr ? counters_ : bus_->counters();
    }

private:
    hal::linux_can::SocketCanBus* bus_;
    hal::BusCounters counters_{};
};

/// The last transfer ID this tool used on an interface (a file beside fsmc-send's alive counters):
/// a new invocation must not repeat it, or the FC takes the transfer for a duplicate.
class TransferIdStore {
public:
    explicit TransferIdStore(const std::string& iface) : file_(iface, "dronecan") {
        const auto v = file_.read(1);
        const unsigned last = v && (*v)[0] <= 31 ? (*v)[0] : 31;
        next_ = static_cast<std::uint8_t>((last + 1) % 32);
    }
    std::uint8_t take() {
        const std::uint8_t t = next_;
        next_ = static_cast<std::uint8_t>((next_ + 1) % 32);
        return t;
    }
    void save() const { file_.write({(next_ + 31u) % 32u}); }

private:
    SendStateFile file_;
    std::uint8_t next_ = 0;
};

std::string numberText(const dc::ParamNumericValue& v) {
    char b[64];
    switch (v.tag) {
        case dc::ParamNumericValue::Tag::IntegerValue: std::snprintf(b, sizeof b, "%lld", static_cast<long long>(v.integer_value)); return b;
        case dc::ParamNumericValue::Tag::RealValue: std::snprintf(b, sizeof b, "%.9g", static_cast<double>(v.real_value)); return b;
        case dc::ParamNumericValue::Tag::Empty: break;
    }
    return "none";
}

std::string valueText(const dc::ParamValue& v) {
    char b[64];
    switch (v.tag) {
        case dc::ParamValue::Tag::IntegerValue: std::snprintf(b, sizeof b, "%lld", static_cast<long long>(v.integer_value)); return b;
        case dc::ParamValue::Tag::RealValue: std::snprintf(b, sizeof b, "%.9g", static_cast<double>(v.real_value)); return b;
        case dc::ParamValue::Tag::BooleanValue: return v.boolean_value != 0 ? "true" : "false";
        case dc::ParamValue::Tag::StringValue: {
            std::string t(1, '"');
            t.append(dc::textView(v.string_value));
            t.push_back('"');
            return t;
        }
        case dc::ParamValue::Tag::Empty: break;
    }
    return "empty";
}

double asDouble(const dc::ParamValue& v) {
    if (v.tag == dc::ParamValue::Tag::IntegerValue) return static_cast<double>(v.integer_value);
    if (v.tag == dc::ParamValue::Tag::RealValue) return static_cast<double>(v.real_value);
    return std::nan("");
}

}  // namespace

void runDronecanTool(const DronecanToolRequest& r) {
    if (!r.target.empty() && r.target.size() != 3) throw std::invalid_argument("--target takes PHI THETA PSI");
    if (r.value && r.param.empty()) throw std::invalid_argument("--set needs --param NAME");
    std::unique_ptr<hal::linux_can::SocketCanBus> sock;
    if (!r.print) {
        std::string err;
        hal::linux_can::SocketCanOptions o;
        o.interface = r.iface;
        o.filters.push_back(hal::linux_can::CanFilter::from(dc::kDronecanFilters[0]));
        sock = hal::linux_can::SocketCanBus::open(o, err);
        if (!sock) throw std::runtime_error(err);
    }
    ToolBus bus(sock.get());
    static constexpr std::array kTypes{dc::responseType<dc::ParamGetSet>()};
    dc::NodeIo<2, 400> io(bus, r.source, kTypes);
    TransferIdStore store(r.print ? "print" : r.iface);
    if (!r.transferId && !r.print) store.save();  // unchanged: an unwritable state file fails before anything is sent
    auto tid = [&] { return r.transferId ? *r.transferId : store.take(); };
    auto sent = [&](bool ok) {
        if (!ok) throw std::runtime_error("cannot send on " + (r.print ? std::string("stdout") : r.iface));
    };

    if (r.arm) {
        dc::SafetyArmingStatus a{};
        a.status = *r.arm ? dc::SafetyArmingStatus::kStatusFullyArmed : dc::SafetyArmingStatus::kStatusDisarmed;
        sent(io.publish(a, 16, 0, tid()));
    }
    if (!r.target.empty()) {
        dc::AttitudeTarget t{};
        t.roll = static_cast<float>(r.target[0]);
        t.pitch = static_cast<float>(r.target[1]);
        t.yaw = static_cast<float>(r.target[2]);
        sent(io.publish(t, 16, 0, tid()));
    }
    if (!r.param.empty()) {
        dc::ParamGetSet::Request q{};
        if (r.param[0] == '#') {
            const auto index = parseInteger(r.param.substr(1));
            if (!index || *index < 0 || *index > 8191) {
                throw std::invalid_argument("--param #INDEX: the index must be a whole number in 0 ... 8191");
            }
            q.index = static_cast<std::uint16_t>(*index);
        } else if (!dc::assignText(q.name, r.param)) {
            throw std::invalid_argument("--param: a name has at most 92 characters");
        }
        if (r.value) q.value = dc::ParamValue::makeRealValue(static_cast<float>(*r.value));
        const std::uint8_t id = tid();
        sent(io.request<dc::ParamGetSet>(q, r.fcNode, 24, 0, id));
        if (!r.print) {
            std::optional<dc::ParamGetSet::Response> answer;
            const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(r.timeoutMs);
            while (!answer && std::chrono::steady_clock::now() < deadline) {
                (void)sock->waitReadable(20);
                const auto nowUs = static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(
                                                                  std::chrono::steady_clock::now().time_since_epoch())
                                                                  .count());
                (void)io.poll(nowUs, [&](const dc::RxTransfer& t) {
                    if (!dc::isResponse<dc::ParamGetSet>(t) || t.source != r.fcNode || t.transferId != id) return;
                    dc::ParamGetSet::Response a{};
                    if (dc::decode(t.payload, a) == dc::Error::None) answer = a;
                });
            }
            if (!r.transferId) store.save();
            if (!answer) {
                throw std::runtime_error("no param.GetSet response from node " + std::to_string(r.fcNode) + " on " +
                                         r.iface + " within " + std::to_string(r.timeoutMs) + " ms");
            }
            if (answer->name.empty()) throw std::invalid_argument("node " + std::to_string(r.fcNode) + " has no parameter " + r.param);
            const std::string name(dc::textView(answer->name));
            std::printf("%s = %s (default %s, min %s, max %s)\n", name.c_str(), valueText(answer->value).c_str(),
                        valueText(answer->default_value).c_str(), numberText(answer->min_value).c_str(),
                        numberText(answer->max_value).c_str());
            if (r.value && asDouble(answer->value) != static_cast<double>(static_cast<float>(*r.value))) {
                throw std::invalid_argument("node " + std::to_string(r.fcNode) + " refused " + name + " = " +
                                            std::to_string(*r.value) + " (it keeps " + valueText(answer->value) + ")");
            }
            return;
        }
    }
    if (!r.transferId && !r.print) store.save();
}

}  // namespace fsmc::sim
