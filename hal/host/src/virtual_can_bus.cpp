#include "fsmc/hal/host/virtual_can_bus.hpp"

namespace fsmc::hal::host {

IoResult VirtualCanPort::send(const CanFrame& frame) noexcept {
    if (net_ == nullptr || !isValid(frame)) {
        ++counters_.txErrors;
        return IoResult::Error;
    }
    ++counters_.txFrames;
    net_->broadcast(*this, frame);
    return IoResult::Done;
}

IoResult VirtualCanPort::receive(CanFrame& frame) noexcept {
    if (count_ == 0) return IoResult::WouldBlock;
    frame = queue_[head_];
    head_ = (head_ + 1) % kQueueDepth;
    --count_;
    ++counters_.rxFrames;
    return IoResult::Done;
}

bool VirtualCanPort::setFilters(std::span<const IdFilter> filters) noexcept {
    if (filters.size() > kMaxFilters) return false;
    for (std::size_t i = 0; i < filters.size(); ++i) filters_[i] = filters[i];
    filterCount_ = filters.size();
    return true;
}

void VirtualCanPort::deliver(const CanFrame& frame) noexcept {
    if (!accepted(std::span<const IdFilter>(filters_.data(), filterCount_), frame)) return;
    if (count_ == kQueueDepth) {
        ++counters_.rxOverflows;
        return;
    }
    queue_[(head_ + count_) % kQueueDepth] = frame;
    ++count_;
}

VirtualCanPort* VirtualCanNetwork::attach() noexcept {
    if (attached_ == kMaxPorts) return nullptr;
    VirtualCanPort& p = ports_[attached_++];
    p.net_ = this;
    return &p;
}

void VirtualCanNetwork::broadcast(const VirtualCanPort& from, const CanFrame& frame) noexcept {
    CanFrame stamped = frame;
    stamped.timestampUs = clock_ != nullptr ? clock_->nowMicros() : 0;
    ++framesOnWire_;
    if (tap_) tap_(stamped);
    for (std::size_t i = 0; i < attached_; ++i) {
        if (&ports_[i] != &from) ports_[i].deliver(stamped);
    }
}

}  // namespace fsmc::hal::host
