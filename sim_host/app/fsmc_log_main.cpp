// fsmc-log: record every frame on a CAN bus to a candump-format log (replayable by canplayer,
// readable by python-can's CanutilsLogReader) and decode each message to CSV; detect lost frames
// from the alive counters and from the socket's drop count. On SIGINT/SIGTERM it takes the frames
// the kernel already holds, flushes and closes: the log ends with a complete line and holds every
// frame delivered before the signal. With --decode it decodes an existing candump log offline.
//
// --protocol dronecan: the bus carries DroneCAN; a promiscuous reassembler (every source, messages
// and the service transfers between any two nodes) rebuilds the transfers and the CSV holds one
// row per decoded field (docs/dronecan.md, "Logging"); the summary counts the refused frames by
// reason (the reassembler's RxCounters), and a table of the nodes seen (NodeStatus health, mode and
// uptime, GetNodeInfo's name and unique ID, first/last seen, silences over 3 s).
// --dronecan-type-id fsmc.AttitudeTarget=ID decodes the vendor setpoint at the ID the bus uses
// (default 20720, its DSDL file's).
//
// Exit status: 0 (also after SIGINT/SIGTERM); 1 an error, e.g. a failed write of the log or the
// CSV ("fsmc-log: error: cannot write candump log 'PATH': No space left on device"; the files are
// closed properly up to the failure); 2 bad options; 3 the kernel dropped frames because the
// socket's receive queue was full (SO_RXQ_OVFL): the log is complete as a file but misses frames.
//
//   fsmc-log --can vcan0 --out bus.log --csv bus.csv
//   fsmc-log --decode bus.log --csv bus.csv
//   fsmc-log --protocol dronecan --can vcan0 --out bus.log --csv transfers.csv
//   fsmc-log --protocol dronecan --decode bus.log --dronecan-type-id fsmc.AttitudeTarget=20721
#include "fsmc/hal/linux/socketcan_bus.hpp"
#include "fsmc/sim/candump_log.hpp"
#include "fsmc/sim/cli_common.hpp"
#include "fsmc/sim/dronecan_decoder.hpp"
#include "fsmc/sim/log_decoders.hpp"
#include "fsmc/sim/protocol_profile.hpp"

#include <CLI/CLI.hpp>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <string>
#include <vector>

namespace {

int fail(const std::string& msg, int code = 1) { return fsmc::sim::reportError("fsmc-log", msg, code); }

/// What the command line asks, for either protocol.
struct LogArgs {
    std::string iface, outLog, csvPath, decodePath;
    double duration = 0;
    bool quiet = false;
    fsmc::sim::DronecanTypeIds dronecanIds{};
};

/// Record (or decode) with the protocol profile's decoder (log_decoders.hpp).
template <class Decoder>
int logWith(Decoder& dec, const LogArgs& a) {
    const std::string& iface = a.iface;
    const std::string& outLog = a.outLog;
    const std::string& csvPath = a.csvPath;
    const std::string& decodePath = a.decodePath;
    const double duration = a.duration;
    const bool quiet = a.quiet;
    if constexpr (requires { dec.setTypeIds(a.dronecanIds); }) dec.setTypeIds(a.dronecanIds);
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
        dec.reportDrops(stdout, drops);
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

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"fsmc-log: record a CAN bus to a candump log and decode it to CSV"};
    std::string iface, outLog, csvPath, decodePath, protocol = "fsmc";
    double duration = 0;
    bool quiet = false;
    std::vector<std::string> typeIds;
    auto* canOpt = app.add_option("--can", iface, "CAN interface to record, e.g. vcan0");
    app.add_option("--out", outLog, "candump-format log to write (with --can)");
    app.add_option("--csv", csvPath,
                   "Decoded CSV. fsmc: one row per signal (t, interface, id, message, alive, e2e, signal, value, unit). "
                   "dronecan: one row per field of each transfer (t, interface, source, destination, kind, type, "
                   "transfer_id, field, value; t: the transfer's first frame; destination 0: a broadcast message)");
    app.add_option("--protocol", protocol,
                   "fsmc (the project's frames, checked by alive counter and CRC) or dronecan (transfers from every "
                   "node, messages and services between any nodes, reassembled and decoded; refused frames counted "
                   "by reason)")
        ->check(fsmc::sim::isChoice("protocol"));
    auto* decOpt = app.add_option("--decode", decodePath, "Decode this existing candump log instead of recording")
                       ->check(CLI::ExistingFile);
    app.add_option("--duration", duration, "Stop recording after this many seconds (0: until SIGINT/SIGTERM)")
        ->check(fsmc::sim::numberIn(0.0, 1e7));
    app.add_option("--dronecan-type-id", typeIds,
                   "With --protocol dronecan: decode a vendor type at the ID the bus uses, TYPE=ID (repeatable; "
                   "fsmc.AttitudeTarget=ID, default 20720, a message ID 0..65535 no other decoded type has)");
    app.add_flag("-q,--quiet", quiet, "No summary (nor the node table)");
    canOpt->excludes(decOpt);
    if (const auto rc = fsmc::sim::parseCommandLine(app, argc, argv, "fsmc-log")) return *rc;
    if (iface.empty() && decodePath.empty()) return fail("give --can IF (record) or --decode FILE", 2);
    if (!iface.empty() && outLog.empty() && csvPath.empty()) return fail("--can needs --out FILE and/or --csv FILE", 2);

    fsmc::sim::DronecanTypeIds ids;
    if (!typeIds.empty() && protocol != "dronecan") return fail("--dronecan-type-id needs --protocol dronecan", 2);
    for (const auto& a : typeIds) {
        std::string err;
        if (!fsmc::sim::parseDronecanTypeId(a, ids, err)) return fail(err, 2);
    }

    // The protocol's profile names the decoder (fsmc-log's CSV and summary).
    const LogArgs args{iface, outLog, csvPath, decodePath, duration, quiet, ids};
    return fsmc::sim::withProfile(fsmc::sim::parseProtocol(protocol), [&]<class Profile>(Profile) {
        typename Profile::LogDecoder dec;
        return logWith(dec, args);
    });
}
