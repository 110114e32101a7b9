// vcan_burst: the traffic source and the checker of tests/vcan/cases/log_burst.sh.
//
//   vcan_burst send IFACE RATE SECONDS [ID]
//       Sends RATE x SECONDS classic 8-byte standard frames (ID hex, default 7A5) whose payload is
//       a 64-bit little-endian sequence counter from 0 (cangen -D i's layout), paced on absolute
//       CLOCK_MONOTONIC deadlines every millisecond: at each deadline it sends the frames owed
//       since the start, so the average rate is RATE exactly even when the sleeps overshoot
//       (cangen -g sleeps relative gaps and drifts: in the TCG VM `-g 0.111` gives ~750 frames/s).
//       A send refused with ENOBUFS/EAGAIN waits for the socket (poll) and is retried, never
//       skipped. It pins itself to one CPU (frames from a migrating sender can reach receivers out
//       of order). Prints one line: frames sent, seconds, rate achieved, largest batch, retries.
//   vcan_burst check LOG ID (--count N | --prefix)
//       Reads LOG with the project's candump parser (fsmc::sim::CandumpReader) and checks that
//       every line is a frame of ID with 8 bytes, that the counters are 0, 1, 2, ... with no gap
//       and no duplicate, that the file ends with a newline (no torn last line), and that there
//       are exactly N frames (--count) or at least one (--prefix: a gap-free prefix of a burst).
//       When the counters are not consecutive it says how: missing, duplicated, out of order.
//       Prints one line with the figures; exit 0 if all holds, 1 otherwise (with the reason).
#include "fsmc/sim/candump_log.hpp"

#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sched.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>
#include <vector>

namespace {

int usage() {
    std::fputs("usage: vcan_burst send IFACE RATE SECONDS [ID]\n"
               "       vcan_burst check LOG ID (--count N | --prefix)\n",
               stderr);
    return 2;
}

double nowS() {
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

int send(const char* iface, double rate, double seconds, std::uint32_t id) {
    const int fd = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (fd < 0) {
        std::fprintf(stderr, "vcan_burst: socket: %s\n", std::strerror(errno));
        return 1;
    }
    // Nothing to receive on this socket.
    (void)::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, nullptr, 0);
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = static_cast<int>(::if_nametoindex(iface));
    if (addr.can_ifindex == 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) {
        std::fprintf(stderr, "vcan_burst: cannot bind to %s: %s\n", iface, std::strerror(errno));
        return 1;
    }
    // Stay on one CPU: vcan hands each frame to the receive path on the sending CPU's backlog
    // (netif_rx), so a sender that migrates between CPUs in mid-batch can have its frames
    // delivered out of order (seen in the 2-CPU VM: counter 1 logged before 0). Best effort.
    cpu_set_t cpus;
    CPU_ZERO(&cpus);
    const int cpu = sched_getcpu();
    CPU_SET(cpu >= 0 ? cpu : 0, &cpus);
    if (sched_setaffinity(0, sizeof cpus, &cpus) != 0) {
        std::fprintf(stderr, "vcan_burst: note: cannot pin to one CPU (%s)\n", std::strerror(errno));
    }
    const auto total = static_cast<std::uint64_t>(std::llround(rate * seconds));
    std::uint64_t sent = 0, retries = 0, maxBatch = 0;
    timespec start{};
    clock_gettime(CLOCK_MONOTONIC, &start);
    const double t0 = static_cast<double>(start.tv_sec) + static_cast<double>(start.tv_nsec) * 1e-9;
    timespec deadline = start;
    can_frame cf{};
    cf.can_id = id & CAN_SFF_MASK;
    cf.len = 8;
    while (sent < total) {
        const double owed = std::floor((nowS() - t0) * rate) + 1;
        const std::uint64_t due = owed >= static_cast<double>(total) ? total : static_cast<std::uint64_t>(owed);
        const std::uint64_t batch = due > sent ? due - sent : 0;
        if (batch > maxBatch) maxBatch = batch;
        while (sent < due) {
            for (int i = 0; i < 8; ++i) cf.data[i] = static_cast<std::uint8_t>(sent >> (8 * i));
            const ssize_t n = ::write(fd, &cf, sizeof cf);
            if (n == static_cast<ssize_t>(sizeof cf)) {
                ++sent;
                continue;
            }
            if (n < 0 && (errno == ENOBUFS || errno == EAGAIN || errno == EINTR)) {
                ++retries;
                pollfd p{fd, POLLOUT, 0};
                (void)::poll(&p, 1, 10);
                continue;
            }
            std::fprintf(stderr, "vcan_burst: write on %s after %llu frames: %s\n", iface,
                         static_cast<unsigned long long>(sent), n < 0 ? std::strerror(errno) : "short write");
            return 1;
        }
        if (sent == total) break;
        deadline.tv_nsec += 1000000;
        if (deadline.tv_nsec >= 1000000000) {
            deadline.tv_nsec -= 1000000000;
            ++deadline.tv_sec;
        }
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &deadline, nullptr) == EINTR) {
        }
    }
    const double took = nowS() - t0;
    std::printf("vcan_burst: sent %llu frames in %.3f s (%.0f frames/s; target %.0f), largest batch %llu, "
                "ENOBUFS retries %llu\n",
                static_cast<unsigned long long>(sent), took, static_cast<double>(sent) / took, rate,
                static_cast<unsigned long long>(maxBatch), static_cast<unsigned long long>(retries));
    ::close(fd);
    return 0;
}

