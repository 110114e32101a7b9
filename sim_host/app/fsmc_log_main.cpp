// fsmc-log: record every frame on a CAN bus to a candump-format log (replayable by canplayer,
// readable by python-can's CanutilsLogReader) and decode each message to CSV; detect lost frames
// from the alive counters and from the socket's drop count. On SIGINT/SIGTERM it takes the frames
// the kernel already holds, flushes and closes: the log ends with a complete line and holds every
// frame delivered before the signal. With --decode it decodes an existing candump log offline.
//
// Exit status: 0 (also after SIGINT/SIGTERM); 1 an error, e.g. a failed write of the log or the
// CSV ("fsmc-log: error: cannot write candump log 'PATH': No space left on device"; the files are
// closed properly up to the failure); 2 bad options; 3 the kernel dropped frames because the
// socket's receive queue was full (SO_RXQ_OVFL): the log is complete as a file but misses frames.
//
//   fsmc-log --can vcan0 --out bus.log --csv bus.csv
//   fsmc-log --decode bus.log --csv bus.csv
#include "fsmc/can/e2e.hpp"
#include "fsmc/hal/linux/socketcan_bus.hpp"
#include "fsmc/sim/candump_log.hpp"
#include "fsmc/sim/cli_common.hpp"
#include "fsmc/sim/frame_decoder.hpp"

#include <CLI/CLI.hpp>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <map>
#include <string>

namespace {

int fail(const std::string& msg, int code = 1) { return fsmc::sim::reportError("fsmc-log", msg, code); }

const char* statusName(fsmc::can::E2eStatus s) {
    switch (s) {
        case fsmc::can::E2eStatus::Ok: return "ok";
        case fsmc::can::E2eStatus::Initial: return "initial";
        case fsmc::can::E2eStatus::Repeated: return "repeated";
        case fsmc::can::E2eStatus::OkSomeLost: return "ok_some_lost";
        case fsmc::can::E2eStatus::WrongSequence: return "wrong_sequence";
        case fsmc::can::E2eStatus::WrongCrc: return "wrong_crc";
        case fsmc::can::E2eStatus::WrongLength: return "wrong_length";
    }
    return "?";
}

/// Per-ID alive-counter bookkeeping and the tidy CSV (one row per signal).
class Decoder {
public:
    bool openCsv(const std::string& path, std::string& error) {
        if (path.empty()) return true;
        csvPath_ = path;
        csv_ = std::fopen(path.c_str(), "w");
        if (csv_ == nullptr) {
            error = "cannot open CSV '" + path + "' for writing: " + std::strerror(errno);
            return false;
        }
        (void)std::setvbuf(csv_, nullptr, _IOFBF, 1 << 20);
        if (std::fputs("t,interface,id,message,alive,e2e,signal,value,unit\n", csv_) < 0) noteCsvError();
        return true;
    }
    /// Decode one frame (and write its CSV rows). False once writing the CSV has failed: the
    /// first failure is kept (closeCsv() reports it) and no further rows are written.
    bool take(const fsmc::hal::CanFrame& f, const std::string& iface, std::uint64_t tUs) {
        ++frames_;
        const auto d = fsmc::sim::decodeFrame(f);
        if (!d) {
            ++unknown_;
            if (csv_ != nullptr && csvError_.empty() &&
                std::fprintf(csv_, "%llu.%06llu,%s,0x%03X,,,,,,\n", static_cast<unsigned long long>(tUs / 1000000),
                             static_cast<unsigned long long>(tUs % 1000000), iface.c_str(), f.id) < 0) {
                noteCsvError();
            }
            return csvError_.empty();
        }
        auto it = rx_.find(f.id);
        if (it == rx_.end()) it = rx_.emplace(f.id, fsmc::can::E2eReceiver(f.id, 15)).first;
        const fsmc::can::E2eStatus st = it->second.check(f);
        if (csv_ != nullptr && csvError_.empty()) {
            for (std::size_t i = 0; i < d->count; ++i) {
                const int n = std::fprintf(csv_, "%llu.%06llu,%s,0x%03X,%.*s,%u,%s,%.*s,%.17g,%.*s\n",
                             static_cast<unsigned long long>(tUs / 1000000), static_cast<unsigned long long>(tUs % 1000000),
                             iface.c_str(), f.id, static_cast<int>(d->message.size()), d->message.data(),
                             unsigned{d->counter}, statusName(st), static_cast<int>(d->signals[i].name.size()),
                             d->signals[i].name.data(), d->signals[i].value,
                             static_cast<int>(d->signals[i].unit.size()), d->signals[i].unit.data());
                if (n < 0) {
                    noteCsvError();
                    break;
                }
            }
        }
        return csvError_.empty();
    }
    /// Hand the buffered rows to the file; false once writing the CSV has failed.
    bool flushCsv() {
        if (csv_ != nullptr && csvError_.empty() && std::fflush(csv_) != 0) noteCsvError();
        return csvError_.empty();
    }
    /// Flush and close the CSV; false with one sentence in `error` if any write, the flush or the
    /// close failed (e.g. "cannot write CSV 'x.csv': No space left on device").
    bool closeCsv(std::string& error) {
        if (csv_ == nullptr) {
            if (!csvError_.empty()) error = csvError_;
            return csvError_.empty();
        }
        if (csvError_.empty() && (std::fflush(csv_) != 0 || std::ferror(csv_) != 0)) noteCsvError();
        errno = 0;
        if (std::fclose(csv_) != 0 && csvError_.empty()) {
            csvError_ = "cannot close CSV '" + csvPath_ + "': " + std::strerror(errno != 0 ? errno : EIO);
        }
        csv_ = nullptr;
        if (!csvError_.empty()) error = csvError_;
        return csvError_.empty();
    }
    /// Lost frames over all IDs, from the alive counters.
    [[nodiscard]] std::uint64_t lost() const {
        std::uint64_t n = 0;
        for (const auto& [id, r] : rx_) n += r.counters().framesLost;
        return n;
    }
    void report(std::FILE* out) const {
        std::fprintf(out, "fsmc-log: %llu frames, %llu of unknown IDs\n", static_cast<unsigned long long>(frames_),
                     static_cast<unsigned long long>(unknown_));
        for (const auto& [id, r] : rx_) {
            const auto& c = r.counters();
            const auto* info = fsmc::sim::findMessage(id);
            std::fprintf(out, "  0x%03X %-11.*s frames %llu, lost (alive counter) %llu, repeated %llu, wrong crc %llu\n", id,
                         info ? static_cast<int>(info->name.size()) : 1, info ? info->name.data() : "?",
                         static_cast<unsigned long long>(c.ok + c.initial + c.okSomeLost + c.repeated + c.wrongSequence +
                                                         c.wrongCrc + c.wrongLength),
                         static_cast<unsigned long long>(c.framesLost), static_cast<unsigned long long>(c.repeated),
                         static_cast<unsigned long long>(c.wrongCrc));
        }
    }

private:
    void noteCsvError() {
        const int e = errno != 0 ? errno : EIO;
        if (csvError_.empty()) csvError_ = "cannot write CSV '" + csvPath_ + "': " + std::strerror(e);
    }

