#include "fsmc/hal/linux/slcan_bus.hpp"
#include "fd_guard.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/uio.h>
#include <sys/un.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>  // posix_openpt, grantpt, unlockpt, ptsname_r
#include <cstring>
#include <ctime>
#include <utility>

namespace fsmc::hal::linux_can {

namespace {

constexpr int kMaxReadsPerCall = 16;  // a flood of non-frame lines cannot hold receive() forever

using detail::errnoText;
using detail::FdGuard;

std::uint64_t realtimeMicros() noexcept {
    timespec ts{};
    ::clock_gettime(CLOCK_REALTIME, &ts);
    return static_cast<std::uint64_t>(ts.tv_sec) * 1000000u + static_cast<std::uint64_t>(ts.tv_nsec / 1000);
}

bool setNonBlocking(int fd) noexcept {
    const int flags = ::fcntl(fd, F_GETFL);
    return flags >= 0 && ::fcntl(fd, F_SETFL, flags | O_NONBLOCK) == 0;
}

bool speedFor(unsigned baud, speed_t& out) noexcept {
    switch (baud) {
        case 9600: out = B9600; return true;
        case 19200: out = B19200; return true;
        case 38400: out = B38400; return true;
        case 57600: out = B57600; return true;
        case 115200: out = B115200; return true;
        case 230400: out = B230400; return true;
        case 460800: out = B460800; return true;
        case 500000: out = B500000; return true;
        case 921600: out = B921600; return true;
        case 1000000: out = B1000000; return true;
        case 2000000: out = B2000000; return true;
        case 3000000: out = B3000000; return true;
        default: return false;
    }
}

/// Milliseconds left until `deadline` (>= 0), or -1 for "forever" when timeoutMs < 0.
int msLeft(std::chrono::steady_clock::time_point deadline, int timeoutMs) noexcept {
    if (timeoutMs < 0) return -1;
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count();
    return left <= 0 ? 0 : static_cast<int>(left);
}

}  // namespace

std::unique_ptr<SlcanBus> SlcanBus::open(const std::string& path, std::string& error, unsigned baud) {
    error.clear();
    if (path.empty()) {
        error = "no SLCAN socket or serial device path given";
        return nullptr;
    }
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) {
        const int e = errno;
        if (e == ENOENT) {
            error = "'" + path + "' does not exist (no SLCAN socket or serial device there)";
        } else {
            error = "cannot access '" + path + "': " + errnoText(e);
        }
        return nullptr;
    }

    if (S_ISSOCK(st.st_mode)) {
        sockaddr_un addr{};
        if (path.size() >= sizeof addr.sun_path) {
            error = "the socket path '" + path + "' is too long for a UNIX-domain socket (at most " +
                    std::to_string(sizeof addr.sun_path - 1) + " characters)";
            return nullptr;
        }
        const int s = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
        if (s < 0) {
            error = "cannot create a UNIX-domain socket for '" + path + "': " + errnoText(errno);
            return nullptr;
        }
        FdGuard guard{s};
        addr.sun_family = AF_UNIX;
        std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
        int rc = 0;
        do {
            rc = ::connect(s, reinterpret_cast<const sockaddr*>(&addr), sizeof addr);
        } while (rc != 0 && errno == EINTR);
        if (rc != 0) {
            const int e = errno;
            if (e == ECONNREFUSED) {
                error = "connection to '" + path + "' refused: nothing is listening on that socket";
            } else if (e == EPROTOTYPE) {
                error = "'" + path + "' is not a stream socket (SLCAN needs SOCK_STREAM)";
            } else if (e == EACCES || e == EPERM) {
                error = "permission denied connecting to '" + path + "'";
            } else {
                error = "cannot connect to '" + path + "': " + errnoText(e);
            }
            return nullptr;
        }
        if (!setNonBlocking(s)) {
            error = "cannot make the connection to '" + path + "' non-blocking: " + errnoText(errno);
            return nullptr;
        }
        return std::unique_ptr<SlcanBus>(new SlcanBus(guard.release(), path, true));
    }

