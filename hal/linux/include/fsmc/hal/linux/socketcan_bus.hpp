// Linux SocketCAN backend: a CanBus on one raw CAN socket (PF_CAN, SOCK_RAW, CAN_RAW).
//
// The socket is non-blocking: send() and receive() never wait; waitReadable() polls. Frames carry
// the kernel's receive time stamp (SO_TIMESTAMP, CLOCK_REALTIME in µs). Frames the kernel drops
// because this socket's receive queue is full are counted in BusCounters::rxOverflows (from the
// SO_RXQ_OVFL counter). Nothing is allocated per frame: the message header, I/O vector and control
// buffer are members, set up once.
//
// Only classic CAN data frames reach the caller. Error frames (not requested: CAN_RAW_ERR_FILTER
// stays 0) and remote (RTR) frames, which CanFrame cannot express, are read and dropped; they are
// counted in ignoredFrames(), not in BusCounters.
#pragma once

#include "fsmc/hal/can.hpp"

#include <sys/socket.h>
#include <sys/uio.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace fsmc::hal::linux_can {

/// One kernel receive filter (struct can_filter): a frame passes when
/// (received_can_id & mask) == (id & mask), where received_can_id carries the kernel's flag bits
/// (kEffFlag for a 29-bit ID, kRtrFlag for a remote frame). Use the helpers for the usual cases.
struct CanFilter {
    static constexpr std::uint32_t kEffFlag = 0x80000000u;  ///< CAN_EFF_FLAG: extended frame
    static constexpr std::uint32_t kRtrFlag = 0x40000000u;  ///< CAN_RTR_FLAG: remote request
    static constexpr std::uint32_t kInvFilter = 0x20000000u;  ///< CAN_INV_FILTER: invert the match
    static constexpr std::uint32_t kSffMask = 0x000007FFu;  ///< CAN_SFF_MASK
    static constexpr std::uint32_t kEffMask = 0x1FFFFFFFu;  ///< CAN_EFF_MASK

    std::uint32_t id = 0;
    std::uint32_t mask = 0;

    /// Exactly this 11-bit ID, standard data frames only.
    [[nodiscard]] static constexpr CanFilter standard(std::uint32_t sid) noexcept {
        return {sid & kSffMask, kEffFlag | kRtrFlag | kSffMask};
    }
    /// Exactly this 29-bit ID, extended data frames only.
    [[nodiscard]] static constexpr CanFilter extended(std::uint32_t eid) noexcept {
        return {(eid & kEffMask) | kEffFlag, kEffFlag | kRtrFlag | kEffMask};
    }
    /// Standard data frames whose ID matches `sid` in the bits set in `idMask` (e.g. a range).
    [[nodiscard]] static constexpr CanFilter standardMasked(std::uint32_t sid, std::uint32_t idMask) noexcept {
        return {sid & kSffMask, kEffFlag | kRtrFlag | (idMask & kSffMask)};
    }
    /// Extended data frames whose ID matches `eid` in the bits set in `idMask`.
    [[nodiscard]] static constexpr CanFilter extendedMasked(std::uint32_t eid, std::uint32_t idMask) noexcept {
        return {(eid & kEffMask) | kEffFlag, kEffFlag | kRtrFlag | (idMask & kEffMask)};
    }
    /// The kernel's form of a node's acceptance filter (data frames only).
    [[nodiscard]] static constexpr CanFilter from(const IdFilter& f) noexcept {
        return f.extended ? extendedMasked(f.id, f.mask) : standardMasked(f.id, f.mask);
    }
};

struct SocketCanOptions {
    std::string interface = "vcan0";   ///< e.g. "vcan0", "can0" (at most 15 characters)
    /// Kernel filters (CAN_RAW_FILTER), at most 512. Empty: every frame passes (unless sendOnly).
    std::vector<CanFilter> filters;
    bool sendOnly = false;             ///< true: install an empty filter list, so nothing is received
    bool receiveOwn = false;           ///< CAN_RAW_RECV_OWN_MSGS: also receive frames this socket sent
    bool loopback = true;              ///< CAN_RAW_LOOPBACK: other sockets on this host see our frames
    int rcvbufBytes = 0;               ///< SO_RCVBUF(FORCE) request; 0 keeps the kernel default
    int sndbufBytes = 0;               ///< SO_SNDBUF(FORCE) request; 0 keeps the kernel default
};