    std::FILE* csv_ = nullptr;
    std::string csvPath_, csvError_;
    std::map<std::uint32_t, fsmc::can::E2eReceiver> rx_;
    std::uint64_t frames_ = 0, unknown_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"fsmc-log: record a CAN bus to a candump log and decode it to CSV"};
    std::string iface, outLog, csvPath, decodePath;
    double duration = 0;
    bool quiet = false;
    auto* canOpt = app.add_option("--can", iface, "CAN interface to record, e.g. vcan0");
    app.add_option("--out", outLog, "candump-format log to write (with --can)");
    app.add_option("--csv", csvPath, "Decoded CSV: one row per signal (t, interface, id, message, alive, e2e, signal, value, unit)");
    auto* decOpt = app.add_option("--decode", decodePath, "Decode this existing candump log instead of recording")
                       ->check(CLI::ExistingFile);
    app.add_option("--duration", duration, "Stop recording after this many seconds (0: until SIGINT/SIGTERM)")
        ->check(fsmc::sim::numberIn(0.0, 1e7));
    app.add_flag("-q,--quiet", quiet, "No summary");
    canOpt->excludes(decOpt);
    if (const auto rc = fsmc::sim::parseCommandLine(app, argc, argv, "fsmc-log")) return *rc;
    if (iface.empty() && decodePath.empty()) return fail("give --can IF (record) or --decode FILE", 2);
    if (!iface.empty() && outLog.empty() && csvPath.empty()) return fail("--can needs --out FILE and/or --csv FILE", 2);