    if (S_ISCHR(st.st_mode)) {
        const int t = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
        if (t < 0) {
            const int e = errno;
            if (e == EACCES || e == EPERM) {
                error = "permission denied opening '" + path + "' (is the user in the group that owns it, e.g. dialout?)";
            } else {
                error = "cannot open '" + path + "': " + errnoText(e);
            }
            return nullptr;
        }
        FdGuard guard{t};
        if (::isatty(t) == 0) {
            error = "'" + path + "' is a character device but not a terminal (SLCAN needs a tty, a pty or a UNIX-domain socket)";
            return nullptr;
        }
        termios tio{};
        if (::tcgetattr(t, &tio) != 0) {
            error = "cannot read the terminal settings of '" + path + "': " + errnoText(errno);
            return nullptr;
        }
        ::cfmakeraw(&tio);  // 8 bits, no parity, no echo, no line editing, no CR/LF translation
        tio.c_cflag |= static_cast<tcflag_t>(CLOCAL | CREAD);
        tio.c_cflag &= ~static_cast<tcflag_t>(CRTSCTS | CSTOPB);
        tio.c_iflag &= ~static_cast<tcflag_t>(IXON | IXOFF | IXANY);
        // VMIN 1: with O_NONBLOCK an empty read is EAGAIN (with VMIN 0 and VTIME 0 the tty layer
        // returns 0, which would read as a hang-up).
        tio.c_cc[VMIN] = 1;
        tio.c_cc[VTIME] = 0;
        if (baud != 0) {
            speed_t sp{};
            if (!speedFor(baud, sp)) {
                error = "unsupported baud rate " + std::to_string(baud) + " for '" + path + "'";
                return nullptr;
            }
            ::cfsetispeed(&tio, sp);
            ::cfsetospeed(&tio, sp);
        }
        if (::tcsetattr(t, TCSANOW, &tio) != 0) {
            error = "cannot put '" + path + "' in raw mode: " + errnoText(errno);
            return nullptr;
        }
        return std::unique_ptr<SlcanBus>(new SlcanBus(guard.release(), path, false));
    }

    error = "'" + path + "' is neither a UNIX-domain socket nor a terminal (tty or pty)";
    return nullptr;
}

