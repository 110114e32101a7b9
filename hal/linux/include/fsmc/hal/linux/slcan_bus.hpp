// A CanBus over an SLCAN (Lawicel) serial line: the flight controller in QEMU (its USART1 on a
// UNIX-domain socket, `-chardev socket,path=P,server=on,wait=off -serial chardev:ID`), or a USB /
// serial SLCAN adapter or a pty (a terminal device, put in raw mode).
//
// Non-blocking: send() formats the frame into the line "tIIILDD..\r" (firmware/include/fsmc/can/
// slcan.hpp) and queues it in a fixed transmit buffer, writing what the descriptor takes; it
// returns WouldBlock only when that buffer cannot take the whole line. receive() reads the
// descriptor into a fixed buffer and parses it one character at a time, returning each data frame
// as it completes; nothing is allocated per frame. The device's other lines are not frames and are
// kept apart: replies with a value ("V1013", "N4242", "F00") in a small queue (takeReply()), OK
// ('\r') and error ('\a') responses and the CANUSB's per-frame "z"/"Z" in counters. Malformed
// lines count as rxErrors (and in slcanCounters()); remote frames, which CanFrame cannot express,
// are dropped and counted.
//
// Frames carry a receive time stamp: the host's CLOCK_REALTIME in µs when the line completed.
//
// A connected datagram socket (adopt(): QEMU's `-chardev udp`, which fsmc-pil uses) carries the
// same byte stream in datagrams: each write goes out as one datagram of at most kMaxDatagram bytes,
// reads take up to 64 waiting datagrams in one recvmmsg(), an empty datagram is not an end of
// stream, and "connection refused" (nothing bound at the peer's port) counts as the peer closing
// only after something came from it (before that, the peer is still starting).
//
// Two PIL link options, both off by default: setCompactFrames() sends data frames as the compact
// binary records of can/slcan.hpp (only to a device that answered "Y1"), and setCorked() queues
// frames without writing them until flush() (or receive(), waitReadable()), so the frames of one
// step leave in one write.
#pragma once

#include "fsmc/can/slcan.hpp"
#include "fsmc/hal/can.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

namespace fsmc::hal::linux_can {

/// What an SLCAN bus counts besides BusCounters.
struct SlcanCounters {
    std::uint64_t bytesRead = 0;
    std::uint64_t bytesWritten = 0;
    std::uint64_t acks = 0;            ///< '\r' responses (OK)
    std::uint64_t nacks = 0;           ///< '\a' responses (error)
    std::uint64_t frameAcks = 0;       ///< "z\r" / "Z\r" (the CANUSB's answer to a transmitted frame)
    std::uint64_t replies = 0;         ///< other command / reply lines ("V1013", ...), queued
    std::uint64_t repliesDropped = 0;  ///< replies lost because the queue was full (oldest dropped)
    std::uint64_t remoteFrames = 0;    ///< remote frames received and dropped
    std::uint64_t malformedLines = 0;  ///< lines the parser rejected (also in rxErrors)
    std::uint64_t overlongLines = 0;   ///< of those, lines longer than the parser's buffer
};

/// One reply line of the device other than OK / error: its first character and the rest.
struct SlcanReplyLine {
    char command = '\0';
    std::array<char, can::SlcanParser::kMaxLine> args{};  ///< NUL-terminated
};

class SlcanBus final : public CanBus {
public:
    /// Open `path`: a UNIX-domain socket is connected to (SOCK_STREAM); a terminal (tty, pty,
    /// USB CDC adapter) is opened and put in raw mode (8N1, no flow control, no echo), at `baud`
    /// when it is non-zero (e.g. 115200; ignored by USB adapters), else at its current speed.
    /// On failure returns nullptr and puts one sentence in `error` (no such path, neither a socket
    /// nor a terminal, connection refused, permission denied, ...).
    [[nodiscard]] static std::unique_ptr<SlcanBus> open(const std::string& path, std::string& error,
                                                        unsigned baud = 0);
    /// Create a pseudo-terminal pair and be its master end; the other node opens the slave end
    /// with open(linkPath): `linkPath` becomes a symbolic link to it (/dev/pts/N; an old link
    /// there is replaced, anything else is refused). The pair is raw (no echo, no line editing);
    /// the bus holds the slave open too, so a peer that closes or has not opened yet is not a
    /// hang-up, and removes the link when destroyed. Two nodes on one machine, no adapter, no
    /// relay process. nullptr and one sentence in `error` on failure.
    [[nodiscard]] static std::unique_ptr<SlcanBus> createPty(const std::string& linkPath, std::string& error);
    /// Take over an already open descriptor (a socketpair() end, an accepted connection, a
    /// connected datagram socket); it is made non-blocking and closed with the bus. `name` appears
    /// in messages. nullptr if fd < 0.
    [[nodiscard]] static std::unique_ptr<SlcanBus> adopt(int fd, std::string name);

    ~SlcanBus() override;
    SlcanBus(const SlcanBus&) = delete;
    SlcanBus& operator=(const SlcanBus&) = delete;

