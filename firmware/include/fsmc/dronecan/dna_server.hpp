// The allocator of DroneCAN's dynamic node ID allocation, non-redundant (the specification's
// "Dynamic node ID allocation", 6. Application level functions: "Non-redundant allocator"; the
// role ArduPilot's and PX4's flight controllers take on their buses).
//
// Requests (anonymous uavcan.protocol.dynamic_node_id.Allocation messages) are taken as the
// specification's allocator pseudocode takes them:
//   - the state (the unique ID received so far) is reset when a request comes more than
//     FOLLOWUP_TIMEOUT_MS (500 ms) after the last one taken;
//   - a request's stage follows from its unique_id length and first_part_of_unique_id: 6 bytes
//     (MAX_LENGTH_OF_UNIQUE_ID_IN_REQUEST) with the flag: stage 1; 6 without: stage 2; 4 (16 - 2 x 6):
//     stage 3 (16, one CAN FD frame with the flag, is stage 1 and complete); another length, or 4
//     with the flag (which the pseudocode would take as a stage 1 that no stage can follow), is
//     malformed and ignored without a reset; a stage other than the expected one (1 with nothing
//     received, 2 after 6 bytes, 3 after 12) is ignored;
//   - short of 16 bytes, the answer (a broadcast Allocation, node_id 0) carries the unique ID
//     received so far, which the allocatee checks before its next stage;
//   - with all 16, the node ID is allocated and the answer carries it with the whole unique ID.
// Allocation: the node ID already in the table for that unique ID (a node that restarts gets its
// ID again); else the search of the data type's definition (node_id's comment): from the preferred
// ID upward to 125, then from it downward to 1 (no preference: from 125 down), skipping the
// occupied IDs: the server's own, every ID in the table, every ID seen on the bus (NodeStatus or a
// GetNodeInfo answer: static nodes). 126 and 127 are the tools' and never allocated: a preference
// above 125 searches from 125.
//
// The table (unique ID -> node ID, up to N entries) lives in the server and is kept through a
// DnaStorage: load() of the whole table at construction, save() of the whole table after every
// change. A full table refuses new unique IDs (no answer; counted): an allocation that is not
// recorded would not be granted again.
//
// The allocator's duty of monitoring the nodes (the same section): the server takes NodeStatus
// (the ID is occupied) and GetNodeInfo responses (directly, decoding them itself) for the unique ID
// each node reports: a node not in the table is entered with its unique ID; a node that failed to
// answer GetNodeInfo after its retries (NodeMonitor's onInfoFailed, 3 attempts) is entered with a
// zero unique ID (the specification's "mock entry"), so that no dynamic node is given a static
// node's ID. Duplicate node IDs: a GetNodeInfo answer from node X with another unique ID than the
// table's entry for X (two nodes claiming X, or two unique IDs answering for X: the first answer
// made the entry) is counted and raises duplicateDetected(), which the flight controller turns
// into a fault (ArduPilot's "Duplicate node" check through GetNodeInfo).
//
// Firmware rules: no heap, no exceptions, noexcept, fixed size. Every transfer handed to handle()
// is counted once: requests + otherAllocators + nodeStatus + nodeInfo + notTaken.
#pragma once

#include "fsmc/dronecan/dna_client.hpp"
#include "fsmc/dronecan/node_io.hpp"
#include "fsmc/dronecan/transport.hpp"
#include "fsmc/dronecan/types.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

