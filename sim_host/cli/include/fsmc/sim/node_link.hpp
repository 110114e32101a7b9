// What fsmc-fc and fsmc-plant share as CAN nodes in their own processes: the node's link (a
// SocketCAN interface, --can, or an SLCAN line, --slcan: a serial adapter, a pty, a UNIX-domain
// socket, or a pseudo-terminal pair this node creates, "pty:LINK") and the real-time set-up of the
// process (--rt-priority, --lock-memory, --cpu: hal/linux/rt_setup.hpp).
#pragma once

#include "fsmc/hal/can.hpp"
#include "fsmc/hal/linux/rt_setup.hpp"
#include "fsmc/hal/linux/slcan_bus.hpp"
#include "fsmc/hal/linux/socketcan_bus.hpp"

#include <CLI/CLI.hpp>

#include <cstdint>
#include <memory>
#include <span>
#include <string>

namespace fsmc::sim {

/// --rt-priority N (SCHED_FIFO 1..99), --lock-memory, --cpu N, into `s`.
void addRealtimeOptions(CLI::App& app, hal::linux_can::RtSettings& s);
/// Apply `s` (nothing when it asks for nothing); throws std::runtime_error with the one sentence
/// of the first refusal ("--rt-priority 50: SCHED_FIFO refused (EPERM): needs CAP_SYS_NICE ...").
void applyRealtimeOptions(const hal::linux_can::RtSettings& s);

/// Where a node's frames go: exactly one of the two.
struct NodeLinkOptions {
    std::string can;    ///< SocketCAN interface (vcan0, can0)
    std::string slcan;  ///< SLCAN line: a tty / pty / UNIX-domain socket path, or "pty:LINK"
};

/// --can IF and --slcan PATH (mutually exclusive), into `o`.
void addNodeLinkOptions(CLI::App& app, NodeLinkOptions& o);

/// A node's open link. Over SLCAN the node's receive filters are applied here (a serial line
/// carries every frame); frames they refuse are counted in filteredFrames().
class NodeLink {
public:
    /// Opens what `o` names with the node's receive `filters`. Throws std::invalid_argument when
    /// neither or both are given, std::runtime_error with the backend's sentence when it cannot
    /// be opened.
    NodeLink(const NodeLinkOptions& o, std::span<const hal::IdFilter> filters);
    ~NodeLink();
    NodeLink(const NodeLink&) = delete;
    NodeLink& operator=(const NodeLink&) = delete;

    /// The bus the node sends and receives on.
    [[nodiscard]] hal::CanBus& bus() noexcept;
    [[nodiscard]] const hal::BusCounters& counters() const noexcept;
    /// Wait until input is there or `timeoutMs` passes.
    bool waitReadable(int timeoutMs) noexcept;
    /// Wait until input is there or the monotonic clock reaches `deadlineNs` (RtPacer::nowNs()),
    /// with the kernel's timer resolution (ppoll), not milliseconds. True if there is input.
    bool waitReadableUntil(std::uint64_t deadlineNs) noexcept;
    /// SLCAN: the other end has closed the line (a run over it is over).
    [[nodiscard]] bool peerClosed() const noexcept { return slcan_ && slcan_->peerClosed(); }
    /// SocketCAN: read the kernel's drop count (see SocketCanBus); SLCAN: write out what is pending.
    void finish() noexcept;
    /// "vcan0", "slcan /tmp/fsmc-pty (/dev/pts/3)": for messages.
    [[nodiscard]] const std::string& name() const noexcept { return name_; }
    /// What to tell the other node to use to reach this one ("--can vcan0", "--slcan /tmp/x").
    [[nodiscard]] const std::string& peerHint() const noexcept { return peerHint_; }
    /// SLCAN: frames the node's filters refused.
    [[nodiscard]] std::uint64_t filteredFrames() const noexcept;

private:
    class Filtered;
    std::unique_ptr<hal::linux_can::SocketCanBus> can_;
    std::unique_ptr<hal::linux_can::SlcanBus> slcan_;
    std::unique_ptr<Filtered> filtered_;
    std::string name_, peerHint_;
};

}  // namespace fsmc::sim
