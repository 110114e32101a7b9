// In-process virtual CAN bus: a broadcast medium with up to kMaxPorts nodes. A frame sent on one
// port is delivered, in order, to every other port whose acceptance filters take it (as a CAN
// controller's filters: a frame they refuse never reaches the node), into its receive queue
// (fixed ring buffers, no allocation after construction). A full queue drops the frame and counts
// it at the receiver.
#pragma once

#include "fsmc/hal/can.hpp"
#include "fsmc/hal/clock.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>

namespace fsmc::hal::host {

class VirtualCanNetwork;

/// One node's interface on the virtual bus.
class VirtualCanPort final : public CanBus {
public:
    static constexpr std::size_t kQueueDepth = 64;

    IoResult send(const CanFrame& frame) noexcept override;
    IoResult receive(CanFrame& frame) noexcept override;
    [[nodiscard]] const BusCounters& counters() const noexcept override { return counters_; }
    /// Frames waiting in this port's receive queue.
    [[nodiscard]] std::size_t pending() const noexcept { return count_; }
    /// Take only the frames some filter accepts (empty: every frame, the default). At most
    /// kMaxFilters; false (the filters unchanged) for more.
    bool setFilters(std::span<const IdFilter> filters) noexcept;
    static constexpr std::size_t kMaxFilters = 16;

private:
    friend class VirtualCanNetwork;
    void deliver(const CanFrame& frame) noexcept;

    VirtualCanNetwork* net_ = nullptr;
    std::array<IdFilter, kMaxFilters> filters_{};
    std::size_t filterCount_ = 0;
    std::array<CanFrame, kQueueDepth> queue_{};
    std::size_t head_ = 0;
    std::size_t count_ = 0;
    BusCounters counters_{};
};

class VirtualCanNetwork {
public:
    static constexpr std::size_t kMaxPorts = 8;
    /// Called for every frame put on the wire (after stamping), e.g. to log the bus.
    using Tap = std::function<void(const CanFrame&)>;

    /// `clock` stamps every frame's timestamp; null leaves timestamps 0.
    explicit VirtualCanNetwork(const Clock* clock = nullptr) noexcept : clock_(clock) {}
    VirtualCanNetwork(const VirtualCanNetwork&) = delete;
    VirtualCanNetwork& operator=(const VirtualCanNetwork&) = delete;

    /// A new node on the bus; nullptr once kMaxPorts are attached.
    VirtualCanPort* attach() noexcept;
    /// Observe every frame on the wire (one tap; set before the run, not per frame).
    void setTap(Tap tap) { tap_ = std::move(tap); }
    [[nodiscard]] std::uint64_t framesOnWire() const noexcept { return framesOnWire_; }

private:
    friend class VirtualCanPort;
    void broadcast(const VirtualCanPort& from, const CanFrame& frame) noexcept;

    const Clock* clock_;
    std::array<VirtualCanPort, kMaxPorts> ports_{};
    std::size_t attached_ = 0;
    std::uint64_t framesOnWire_ = 0;
    Tap tap_;
};

}  // namespace fsmc::hal::host