namespace fsmc::dronecan {

/// The highest node ID an allocator grants (126, 127: network maintenance tools).
inline constexpr std::uint8_t kDnaMaxAllocatedNodeId = 125;

/// One row of the allocation table. A zero unique ID is a mock entry: a static node that did not
/// answer GetNodeInfo, whose ID is kept from the dynamic nodes.
struct DnaEntry {
    UniqueId uniqueId{};
    std::uint8_t nodeId = 0;
    [[nodiscard]] constexpr bool mock() const noexcept {
        for (const std::uint8_t b : uniqueId) {
            if (b != 0) return false;
        }
        return true;
    }
    friend constexpr bool operator==(const DnaEntry&, const DnaEntry&) noexcept = default;
};

/// Where the allocation table is kept: the whole table is read once and written after each change.
class DnaStorage {
public:
    virtual ~DnaStorage() = default;
    /// Copies the stored table into `out` (at most out.size() entries); returns how many.
    virtual std::size_t load(std::span<DnaEntry> out) noexcept = 0;
    /// Replaces the stored table by `entries`; false when it could not be stored.
    virtual bool save(std::span<const DnaEntry> entries) noexcept = 0;

protected:
    DnaStorage() = default;
    DnaStorage(const DnaStorage&) = default;
    DnaStorage& operator=(const DnaStorage&) = default;
};

/// The board's storage: RAM. The table is lost at reset and rebuilt from the nodes' requests (a
/// node asks again after every start: a dynamic ID is never persistent on the node, specification).
template <std::size_t N>
class RamDnaStorage final : public DnaStorage {
public:
    std::size_t load(std::span<DnaEntry> out) noexcept override {
        std::size_t n = 0;
        for (; n < size_ && n < out.size(); ++n) out[n] = table_[n];
        return n;
    }
    bool save(std::span<const DnaEntry> entries) noexcept override {
        if (entries.size() > N) return false;
        for (std::size_t i = 0; i < entries.size(); ++i) table_[i] = entries[i];
        size_ = entries.size();
        ++saves_;
        return true;
    }
    [[nodiscard]] std::span<const DnaEntry> entries() const noexcept { return {table_.data(), size_}; }
    [[nodiscard]] std::uint64_t saves() const noexcept { return saves_; }

private:
    std::array<DnaEntry, N> table_{};
    std::size_t size_ = 0;
    std::uint64_t saves_ = 0;
};

// ---- the host's table file: one entry a line --------------------------------------------------
//   <unique ID: 32 hex digits, byte 0 first> <space> <node ID, decimal 1..127>
//   e.g. "44c08b635e05f4bc1096df11a8ba5447 125"; a mock entry has 32 zeros. Lines that are empty
//   or begin with '#' are comments. These two functions are the format; the file is the host's.

inline constexpr std::size_t kDnaLineChars = 32 + 1 + 3;  ///< the longest line, without its newline

/// `e` as a line (no newline) into `out`; returns its length, 0 when `out` is too short.
[[nodiscard]] constexpr std::size_t formatDnaEntry(const DnaEntry& e, std::span<char> out) noexcept {
    constexpr std::string_view kHex = "0123456789abcdef";
    const std::size_t digits = e.nodeId >= 100 ? 3 : e.nodeId >= 10 ? 2 : 1;
    const std::size_t n = 33 + digits;
    if (out.size() < n) return 0;
    for (std::size_t i = 0; i < kUniqueIdBytes; ++i) {
        out[2 * i] = kHex[e.uniqueId[i] >> 4];
        out[2 * i + 1] = kHex[e.uniqueId[i] & 0xFu];
    }
    out[32] = ' ';
    std::uint8_t v = e.nodeId;
    for (std::size_t i = 0; i < digits; ++i) {
        out[n - 1 - i] = static_cast<char>('0' + v % 10);
        v = static_cast<std::uint8_t>(v / 10);
    }
    return n;
}

/// One line of the file: the entry, or nullopt for anything else (a comment included: check
/// dnaLineIsComment first to tell the two apart).
[[nodiscard]] constexpr std::optional<DnaEntry> parseDnaEntry(std::string_view line) noexcept {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.remove_suffix(1);
    if (line.size() < 34 || line.size() > kDnaLineChars || line[32] != ' ') return std::nullopt;
    auto nib = [](char c) -> int {
        if (c >= '0' && c <= '9') return c - '0';
        if (c >= 'a' && c <= 'f') return c - 'a' + 10;
        if (c >= 'A' && c <= 'F') return c - 'A' + 10;
        return -1;
    };
    DnaEntry e{};
    for (std::size_t i = 0; i < kUniqueIdBytes; ++i) {
        const int hi = nib(line[2 * i]);
        const int lo = nib(line[2 * i + 1]);
        if (hi < 0 || lo < 0) return std::nullopt;
        e.uniqueId[i] = static_cast<std::uint8_t>((hi << 4) | lo);
    }
    unsigned v = 0;
    for (std::size_t i = 33; i < line.size(); ++i) {
        if (line[i] < '0' || line[i] > '9') return std::nullopt;
        v = v * 10 + static_cast<unsigned>(line[i] - '0');
    }
    if (v < kMinNodeId || v > kMaxNodeId) return std::nullopt;
    e.nodeId = static_cast<std::uint8_t>(v);
    return e;
}

[[nodiscard]] constexpr bool dnaLineIsComment(std::string_view line) noexcept {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.remove_suffix(1);
    return line.empty() || line.front() == '#';
}

// ---- the server --------------------------------------------------------------------------------

struct DnaServerCounters {
    // Transfers handed to handle(), each in one of these:
    std::uint64_t requests = 0;        ///< anonymous Allocation requests
    std::uint64_t otherAllocators = 0; ///< Allocation messages from another allocator (not answered)
    std::uint64_t nodeStatus = 0;      ///< NodeStatus messages (their IDs are occupied)
    std::uint64_t nodeInfo = 0;        ///< GetNodeInfo responses
    std::uint64_t notTaken = 0;        ///< anything else
    // What became of the requests (each in one):
    std::uint64_t malformed = 0;       ///< did not decode, or a unique_id length no stage has
    std::uint64_t stageMismatch = 0;   ///< not the stage expected next
    std::uint64_t accepted = 0;        ///< taken into the unique ID being received
    // Events:
    std::uint64_t timeouts = 0;        ///< state reset: a request more than 500 ms after the last one taken
    std::uint64_t allocations = 0;     ///< allocations answered (16 bytes received)
    std::uint64_t newEntries = 0;      ///< table entries made (allocations of new unique IDs, static nodes, mock entries)
    std::uint64_t noFreeId = 0;        ///< no node ID left: no answer
    std::uint64_t tableFull = 0;       ///< a new unique ID with the table full: no answer
    std::uint64_t answersSent = 0;     ///< Allocation messages the bus took
    std::uint64_t answersRefused = 0;  ///< answers the bus refused, or that did not fit the queue
    std::uint64_t badNodeInfo = 0;     ///< GetNodeInfo responses that did not decode
    std::uint64_t duplicates = 0;      ///< a node ID answered for by another unique ID than its entry's
    std::uint64_t saveFailures = 0;    ///< DnaStorage::save refused the table
    std::uint64_t storedRejected = 0;  ///< loaded entries dropped: a node ID outside 1..127, or one repeated
};

/// `N`: the table's capacity (entries); `Q`: answers waiting for poll().
template <std::size_t N = 32, std::size_t Q = 4>
class DnaServer {
    static_assert(N > 0 && N <= kMaxNodeId, "1..127 entries");
    static_assert(Q > 0);

public:
    /// `ownNodeId`: the server's node ID (never allocated). Loads the table from `storage`, which
    /// must outlive the server.
    DnaServer(std::uint8_t ownNodeId, DnaStorage& storage) noexcept : own_(ownNodeId), storage_(&storage) {
        std::array<DnaEntry, N> loaded{};
        const std::size_t n = storage.load(loaded);
        for (std::size_t i = 0; i < n && i < N; ++i) {
            const DnaEntry& e = loaded[i];
            if (e.nodeId < kMinNodeId || e.nodeId > kMaxNodeId || findById(e.nodeId) != nullptr ||
                (!e.mock() && findByUid(e.uniqueId) != nullptr)) {
                ++counters_.storedRejected;
                continue;
            }
            table_[size_++] = e;
        }
    }