int check(const std::string& path, std::uint32_t id, bool prefix, std::uint64_t want) {
    // A torn last line would parse as a shorter frame or fail; look at the last byte first.
    std::FILE* raw = std::fopen(path.c_str(), "rb");
    if (raw == nullptr) {
        std::fprintf(stderr, "vcan_burst: cannot open %s: %s\n", path.c_str(), std::strerror(errno));
        return 1;
    }
    long size = 0;
    int last = '\n';
    if (std::fseek(raw, 0, SEEK_END) == 0 && (size = std::ftell(raw)) > 0 && std::fseek(raw, -1, SEEK_END) == 0) {
        last = std::fgetc(raw);
    }
    (void)std::fclose(raw);
    if (last != '\n') {
        std::printf("vcan_burst: %s: the last line is torn (no newline at the end)\n", path.c_str());
        return 1;
    }

    fsmc::sim::CandumpReader reader;
    try {
        reader.open(path);
    } catch (const std::exception& e) {
        std::printf("vcan_burst: %s\n", e.what());
        return 1;
    }
    // Every counter seen, so that a failure says what happened: frames missing, duplicated, or
    // delivered out of order (which is the kernel's doing, not the logger's: see send()).
    fsmc::sim::CandumpRecord rec;
    std::vector<bool> seen;
    std::uint64_t n = 0, dups = 0, outOfOrder = 0, maxSeq = 0, firstUs = 0, lastUs = 0;
    std::size_t firstBad = 0;
    auto next = [&] {
        try {
            return reader.next(rec);
        } catch (const std::exception& e) {
            std::printf("vcan_burst: %s\n", e.what());
            std::exit(1);
        }
    };
    while (next()) {
        if (rec.frame.id != id || rec.frame.extended || rec.frame.dlc != 8 || rec.remote) {
            std::printf("vcan_burst: %s:%zu: not an 8-byte frame of ID %03X\n", path.c_str(), reader.lineNumber(), id);
            return 1;
        }
        std::uint64_t seq = 0;
        for (int i = 7; i >= 0; --i) seq = (seq << 8) | rec.frame.data[static_cast<std::size_t>(i)];
        if (seq > 100000000u) {
            std::printf("vcan_burst: %s:%zu: counter %llu is beyond any burst\n", path.c_str(), reader.lineNumber(),
                        static_cast<unsigned long long>(seq));
            return 1;
        }
        if (seq >= seen.size()) seen.resize(static_cast<std::size_t>(seq) + 1, false);
        if (seen[static_cast<std::size_t>(seq)]) ++dups;
        seen[static_cast<std::size_t>(seq)] = true;
        if (seq != n && firstBad == 0) firstBad = reader.lineNumber();
        if (n > 0 && seq < maxSeq) ++outOfOrder;
        if (seq > maxSeq) maxSeq = seq;
        if (n == 0) firstUs = rec.timestampUs;
        lastUs = rec.timestampUs;
        ++n;
    }
    std::uint64_t missing = 0;
    for (const bool b : seen) missing += b ? 0 : 1;
    const double span = static_cast<double>(lastUs - firstUs) * 1e-6;
    const bool consecutive = firstBad == 0;
    std::printf("vcan_burst: %s: %llu frames, ", path.c_str(), static_cast<unsigned long long>(n));
    if (consecutive) {
        std::printf("counters 0..%lld consecutive", static_cast<long long>(n) - 1);
    } else {
        std::printf("NOT consecutive from line %zu: %llu missing below the highest (%llu), %llu duplicates, %llu out of "
                    "order",
                    firstBad, static_cast<unsigned long long>(missing), static_cast<unsigned long long>(maxSeq),
                    static_cast<unsigned long long>(dups), static_cast<unsigned long long>(outOfOrder));
    }
    std::printf(", %.3f s from first to last (%.0f frames/s)\n", span,
                span > 0 ? static_cast<double>(n - 1) / span : 0.0);
    if (!consecutive) return 1;
    if (prefix ? n == 0 : n != want) {
        std::printf("vcan_burst: %s: %llu frames, want %s%llu\n", path.c_str(), static_cast<unsigned long long>(n),
                    prefix ? "at least " : "", static_cast<unsigned long long>(prefix ? 1 : want));
        return 1;
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc >= 5 && std::strcmp(argv[1], "send") == 0 && argc <= 6) {
        const double rate = std::atof(argv[3]), seconds = std::atof(argv[4]);
        const auto id = static_cast<std::uint32_t>(std::strtoul(argc == 6 ? argv[5] : "7A5", nullptr, 16));
        if (!(rate > 0) || !(seconds > 0)) return usage();
        return send(argv[2], rate, seconds, id);
    }
    if (argc >= 5 && std::strcmp(argv[1], "check") == 0) {
        const auto id = static_cast<std::uint32_t>(std::strtoul(argv[3], nullptr, 16));
        if (std::strcmp(argv[4], "--prefix") == 0 && argc == 5) return check(argv[2], id, true, 0);
        if (std::strcmp(argv[4], "--count") == 0 && argc == 6) {
            return check(argv[2], id, false, std::strtoull(argv[5], nullptr, 10));
        }
    }
    return usage();
}