class SocketCanBus final : public CanBus {
public:
    /// The sentence open() gives when the kernel has no CAN support (socket(PF_CAN) fails with
    /// EAFNOSUPPORT or EPROTONOSUPPORT); tests compare against it to decide to skip.
    static constexpr const char* kNoKernelCanError =
        "this kernel has no SocketCAN support (CONFIG_CAN); run the vcan tests in the VM: tools/vcan-vm";

    /// Open and bind a socket on `o.interface`. On failure returns nullptr and puts one sentence
    /// in `error` (no CAN in the kernel, no such interface, interface down, not a CAN interface,
    /// a socket option or bind refused, bad options).
    [[nodiscard]] static std::unique_ptr<SocketCanBus> open(const SocketCanOptions& o, std::string& error);

    ~SocketCanBus() override;
    SocketCanBus(const SocketCanBus&) = delete;
    SocketCanBus& operator=(const SocketCanBus&) = delete;

    /// Done, or WouldBlock when the socket's send buffer / the device queue is full (EAGAIN,
    /// EWOULDBLOCK, ENOBUFS; counted in txWouldBlock), or Error (invalid frame, interface down,
    /// any other errno; counted in txErrors, errno text in lastError()).
    IoResult send(const CanFrame& frame) noexcept override;
    /// Done with the oldest waiting data frame, WouldBlock when none is waiting, Error on a failed
    /// read (counted in rxErrors). Skips error and RTR frames (ignoredFrames()); after 256 skipped
    /// frames in one call it returns WouldBlock so a flood cannot hold the caller.
    IoResult receive(CanFrame& frame) noexcept override;
    [[nodiscard]] const BusCounters& counters() const noexcept override { return counters_; }

    /// Read the socket's current kernel drop count (SO_MEMINFO) into rxOverflows. SO_RXQ_OVFL only
    /// reports drops with the next frame that is queued; call this to see drops that happened
    /// after the last frame received. Returns false if the kernel refuses SO_MEMINFO.
    bool syncOverflowCount() noexcept;

    /// Wait until a frame can be read or `timeoutMs` passes (-1: forever). True if readable.
    [[nodiscard]] bool waitReadable(int timeoutMs) const noexcept;
    /// Wait until a send would not block or `timeoutMs` passes. True if writable.
    [[nodiscard]] bool waitWritable(int timeoutMs) const noexcept;

    [[nodiscard]] int fd() const noexcept { return fd_; }
    [[nodiscard]] const std::string& interface() const noexcept { return interface_; }
    [[nodiscard]] int ifindex() const noexcept { return ifindex_; }
    /// Error and RTR frames read and dropped.
    [[nodiscard]] std::uint64_t ignoredFrames() const noexcept { return ignored_; }
    /// errno of the last failed send or receive (0 if none).
    [[nodiscard]] int lastErrno() const noexcept { return lastErrno_; }
    /// Receive buffer size the kernel granted (SO_RCVBUF as read back), in bytes.
    [[nodiscard]] int rcvbufBytes() const noexcept { return rcvbuf_; }

private:
    SocketCanBus(int fd, int ifindex, std::string interface) noexcept;
    void noteDropCount(std::uint32_t kernelDrops) noexcept;

    int fd_ = -1;
    int ifindex_ = 0;
    std::string interface_;
    BusCounters counters_{};
    std::uint64_t ignored_ = 0;
    std::uint32_t lastDrops_ = 0;   ///< kernel's cumulative drop count as last seen
    int lastErrno_ = 0;
    int rcvbuf_ = 0;

    // Fixed receive machinery (recvmsg), set up once in the constructor.
    static constexpr std::size_t kFrameBytes = 16;   ///< sizeof(struct can_frame) == CAN_MTU
    static constexpr std::size_t kControlBytes = 64; ///< >= CMSG_SPACE(timeval) + CMSG_SPACE(u32)
    alignas(8) unsigned char rxFrame_[kFrameBytes]{};
    alignas(alignof(cmsghdr)) unsigned char control_[kControlBytes]{};
    iovec iov_{};
    msghdr msg_{};
};

}  // namespace fsmc::hal::linux_can