    /// Every received transfer; returns whether the server took it (an Allocation request or
    /// another allocator's, a NodeStatus, a GetNodeInfo response).
    bool handle(const RxTransfer& t, std::uint64_t nowUs) noexcept {
        if (isMessage<DynamicNodeIdAllocation>(t)) {
            if (t.source != kAnonymousNodeId) {
                ++counters_.otherAllocators;  // the pseudocode: another allocator's answer, ignore
                return true;
            }
            ++counters_.requests;
            onRequest(t, nowUs);
            return true;
        }
        if (isMessage<NodeStatus>(t) && t.source != kAnonymousNodeId) {
            ++counters_.nodeStatus;
            seen_[t.source] = true;
            return true;
        }
        if (isResponse<GetNodeInfo>(t)) {
            ++counters_.nodeInfo;
            onNodeInfo(t);
            return true;
        }
        ++counters_.notTaken;
        return false;
    }

    /// A node that did not answer GetNodeInfo after its retries (NodeMonitor's onInfoFailed): its
    /// ID is entered with a zero unique ID unless the table has it already.
    void noteNodeInfoFailed(std::uint8_t nodeId) noexcept {
        if (nodeId < kMinNodeId || nodeId > kMaxNodeId) return;
        seen_[nodeId] = true;
        if (findById(nodeId) != nullptr) return;
        addEntry(DnaEntry{UniqueId{}, nodeId});
    }

    /// Sends the answers that are due (broadcast Allocation messages, priority 30).
    template <class Io>
    void poll(Io& io, std::uint64_t nowUs) noexcept {
        while (queued_ > 0) {
            const DynamicNodeIdAllocation& m = queue_[head_];
            if (io.publish(m, kDnaPriority, nowUs)) {
                ++counters_.answersSent;
            } else {
                ++counters_.answersRefused;
            }
            head_ = (head_ + 1) % Q;
            --queued_;
        }
    }