    /// Done when the whole line is queued (and as much of it written as the descriptor takes);
    /// WouldBlock when the transmit buffer cannot take it (txWouldBlock); Error for an invalid
    /// frame, a closed peer or a failed write (txErrors).
    IoResult send(const CanFrame& frame) noexcept override;
    /// Done with the next data frame; WouldBlock when no complete frame is waiting; Error when the
    /// read fails or the peer has closed the connection (peerClosed()). Also pushes pending output.
    IoResult receive(CanFrame& frame) noexcept override;
    [[nodiscard]] const BusCounters& counters() const noexcept override { return counters_; }

    /// Queue a command line and write it out, waiting up to `timeoutMs` for the descriptor to take
    /// it all. `text` is sent as given; a '\r' is added when it does not end in one ("S8" and
    /// "S8\r" both send "S8\r"). False when it does not fit, the write fails or times out.
    bool sendCommand(const char* text, int timeoutMs = 1000) noexcept;

    /// Wait until receive() has input to work on (buffered bytes, new bytes, the peer's hang-up)
    /// or `timeoutMs` passes (-1: forever), writing out pending output meanwhile. True if there is
    /// input (which need not yet be a whole frame).
    bool waitReadable(int timeoutMs) noexcept;
    /// Write out pending output, waiting up to `timeoutMs`. True when nothing is left pending.
    bool flush(int timeoutMs = 0) noexcept;
    [[nodiscard]] std::size_t pendingTxBytes() const noexcept { return txLen_ - txPos_; }

    /// Data frames as compact binary records (can/slcan.hpp) instead of text lines. Only for a
    /// device that answered "Y1" (fsmc's images); commands stay text.
    void setCompactFrames(bool on) noexcept { compactFrames_ = on; }
    [[nodiscard]] bool compactFrames() const noexcept { return compactFrames_; }
    /// Corked: send() queues and writes only when the buffer has no room; flush(), receive() and
    /// waitReadable() write it out (one write, one datagram, for the frames queued meanwhile).
    void setCorked(bool on) noexcept { corked_ = on; }
    [[nodiscard]] bool corked() const noexcept { return corked_; }
    /// Whether the descriptor is a datagram socket (see the header).
    [[nodiscard]] bool datagram() const noexcept { return datagram_; }
    /// Largest datagram a write sends.
    static constexpr std::size_t kMaxDatagram = 1024;

    /// Read and parse what is waiting without handing out frames: replies, acks and errors are
    /// taken in; data frames stay queued for receive(). Returns false when the read failed or the
    /// peer closed. (Parsing stops at the first complete data frame, which receive() returns.)
    bool pump() noexcept;
    /// The oldest queued reply line ("V1013" -> command 'V', args "1013"). False when none.
    bool takeReply(SlcanReplyLine& out) noexcept;

    [[nodiscard]] const SlcanCounters& slcanCounters() const noexcept { return slcan_; }
    [[nodiscard]] const can::SlcanParser& parser() const noexcept { return parser_; }
    [[nodiscard]] bool peerClosed() const noexcept { return peerClosed_; }
    [[nodiscard]] int fd() const noexcept { return fd_; }
    [[nodiscard]] const std::string& name() const noexcept { return name_; }
    /// errno of the last failed read or write (0 if none).
    [[nodiscard]] int lastErrno() const noexcept { return lastErrno_; }

private:
    SlcanBus(int fd, std::string name, bool isSocket) noexcept;
    /// Queue bytes for output; false (nothing queued) when they do not fit.
    bool queue(const char* data, std::size_t n) noexcept;
    /// Write what the descriptor takes now. False on a write error.
    bool writeSome() noexcept;
    /// Parse buffered input until a data frame completes (true, in `frame`) or the buffer is empty.
    bool parseBuffered(CanFrame& frame) noexcept;
    /// Read once into the (empty) input buffer. 1: bytes, 0: would block, -1: error or hang-up.
    int readSome() noexcept;
    /// readSome() of a datagram socket: the waiting datagrams, in order, into the input buffer.
    int readDatagrams() noexcept;
    void noteReply() noexcept;

    int fd_ = -1;
    int slaveFd_ = -1;      ///< createPty(): the slave end held open
    std::string linkPath_;  ///< createPty(): the link removed on destruction
    std::string name_;
    bool isSocket_ = false;  ///< send(MSG_NOSIGNAL) instead of write(): no SIGPIPE on a closed peer
    bool datagram_ = false;  ///< a SOCK_DGRAM socket (adopt)
    bool heardPeer_ = false; ///< datagram: something came from the peer
    bool compactFrames_ = false;
    bool corked_ = false;
    BusCounters counters_{};
    SlcanCounters slcan_{};
    can::SlcanParser parser_{};
    CanFrame pending_{};        ///< a frame pump() parsed, handed out by the next receive()
    bool havePending_ = false;
    bool peerClosed_ = false;
    int lastErrno_ = 0;

    static constexpr std::size_t kRxBytes = 4096;
    static constexpr std::size_t kTxBytes = 8192;
    static constexpr std::size_t kReplies = 16;
    std::array<char, kRxBytes> rx_{};
    std::array<char, kRxBytes> rxSlots_{};  ///< readDatagrams(): one slot per datagram
    std::size_t rxLen_ = 0, rxPos_ = 0;
    std::array<char, kTxBytes> tx_{};
    std::size_t txLen_ = 0, txPos_ = 0;
    std::array<SlcanReplyLine, kReplies> replies_{};
    std::size_t replyHead_ = 0, replyCount_ = 0;
};

}  // namespace fsmc::hal::linux_can
