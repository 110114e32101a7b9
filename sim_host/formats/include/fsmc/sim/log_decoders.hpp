// fsmc-log's decoders, one per protocol (a protocol profile's LogDecoder, protocol_profile.hpp):
// each takes the frames of a bus in order, writes its CSV and prints its summary.
//   FsmcLogDecoder      the fsmc protocol: one row per signal of each frame, every frame's alive
//                       counter and CRC checked (per ID), lost frames counted
//   DronecanLogDecoder  DroneCAN: a promiscuous reassembler (every source, messages and the
//                       service transfers between any two nodes), one row per decoded field,
//                       refused frames counted by reason, and the table of the nodes seen
//                       (NodeStatus, GetNodeInfo's name and unique ID, first/last seen, 3 s
//                       silences) (docs/dronecan.md, "Logging")
// Both keep the CSV's first write error and report it at closeCsv(), so a program can still close
// what it holds and say what it kept.
#pragma once

#include "fsmc/can/e2e.hpp"
#include "fsmc/dronecan/rx.hpp"
#include "fsmc/sim/dronecan_decoder.hpp"
#include "fsmc/hal/can.hpp"

#include <cstdint>
#include <cstdio>
#include <map>
#include <string>

namespace fsmc::sim {

/// A CSV file written row by row that keeps its first error.
class CsvSink {
public:
    CsvSink() = default;
    CsvSink(const CsvSink&) = delete;
    CsvSink& operator=(const CsvSink&) = delete;
    ~CsvSink();
    /// Open `path` (empty: no CSV) and write `header`; false with one sentence in `error`.
    bool open(const std::string& path, const char* header, std::string& error);
    [[nodiscard]] bool isOpen() const noexcept { return file_ != nullptr; }
    /// The file to write rows to, or null when there is none or it has failed.
    [[nodiscard]] std::FILE* rows() const noexcept { return error_.empty() ? file_ : nullptr; }
    /// Note that writing failed (errno says why); only the first failure is kept.
    void noteError();
    [[nodiscard]] bool ok() const noexcept { return error_.empty(); }
    /// Hand the buffered rows to the file; false once writing has failed.
    bool flush();
    /// Flush and close; false with one sentence in `error` if any write, the flush or the close
    /// failed (e.g. "cannot write CSV 'x.csv': No space left on device").
    bool close(std::string& error);

private:
    std::FILE* file_ = nullptr;
    std::string path_, error_;
};

/// A CSV field: as it is, or quoted (doubling the quotes) when it holds a comma, a quote or a line break.
[[nodiscard]] std::string csvQuoted(const std::string& v);

class FsmcLogDecoder {
public:
    /// `t,interface,id,message,alive,e2e,signal,value,unit`
    bool openCsv(const std::string& path, std::string& error);
    /// Decode one frame (and write its CSV rows). False once writing the CSV has failed.
    bool take(const hal::CanFrame& f, const std::string& iface, std::uint64_t tUs);
    bool flushCsv() { return csv_.flush(); }
    bool closeCsv(std::string& error) { return csv_.close(error); }
    /// The summary: frames, and per ID the frames, lost (alive counter), repeated, wrong CRC.
    void report(std::FILE* out) const;
    /// The recording's last line: the socket's drops and the frames lost by alive counter.
    void reportDrops(std::FILE* out, std::uint64_t socketDrops) const;
    /// Lost frames over all IDs, from the alive counters.
    [[nodiscard]] std::uint64_t lost() const;

private:
    CsvSink csv_;
    std::map<std::uint32_t, can::E2eReceiver> rx_;
    std::uint64_t frames_ = 0, unknown_ = 0;
};

/// What fsmc-log knows of one node of a DroneCAN bus (its node ID is the key).
struct DronecanNodeSeen {
    std::uint64_t firstUs = 0, lastUs = 0;  ///< its first and last frame (well-formed ID) [µs, the log's clock]
    std::uint64_t frames = 0;
    bool haveStatus = false;                ///< a NodeStatus was seen; the four below are the last one's
    std::uint32_t uptimeSec = 0;
    std::uint8_t health = 0, mode = 0, subMode = 0;
    std::uint16_t vendorStatus = 0;
    std::uint64_t statusCount = 0, lastStatusUs = 0;
    std::uint64_t silences = 0;             ///< gaps of more than 3 s between two of its NodeStatus
    std::uint64_t longestGapUs = 0;         ///< its longest gap between two NodeStatus
    std::string name, uniqueId;             ///< from a GetNodeInfo response it sent (empty: none seen)
};

class DronecanLogDecoder {
public:
    /// A node silent (no NodeStatus) for longer than this is offline (specification 5,
    /// "Node status reporting": NodeStatus at least once a second, offline after 3 s).
    static constexpr std::uint64_t kOfflineTimeoutUs = 3'000'000;

    DronecanLogDecoder();
    DronecanLogDecoder(const DronecanLogDecoder&) = delete;
    DronecanLogDecoder& operator=(const DronecanLogDecoder&) = delete;
    /// Decode the configurable types at these IDs (before the first take()).
    void setTypeIds(const DronecanTypeIds& ids);
    /// `t,interface,source,destination,kind,type,transfer_id,field,value`
    bool openCsv(const std::string& path, std::string& error);
    /// Feed one frame; a completed transfer writes its rows. False once writing the CSV has failed.
    bool take(const hal::CanFrame& f, const std::string& iface, std::uint64_t tUs);
    bool flushCsv() { return csv_.flush(); }
    bool closeCsv(std::string& error) { return csv_.close(error); }
    /// The summary: frames, accepted, refused by reason, transfers per type.
    void report(std::FILE* out) const;
    /// The recording's last line: the socket's drops.
    void reportDrops(std::FILE* out, std::uint64_t socketDrops) const;
    /// The node table (report() prints it): every node that sent a well-formed frame.
    void reportNodes(std::FILE* out) const;
    [[nodiscard]] const std::map<std::uint8_t, DronecanNodeSeen>& nodes() const noexcept { return nodes_; }
    [[nodiscard]] const dronecan::RxCounters& rxCounters() const noexcept { return rx_.counters(); }

private:
    using Rx = dronecan::Reassembler<32, 400>;
    void noteTransfer(const dronecan::RxTransfer& t, const DronecanDecoded* d);
    CsvSink csv_;
    Rx rx_;
    DronecanTypeIds ids_{};
    std::array<dronecan::KnownType, kDronecanLogTypeCount> types_{};
    std::map<std::uint8_t, DronecanNodeSeen> nodes_;
    std::uint64_t lastFrameUs_ = 0;
    std::size_t allocatorUidBytes_ = 0;
    std::map<std::string, std::uint64_t> transfersByType_;  ///< "kind type" -> transfers
    std::uint64_t frames_ = 0, decodeErrors_ = 0;
};

}  // namespace fsmc::sim