    [[nodiscard]] const DnaServerCounters& counters() const noexcept { return counters_; }
    [[nodiscard]] std::span<const DnaEntry> entries() const noexcept { return {table_.data(), size_}; }
    /// True once two nodes were found claiming one node ID (sticky); duplicateNodeId() the last.
    [[nodiscard]] bool duplicateDetected() const noexcept { return duplicate_.has_value(); }
    [[nodiscard]] std::optional<std::uint8_t> duplicateNodeId() const noexcept { return duplicate_; }
    /// The node ID of `uid` in the table, or nullopt.
    [[nodiscard]] std::optional<std::uint8_t> nodeIdOf(const UniqueId& uid) const noexcept {
        const DnaEntry* e = findByUid(uid);
        return e != nullptr ? std::optional<std::uint8_t>(e->nodeId) : std::nullopt;
    }
    /// Whether `nodeId` is taken: the server's, in the table, or seen on the bus.
    [[nodiscard]] bool occupied(std::uint8_t nodeId) const noexcept {
        return nodeId == own_ || seen_[nodeId & kMaxNodeId] || findById(nodeId) != nullptr;
    }
    /// Bytes of unique ID received in the exchange in progress (0, 6 or 12).
    [[nodiscard]] std::size_t receivedBytes() const noexcept { return current_.size; }
    [[nodiscard]] static constexpr std::size_t capacity() noexcept { return N; }

private:
    void onRequest(const RxTransfer& t, std::uint64_t nowUs) noexcept {
        // Reset on timeout (before the stage check, as the specification's pseudocode).
        if (current_.size > 0 && nowUs > lastUs_ + kDnaFollowupTimeoutUs) {
            current_.clear();
            ++counters_.timeouts;
        }
        DynamicNodeIdAllocation m{};
        if (decode(t.payload, m) != Error::None) {
            ++counters_.malformed;
            return;
        }
        const int stage = stageOf(m);
        if (stage == 0) {
            ++counters_.malformed;  // ignored without resetting
            return;
        }
        if (stage != expectedStage() || m.unique_id.size > kUniqueIdBytes - current_.size) {
            ++counters_.stageMismatch;
            return;
        }
        ++counters_.accepted;
        for (std::size_t i = 0; i < m.unique_id.size; ++i) current_.push_back(m.unique_id.items[i]);
        if (current_.size == kUniqueIdBytes) {
            UniqueId uid{};
            for (std::size_t i = 0; i < kUniqueIdBytes; ++i) uid[i] = current_.items[i];
            current_.clear();
            if (const std::optional<std::uint8_t> id = allocate(uid, m.node_id)) {
                DynamicNodeIdAllocation a{};
                a.node_id = *id;
                for (std::size_t i = 0; i < kUniqueIdBytes; ++i) a.unique_id.items[i] = uid[i];
                a.unique_id.size = kUniqueIdBytes;
                ++counters_.allocations;
                enqueue(a);
            }
        } else {
            DynamicNodeIdAllocation a{};
            a.unique_id = current_;
            enqueue(a);
        }
        lastUs_ = nowUs;  // only when the request was taken
    }

    /// 1, 2 or 3; 0 for a length no stage has.
    [[nodiscard]] static int stageOf(const DynamicNodeIdAllocation& m) noexcept {
        const std::size_t n = m.unique_id.size;
        constexpr std::size_t kLast = kUniqueIdBytes - 2 * kDnaBytesPerRequest;
        if (n != kDnaBytesPerRequest && n != kLast && n != kUniqueIdBytes) return 0;
        // The pseudocode takes any of the three lengths with the flag as stage 1; 4 bytes with it
        // would leave a state no stage follows (4 is neither 6 nor 12): refused here as malformed.
        if (m.first_part_of_unique_id) return n == kLast ? 0 : 1;
        if (n == kDnaBytesPerRequest) return 2;
        if (n < kDnaBytesPerRequest) return 3;
        return 0;
    }
    [[nodiscard]] int expectedStage() const noexcept {
        if (current_.size == 0) return 1;
        if (current_.size >= 2 * kDnaBytesPerRequest) return 3;
        if (current_.size >= kDnaBytesPerRequest) return 2;
        return 0;
    }