    Decoder dec;
    std::string err;
    if (!dec.openCsv(csvPath, err)) return fail(err);

    if (!decodePath.empty()) {
        try {
            fsmc::sim::CandumpReader reader;
            reader.open(decodePath);
            fsmc::sim::CandumpRecord rec;
            bool csvOk = true;
            while (csvOk && reader.next(rec)) csvOk = dec.take(rec.frame, rec.interface, rec.timestampUs);
        } catch (const std::exception& e) {
            return fail(e.what());  // the reader names the file and line
        }
        if (!dec.closeCsv(err)) return fail(err);  // "cannot write CSV 'PATH': <strerror>"
        if (!quiet) dec.report(stdout);
        return 0;
    }

    if (!fsmc::sim::isValidCandumpInterface(iface)) {
        return fail("interface name '" + iface + "' cannot be written to a candump log (1 to 15 characters without "
                    "spaces or '#()')", 2);
    }
    fsmc::hal::linux_can::SocketCanOptions o;
    o.interface = iface;
    // Absorb bursts: a saturated 1 Mbit/s bus carries up to ~9,000 8-byte frames/s (111 bits
    // each without stuffing); 8 MiB (the kernel doubles it; ~1 KiB per queued frame) holds
    // about 2 s of that while the file is written.
    o.rcvbufBytes = 8 << 20;
    auto bus = fsmc::hal::linux_can::SocketCanBus::open(o, err);
    if (!bus) return fail(err);
    fsmc::sim::CandumpLogWriter log;
    if (!outLog.empty()) {
        try {
            log.open(outLog);
        } catch (const std::exception& e) {
            return fail(e.what());
        }
    }
    fsmc::sim::installStopHandlers();

    using Clock = std::chrono::steady_clock;
    const auto t0 = Clock::now();
    auto lastFlush = t0;
    fsmc::hal::CanFrame f;
    // Log and decode one frame; false once writing the log or the CSV has failed.
    // (A frame from SocketCAN is always a valid classic frame and the name was checked above, so
    // write() refuses only when the file has failed.)
    const auto take = [&]() {
        if (log.isOpen() && !log.write(f, iface, f.timestampUs) && log.failed()) return false;
        return dec.take(f, iface, f.timestampUs);
    };
    bool writeFailed = false;
    std::string rxError;
    while (!fsmc::sim::gStopRequested && !writeFailed) {
        const auto now = Clock::now();
        if (duration > 0 && std::chrono::duration<double>(now - t0).count() >= duration) break;
        const auto r = bus->receive(f);
        if (r == fsmc::hal::IoResult::Done) {
            writeFailed = !take();
            continue;
        }
        if (r == fsmc::hal::IoResult::Error) {
            rxError = "receiving on " + iface + " failed: " + std::strerror(bus->lastErrno());
            break;
        }
        // The queue is empty: the moment to hand a second's worth of buffered lines to the file,
        // so that a crash (SIGKILL, power) loses at most about a second of a quiet bus.
        if (now - lastFlush >= std::chrono::seconds(1)) {
            writeFailed = (log.isOpen() && !log.flush()) || !dec.flushCsv();
            lastFlush = now;
        }
        (void)bus->waitReadable(100);
    }
    // Stopped (signal, --duration): take what the kernel already holds, so that every frame it
    // delivered before the stop is in the file, then close everything properly.
    while (!writeFailed && rxError.empty() && bus->receive(f) == fsmc::hal::IoResult::Done) writeFailed = !take();
    (void)bus->syncOverflowCount();
    const bool logOk = !log.isOpen() || log.close();
    const bool csvOk = dec.closeCsv(err);
    const auto drops = bus->counters().rxOverflows;
    if (!quiet) {
        dec.report(stdout);
        std::printf("  socket drops (SO_RXQ_OVFL) %llu, lost by alive counter %llu\n",
                    static_cast<unsigned long long>(drops), static_cast<unsigned long long>(dec.lost()));
    }
    (void)std::fflush(stdout);
    if (!logOk) return fail(log.error());  // "cannot write candump log 'PATH': <strerror>"
    if (!csvOk) return fail(err);
    if (!rxError.empty()) return fail(rxError);
    if (drops != 0) {
        return fail("the kernel dropped " + std::to_string(drops) + " frames on " + iface +
                        " (socket receive queue full, SO_RXQ_OVFL): the log is incomplete",
                    3);
    }
    return 0;
}
