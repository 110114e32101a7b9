#include "fsmc/sim/node_link.hpp"

#include "fsmc/hal/linux/rt_pacer.hpp"
#include "fsmc/sim/bus_runner.hpp"
#include "fsmc/sim/cli_common.hpp"

#include <poll.h>

#include <ctime>
#include <stdexcept>
#include <vector>

namespace fsmc::sim {

void addRealtimeOptions(CLI::App& app, hal::linux_can::RtSettings& s) {
    app.add_option("--rt-priority", s.fifoPriority,
                   "Run under SCHED_FIFO at this priority (1..99; needs CAP_SYS_NICE or root)")
        ->check(integerIn(1, 99));
    app.add_flag("--lock-memory", s.lockMemory,
                 "Lock all memory (mlockall current and future; needs CAP_IPC_LOCK or root, or RLIMIT_MEMLOCK) "
                 "and pre-fault 256 KiB of stack");
    app.add_option("--cpu", s.cpu, "Pin the process to this CPU (sched_setaffinity)")->check(integerIn(0, 1023));
    app.add_option("--spin-us", s.spinUs,
                   "Realtime mode: sleep until this long before each deadline, then busy-wait to it (0..1000000 us; "
                   "costs that share of a CPU; default 0, sleep to the deadline)")
        ->check(integerIn(0, 1000000));
}

void applyRealtimeOptions(const hal::linux_can::RtSettings& s) {
    if (!s.any()) return;
    std::string err;
    if (!hal::linux_can::applyRealtime(s, err)) throw std::runtime_error(err);
}

void addNodeLinkOptions(CLI::App& app, NodeLinkOptions& o) {
    auto* can = app.add_option("--can", o.can, "CAN interface, e.g. vcan0 or can0 (or --slcan)");
    app.add_option("--slcan", o.slcan,
                   "SLCAN line instead of SocketCAN: a tty, a pty or a UNIX-domain socket; 'pty:LINK' creates a "
                   "pseudo-terminal pair and links its other end at LINK for the other node's --slcan LINK")
        ->excludes(can);
}

/// The node's filters over a line that carries every frame.
class NodeLink::Filtered final : public hal::CanBus {
public:
    Filtered(hal::CanBus& inner, std::span<const hal::IdFilter> filters)
        : inner_(inner), filters_(filters.begin(), filters.end()) {}
    hal::IoResult send(const hal::CanFrame& frame) noexcept override { return inner_.send(frame); }
    hal::IoResult receive(hal::CanFrame& frame) noexcept override {
        for (;;) {
            const hal::IoResult r = inner_.receive(frame);
            if (r != hal::IoResult::Done || hal::accepted(filters_, frame)) return r;
            ++refused_;
        }
    }
    [[nodiscard]] const hal::BusCounters& counters() const noexcept override { return inner_.counters(); }
    std::uint64_t refused_ = 0;

private:
    hal::CanBus& inner_;
    std::vector<hal::IdFilter> filters_;
};

NodeLink::NodeLink(const NodeLinkOptions& o, std::span<const hal::IdFilter> filters) {
    if (o.can.empty() == o.slcan.empty()) {
        throw std::invalid_argument("give the node's bus: --can IF (SocketCAN) or --slcan PATH (SLCAN)");
    }
    if (!o.can.empty()) {
        can_ = openNodeBus(o.can, filters);
        name_ = o.can;
        peerHint_ = "--can " + o.can;
        return;
    }
    std::string err;
    static constexpr std::string_view kPty = "pty:";
    if (o.slcan.rfind(kPty, 0) == 0) {
        const std::string link = o.slcan.substr(kPty.size());
        slcan_ = hal::linux_can::SlcanBus::createPty(link, err);
        peerHint_ = "--slcan " + link;
    } else {
        slcan_ = hal::linux_can::SlcanBus::open(o.slcan, err);
        peerHint_ = "--slcan pty:" + o.slcan;
    }
    if (!slcan_) throw std::runtime_error("--slcan " + o.slcan + ": " + err);
    name_ = "slcan " + slcan_->name();
    filtered_ = std::make_unique<Filtered>(*slcan_, filters);
}

NodeLink::~NodeLink() = default;

hal::CanBus& NodeLink::bus() noexcept {
    if (can_) return *can_;
    return *filtered_;
}

const hal::BusCounters& NodeLink::counters() const noexcept {
    if (can_) return can_->counters();
    return slcan_->counters();
}

bool NodeLink::waitReadable(int timeoutMs) noexcept {
    if (can_) return can_->waitReadable(timeoutMs);
    return slcan_->waitReadable(timeoutMs);
}

bool NodeLink::waitReadableUntil(std::uint64_t deadlineNs) noexcept {
    int fd = -1;
    if (can_) {
        fd = can_->fd();
    } else {
        if (slcan_->waitReadable(0)) return true;  // buffered input (or the peer's hang-up)
        fd = slcan_->fd();
    }
    for (;;) {
        const std::uint64_t now = hal::linux_can::RtPacer::nowNs();
        if (now >= deadlineNs) return false;
        const std::uint64_t left = deadlineNs - now;
        timespec ts{};
        ts.tv_sec = static_cast<time_t>(left / 1'000'000'000u);
        ts.tv_nsec = static_cast<long>(left % 1'000'000'000u);
        pollfd p{fd, POLLIN, 0};
        const int r = ::ppoll(&p, 1, &ts, nullptr);
        if (r > 0) return true;
        if (r < 0) return false;  // EINTR included: the caller checks its stop flag
    }
}

void NodeLink::finish() noexcept {
    if (can_) {
        (void)can_->syncOverflowCount();
    } else {
        (void)slcan_->flush(100);
    }
}

std::uint64_t NodeLink::filteredFrames() const noexcept { return filtered_ ? filtered_->refused_ : 0; }

}  // namespace fsmc::sim