std::unique_ptr<SlcanBus> SlcanBus::createPty(const std::string& linkPath, std::string& error) {
    error.clear();
    if (linkPath.empty()) {
        error = "no path given for the pseudo-terminal's link";
        return nullptr;
    }
    struct stat st {};
    if (::lstat(linkPath.c_str(), &st) == 0) {
        if (!S_ISLNK(st.st_mode)) {
            error = "'" + linkPath + "' exists and is not a symbolic link: will not replace it with the pty's link";
            return nullptr;
        }
        (void)::unlink(linkPath.c_str());
    }
    const int m = ::posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
    if (m < 0) {
        error = "cannot create a pseudo-terminal (posix_openpt): " + errnoText(errno);
        return nullptr;
    }
    FdGuard master{m};
    char slaveName[128] = {};
    if (::grantpt(m) != 0 || ::unlockpt(m) != 0 || ::ptsname_r(m, slaveName, sizeof slaveName) != 0) {
        error = "cannot unlock the pseudo-terminal's slave end: " + errnoText(errno);
        return nullptr;
    }
    const int sl = ::open(slaveName, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (sl < 0) {
        error = std::string("cannot open the pseudo-terminal's slave end ") + slaveName + ": " + errnoText(errno);
        return nullptr;
    }
    FdGuard slave{sl};
    termios tio{};
    if (::tcgetattr(sl, &tio) != 0) {
        error = std::string("cannot read the terminal settings of ") + slaveName + ": " + errnoText(errno);
        return nullptr;
    }
    ::cfmakeraw(&tio);
    tio.c_cc[VMIN] = 1;
    tio.c_cc[VTIME] = 0;
    if (::tcsetattr(sl, TCSANOW, &tio) != 0) {
        error = std::string("cannot put ") + slaveName + " in raw mode: " + errnoText(errno);
        return nullptr;
    }
    if (!setNonBlocking(m)) {
        error = "cannot make the pseudo-terminal non-blocking: " + errnoText(errno);
        return nullptr;
    }
    if (::symlink(slaveName, linkPath.c_str()) != 0) {
        error = "cannot create the link '" + linkPath + "' to " + slaveName + ": " + errnoText(errno);
        return nullptr;
    }
    auto bus = std::unique_ptr<SlcanBus>(new SlcanBus(master.release(), linkPath + " (" + slaveName + ")", false));
    bus->slaveFd_ = slave.release();
    bus->linkPath_ = linkPath;
    return bus;
}

std::unique_ptr<SlcanBus> SlcanBus::adopt(int fd, std::string name) {
    if (fd < 0) return nullptr;
    (void)setNonBlocking(fd);
    struct stat st {};
    const bool sock = ::fstat(fd, &st) == 0 && S_ISSOCK(st.st_mode);
    int type = 0;
    socklen_t len = sizeof type;
    const bool dgram = sock && ::getsockopt(fd, SOL_SOCKET, SO_TYPE, &type, &len) == 0 && type == SOCK_DGRAM;
    auto bus = std::unique_ptr<SlcanBus>(new SlcanBus(fd, std::move(name), sock));
    bus->datagram_ = dgram;
    return bus;
}

SlcanBus::SlcanBus(int fd, std::string name, bool isSocket) noexcept
    : fd_(fd), name_(std::move(name)), isSocket_(isSocket) {}

SlcanBus::~SlcanBus() {
    if (fd_ >= 0) ::close(fd_);
    if (slaveFd_ >= 0) ::close(slaveFd_);
    if (!linkPath_.empty()) (void)::unlink(linkPath_.c_str());
}

bool SlcanBus::queue(const char* data, std::size_t n) noexcept {
    if (txLen_ + n > kTxBytes && txPos_ > 0) {
        // Move the unwritten part to the front to make room.
        const std::size_t left = txLen_ - txPos_;
        std::memmove(tx_.data(), tx_.data() + txPos_, left);
        txPos_ = 0;
        txLen_ = left;
    }
    if (txLen_ + n > kTxBytes) return false;
    std::memcpy(tx_.data() + txLen_, data, n);
    txLen_ += n;
    return true;
}

bool SlcanBus::writeSome() noexcept {
    while (txPos_ < txLen_) {
        std::size_t n = txLen_ - txPos_;
        if (datagram_ && n > kMaxDatagram) n = kMaxDatagram;
        const ssize_t w = isSocket_ ? ::send(fd_, tx_.data() + txPos_, n, MSG_NOSIGNAL)
                                    : ::write(fd_, tx_.data() + txPos_, n);
        if (w > 0) {
            txPos_ += static_cast<std::size_t>(w);
            slcan_.bytesWritten += static_cast<std::uint64_t>(w);
            continue;
        }
        if (w < 0 && errno == EINTR) continue;
        if (w < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
        if (w < 0 && datagram_ && errno == ECONNREFUSED) {
            // An ICMP "port unreachable" for an earlier datagram: the peer is not bound (yet, or
            // any more). Before it has said anything this is a start-up: keep the bytes for later.
            if (!heardPeer_) break;
            peerClosed_ = true;
        }
        lastErrno_ = w < 0 ? errno : EIO;
        if (lastErrno_ == EPIPE || lastErrno_ == ECONNRESET || lastErrno_ == EIO) peerClosed_ = true;
        return false;
    }
    if (txPos_ == txLen_) txPos_ = txLen_ = 0;
    return true;
}

IoResult SlcanBus::send(const CanFrame& frame) noexcept {
    char line[can::kSlcanMaxFrameLine + 1];
    static_assert(sizeof line >= can::kSlcanMaxCompactRecord);
    const std::size_t n = compactFrames_
                              ? can::formatSlcanCompact(frame, reinterpret_cast<std::uint8_t*>(line), sizeof line)
                              : can::formatSlcanFrame(frame, line, sizeof line);
    if (n == 0 || peerClosed_) {
        ++counters_.txErrors;
        return IoResult::Error;
    }
    const bool room = txLen_ - txPos_ + n <= kTxBytes;
    if ((!corked_ || !room) && !writeSome()) {  // make room first
        ++counters_.txErrors;
        return IoResult::Error;
    }
    if (!queue(line, n)) {
        ++counters_.txWouldBlock;
        return IoResult::WouldBlock;
    }
    if (!corked_ && !writeSome()) {
        ++counters_.txErrors;
        return IoResult::Error;
    }
    ++counters_.txFrames;
    return IoResult::Done;
}

void SlcanBus::noteReply() noexcept {
    SlcanReplyLine r{};
    r.command = parser_.command();
    const std::size_t n = parser_.commandArgsLength();
    std::memcpy(r.args.data(), parser_.commandArgs(), n);
    r.args[n] = '\0';
    ++slcan_.replies;
    if (replyCount_ == kReplies) {  // full: the oldest goes
        replyHead_ = (replyHead_ + 1) % kReplies;
        --replyCount_;
        ++slcan_.repliesDropped;
    }
    replies_[(replyHead_ + replyCount_) % kReplies] = r;
    ++replyCount_;
}

bool SlcanBus::takeReply(SlcanReplyLine& out) noexcept {
    if (replyCount_ == 0) return false;
    out = replies_[replyHead_];
    replyHead_ = (replyHead_ + 1) % kReplies;
    --replyCount_;
    return true;
}

bool SlcanBus::parseBuffered(CanFrame& frame) noexcept {
    using Event = can::SlcanParser::Event;
    while (rxPos_ < rxLen_) {
        const char c = rx_[rxPos_++];
        switch (parser_.feed(c)) {
            case Event::Frame:
                frame = parser_.frame();
                frame.timestampUs = realtimeMicros();
                return true;
            case Event::Remote:
                ++slcan_.remoteFrames;
                break;
            case Event::Command:
                if ((parser_.command() == 'z' || parser_.command() == 'Z') && parser_.commandArgsLength() == 0) {
                    ++slcan_.frameAcks;
                } else {
                    noteReply();
                }
                break;
            case Event::Ack:
                ++slcan_.acks;
                break;
            case Event::Nack:
                ++slcan_.nacks;
                break;
            case Event::Error:
                ++slcan_.malformedLines;
                ++counters_.rxErrors;
                if (parser_.lastError() == can::SlcanParser::ErrorKind::Overlong) ++slcan_.overlongLines;
                break;
            case Event::None:
                break;
        }
    }
    return false;
}

int SlcanBus::readSome() noexcept {
    if (peerClosed_) return -1;
    if (datagram_) return readDatagrams();
    for (;;) {
        const ssize_t r = ::read(fd_, rx_.data(), rx_.size());
        if (r > 0) {
            rxLen_ = static_cast<std::size_t>(r);
            rxPos_ = 0;
            slcan_.bytesRead += static_cast<std::uint64_t>(r);
            return 1;
        }
        if (r == 0) {  // end of stream: the peer closed (or the terminal hung up)
            peerClosed_ = true;
            return -1;
        }
        if (errno == EINTR) continue;
        if (errno == EAGAIN || errno == EWOULDBLOCK) return 0;
        lastErrno_ = errno;
        if (errno == EIO || errno == ECONNRESET) peerClosed_ = true;  // pty master gone, reset
        ++counters_.rxErrors;
        return -1;
    }
}

int SlcanBus::readDatagrams() noexcept {
    // Up to kBatch datagrams in one call, each into its own slot, then packed into rx_ in order
    // (QEMU writes a datagram per byte the USART sends).
    constexpr std::size_t kBatch = 64;
    constexpr std::size_t kSlot = kRxBytes / kBatch;
    static_assert(kSlot >= 64);
    std::array<mmsghdr, kBatch> msgs{};
    std::array<iovec, kBatch> iov{};
    for (std::size_t i = 0; i < kBatch; ++i) {
        iov[i].iov_base = rxSlots_.data() + i * kSlot;
        iov[i].iov_len = kSlot;
        msgs[i].msg_hdr.msg_iov = &iov[i];
        msgs[i].msg_hdr.msg_iovlen = 1;
    }
    for (;;) {
        const int got = ::recvmmsg(fd_, msgs.data(), kBatch, MSG_DONTWAIT, nullptr);
        if (got > 0) {
            std::size_t n = 0;
            for (int i = 0; i < got; ++i) {
                const std::size_t len = msgs[static_cast<std::size_t>(i)].msg_len;
                if ((msgs[static_cast<std::size_t>(i)].msg_hdr.msg_flags & MSG_TRUNC) != 0) ++counters_.rxErrors;
                std::memmove(rx_.data() + n, rxSlots_.data() + static_cast<std::size_t>(i) * kSlot, len);
                n += len;
            }
            heardPeer_ = true;
            rxLen_ = n;
            rxPos_ = 0;
            slcan_.bytesRead += n;
            return n > 0 ? 1 : 0;  // only empty datagrams: nothing to parse, not an end of stream
        }
        if (errno == EINTR) continue;
        if (errno == EAGAIN || errno == EWOULDBLOCK) return 0;
        if (errno == ECONNREFUSED && !heardPeer_) return 0;  // the peer is still starting
        lastErrno_ = errno;
        if (errno == ECONNREFUSED) peerClosed_ = true;  // it answered before and is gone now
        ++counters_.rxErrors;
        return -1;
    }
}

IoResult SlcanBus::receive(CanFrame& frame) noexcept {
    (void)writeSome();  // keep pending output moving while the caller polls
    if (havePending_) {
        frame = pending_;
        havePending_ = false;
        ++counters_.rxFrames;
        return IoResult::Done;
    }
    for (int i = 0; i < kMaxReadsPerCall; ++i) {
        if (parseBuffered(frame)) {
            ++counters_.rxFrames;
            return IoResult::Done;
        }
        const int r = readSome();
        if (r == 0) return IoResult::WouldBlock;
        if (r < 0) return IoResult::Error;
    }
    return IoResult::WouldBlock;
}

bool SlcanBus::pump() noexcept {
    (void)writeSome();
    if (havePending_) return !peerClosed_;
    for (int i = 0; i < kMaxReadsPerCall; ++i) {
        CanFrame f{};
        if (parseBuffered(f)) {
            pending_ = f;
            havePending_ = true;
            return true;
        }
        const int r = readSome();
        if (r == 0) return true;
        if (r < 0) return false;
    }
    return true;
}

bool SlcanBus::flush(int timeoutMs) noexcept {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeoutMs < 0 ? 0 : timeoutMs);
    for (;;) {
        if (!writeSome()) return false;
        if (pendingTxBytes() == 0) return true;
        const int left = msLeft(deadline, timeoutMs);
        if (left == 0) return false;
        pollfd p{fd_, POLLOUT, 0};
        const int r = ::poll(&p, 1, left);
        if (r < 0 && errno != EINTR) return false;
        if (r > 0 && (p.revents & (POLLERR | POLLHUP | POLLNVAL)) != 0 && (p.revents & POLLOUT) == 0) {
            peerClosed_ = (p.revents & POLLHUP) != 0 || peerClosed_;
            return false;
        }
    }
}

bool SlcanBus::sendCommand(const char* text, int timeoutMs) noexcept {
    if (text == nullptr || peerClosed_) return false;
    const std::size_t n = std::strlen(text);
    if (n == 0) return false;
    const bool addCr = text[n - 1] != '\r';
    if (!writeSome()) return false;
    // Make sure the whole command fits before queueing any of it.
    if (txLen_ - txPos_ + n + (addCr ? 1u : 0u) > kTxBytes) return false;
    if (!queue(text, n)) return false;
    if (addCr && !queue("\r", 1)) return false;
    return flush(timeoutMs);
}

bool SlcanBus::waitReadable(int timeoutMs) noexcept {
    if (havePending_ || rxPos_ < rxLen_ || peerClosed_) return true;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeoutMs < 0 ? 0 : timeoutMs);
    for (;;) {
        (void)writeSome();
        pollfd p{fd_, static_cast<short>(POLLIN | (pendingTxBytes() != 0 ? POLLOUT : 0)), 0};
        const int left = msLeft(deadline, timeoutMs);
        const int r = ::poll(&p, 1, left);
        if (r < 0) return false;  // EINTR included: the caller checks its stop flag
        if (r == 0) return false;
        if ((p.revents & (POLLIN | POLLHUP | POLLERR | POLLNVAL)) != 0) return true;
        if (left == 0) return false;  // only writable, and no time left
    }
}

}  // namespace fsmc::hal::linux_can