    [[nodiscard]] std::optional<std::uint8_t> allocate(const UniqueId& uid, std::uint8_t preferred) noexcept {
        if (const DnaEntry* e = findByUid(uid)) {
            // Its ID again; but never the server's own nor a tools' ID (a static node's entry made
            // from GetNodeInfo): such a node gets none (counted) rather than one it must not have.
            if (e->nodeId != own_ && e->nodeId <= kDnaMaxAllocatedNodeId) return e->nodeId;
            ++counters_.noFreeId;
            return std::nullopt;
        }
        if (size_ >= N) {
            ++counters_.tableFull;
            return std::nullopt;
        }
        const std::optional<std::uint8_t> id = findFreeNodeId(preferred);
        if (!id) {
            ++counters_.noFreeId;
            return std::nullopt;
        }
        addEntry(DnaEntry{uid, *id});
        return id;
    }

    /// The data type's search: from the preferred ID (none, or above 125: 125) up to 125, then down to 1.
    [[nodiscard]] std::optional<std::uint8_t> findFreeNodeId(std::uint8_t preferred) const noexcept {
        const unsigned start = preferred > 0 && preferred <= kDnaMaxAllocatedNodeId ? preferred : kDnaMaxAllocatedNodeId;
        for (unsigned c = start; c <= kDnaMaxAllocatedNodeId; ++c) {
            if (!occupied(static_cast<std::uint8_t>(c))) return static_cast<std::uint8_t>(c);
        }
        for (unsigned c = start; c >= kMinNodeId; --c) {
            if (!occupied(static_cast<std::uint8_t>(c))) return static_cast<std::uint8_t>(c);
        }
        return std::nullopt;
    }

    void onNodeInfo(const RxTransfer& t) noexcept {
        GetNodeInfo::Response r{};
        if (t.source < kMinNodeId || decode(t.payload, r) != Error::None) {
            ++counters_.badNodeInfo;
            return;
        }
        seen_[t.source] = true;
        const UniqueId& uid = r.hardware_version.unique_id;
        if (t.source == own_) {  // another node answers with the server's own ID
            ++counters_.duplicates;
            duplicate_ = t.source;
            return;
        }
        if (DnaEntry* e = findById(t.source)) {
            if (e->mock()) {
                bool zero = true;
                for (const std::uint8_t b : uid) zero = zero && b == 0;
                if (!zero && findByUid(uid) == nullptr) {  // the static node answers after all
                    e->uniqueId = uid;
                    save();
                }
            } else if (e->uniqueId != uid) {
                ++counters_.duplicates;
                duplicate_ = t.source;
            }
            return;
        }
        if (findByUid(uid) != nullptr) return;  // a known node under another ID: the table keeps its entry
        if (size_ >= N) {
            ++counters_.tableFull;
            return;
        }
        addEntry(DnaEntry{uid, t.source});
    }

    void addEntry(const DnaEntry& e) noexcept {
        if (size_ >= N) {
            ++counters_.tableFull;
            return;
        }
        table_[size_++] = e;
        ++counters_.newEntries;
        save();
    }
    void save() noexcept {
        if (!storage_->save(entries())) ++counters_.saveFailures;
    }

    void enqueue(const DynamicNodeIdAllocation& a) noexcept {
        if (queued_ >= Q) {
            ++counters_.answersRefused;
            return;
        }
        queue_[(head_ + queued_) % Q] = a;
        ++queued_;
    }

    [[nodiscard]] const DnaEntry* findByUid(const UniqueId& uid) const noexcept {
        for (std::size_t i = 0; i < size_; ++i) {
            if (!table_[i].mock() && table_[i].uniqueId == uid) return &table_[i];
        }
        return nullptr;
    }
    [[nodiscard]] const DnaEntry* findById(std::uint8_t id) const noexcept {
        for (std::size_t i = 0; i < size_; ++i) {
            if (table_[i].nodeId == id) return &table_[i];
        }
        return nullptr;
    }
    [[nodiscard]] DnaEntry* findById(std::uint8_t id) noexcept {
        for (std::size_t i = 0; i < size_; ++i) {
            if (table_[i].nodeId == id) return &table_[i];
        }
        return nullptr;
    }

    std::uint8_t own_;
    DnaStorage* storage_;
    std::array<DnaEntry, N> table_{};
    std::size_t size_ = 0;
    std::array<bool, kMaxNodeId + 1> seen_{};  ///< IDs seen on the bus (NodeStatus, GetNodeInfo)
    BoundedArray<std::uint8_t, kUniqueIdBytes> current_{};
    std::uint64_t lastUs_ = 0;
    std::array<DynamicNodeIdAllocation, Q> queue_{};
    std::size_t head_ = 0;
    std::size_t queued_ = 0;
    std::optional<std::uint8_t> duplicate_{};
    DnaServerCounters counters_{};
};

}  // namespace fsmc::dronecan
