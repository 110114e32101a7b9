#include "fsmc/sim/log_decoders.hpp"

#include "fsmc/sim/dronecan_decoder.hpp"
#include "fsmc/sim/frame_decoder.hpp"

#include <array>
#include <cerrno>
#include <cstring>
#include <string_view>

namespace fsmc::sim {

namespace {

const char* statusName(can::E2eStatus s) {
    switch (s) {
        case can::E2eStatus::Ok: return "ok";
        case can::E2eStatus::Initial: return "initial";
        case can::E2eStatus::Repeated: return "repeated";
        case can::E2eStatus::OkSomeLost: return "ok_some_lost";
        case can::E2eStatus::WrongSequence: return "wrong_sequence";
        case can::E2eStatus::WrongCrc: return "wrong_crc";
        case can::E2eStatus::WrongLength: return "wrong_length";
    }
    return "?";
}

}  // namespace

// ---- CsvSink -----------------------------------------------------------------------------------
CsvSink::~CsvSink() {
    if (file_ != nullptr) (void)std::fclose(file_);
}

bool CsvSink::open(const std::string& path, const char* header, std::string& error) {
    if (path.empty()) return true;
    path_ = path;
    file_ = std::fopen(path.c_str(), "w");
    if (file_ == nullptr) {
        error = "cannot open CSV '" + path + "' for writing: " + std::strerror(errno);
        return false;
    }
    (void)std::setvbuf(file_, nullptr, _IOFBF, 1 << 20);
    if (std::fputs(header, file_) < 0) noteError();
    return true;
}

void CsvSink::noteError() {
    const int e = errno != 0 ? errno : EIO;
    if (error_.empty()) error_ = "cannot write CSV '" + path_ + "': " + std::strerror(e);
}

bool CsvSink::flush() {
    if (file_ != nullptr && error_.empty() && std::fflush(file_) != 0) noteError();
    return error_.empty();
}

bool CsvSink::close(std::string& error) {
    if (file_ == nullptr) {
        if (!error_.empty()) error = error_;
        return error_.empty();
    }
    if (error_.empty() && (std::fflush(file_) != 0 || std::ferror(file_) != 0)) noteError();
    errno = 0;
    if (std::fclose(file_) != 0 && error_.empty()) {
        error_ = "cannot close CSV '" + path_ + "': " + std::strerror(errno != 0 ? errno : EIO);
    }
    file_ = nullptr;
    if (!error_.empty()) error = error_;
    return error_.empty();
}

std::string csvQuoted(const std::string& v) {
    if (v.find_first_of(",\"\r\n") == std::string::npos) return v;
    std::string out = "\"";
    for (const char c : v) {
        out += c;
        if (c == '"') out += '"';
    }
    return out + "\"";
}

// ---- the fsmc protocol -------------------------------------------------------------------------
bool FsmcLogDecoder::openCsv(const std::string& path, std::string& error) {
    return csv_.open(path, "t,interface,id,message,alive,e2e,signal,value,unit\n", error);
}

bool FsmcLogDecoder::take(const hal::CanFrame& f, const std::string& iface, std::uint64_t tUs) {
    ++frames_;
    const auto d = decodeFrame(f);
    if (!d) {
        ++unknown_;
        if (std::FILE* out = csv_.rows(); out != nullptr &&
            std::fprintf(out, "%llu.%06llu,%s,0x%03X,,,,,,\n", static_cast<unsigned long long>(tUs / 1000000),
                         static_cast<unsigned long long>(tUs % 1000000), iface.c_str(), f.id) < 0) {
            csv_.noteError();
        }
        return csv_.ok();
    }
    auto it = rx_.find(f.id);
    if (it == rx_.end()) it = rx_.emplace(f.id, can::E2eReceiver(f.id, 15)).first;
    const can::E2eStatus st = it->second.check(f);
    if (std::FILE* out = csv_.rows()) {
        for (std::size_t i = 0; i < d->count; ++i) {
            const int n = std::fprintf(out, "%llu.%06llu,%s,0x%03X,%.*s,%u,%s,%.*s,%.17g,%.*s\n",
                                       static_cast<unsigned long long>(tUs / 1000000),
                                       static_cast<unsigned long long>(tUs % 1000000), iface.c_str(), f.id,
                                       static_cast<int>(d->message.size()), d->message.data(), unsigned{d->counter},
                                       statusName(st), static_cast<int>(d->signals[i].name.size()),
                                       d->signals[i].name.data(), d->signals[i].value,
                                       static_cast<int>(d->signals[i].unit.size()), d->signals[i].unit.data());
            if (n < 0) {
                csv_.noteError();
                break;
            }
        }
    }
    return csv_.ok();
}

std::uint64_t FsmcLogDecoder::lost() const {
    std::uint64_t n = 0;
    for (const auto& [id, r] : rx_) n += r.counters().framesLost;
    return n;
}

void FsmcLogDecoder::report(std::FILE* out) const {
    std::fprintf(out, "fsmc-log: %llu frames, %llu of unknown IDs\n", static_cast<unsigned long long>(frames_),
                 static_cast<unsigned long long>(unknown_));
    for (const auto& [id, r] : rx_) {
        const auto& c = r.counters();
        const auto* info = findMessage(id);
        const std::uint64_t frames = std::uint64_t{c.ok} + c.initial + c.okSomeLost + c.repeated + c.wrongSequence +
                                     c.wrongCrc + c.wrongLength;
        std::fprintf(out, "  0x%03X %-11.*s frames %llu, lost (alive counter) %llu, repeated %llu, wrong crc %llu\n", id,
                     info ? static_cast<int>(info->name.size()) : 1, info ? info->name.data() : "?",
                     static_cast<unsigned long long>(frames),
                     static_cast<unsigned long long>(c.framesLost), static_cast<unsigned long long>(c.repeated),
                     static_cast<unsigned long long>(c.wrongCrc));
    }
}

void FsmcLogDecoder::reportDrops(std::FILE* out, std::uint64_t socketDrops) const {
    std::fprintf(out, "  socket drops (SO_RXQ_OVFL) %llu, lost by alive counter %llu\n",
                 static_cast<unsigned long long>(socketDrops), static_cast<unsigned long long>(lost()));
}

// ---- DroneCAN ----------------------------------------------------------------------------------
DronecanLogDecoder::DronecanLogDecoder() : rx_(Rx::promiscuous()), types_(dronecanLogTypes()) {}

void DronecanLogDecoder::setTypeIds(const DronecanTypeIds& ids) {
    ids_ = ids;
    types_ = dronecanLogTypes(ids);
}

bool DronecanLogDecoder::openCsv(const std::string& path, std::string& error) {
    return csv_.open(path, "t,interface,source,destination,kind,type,transfer_id,field,value\n", error);
}

namespace {

std::string fieldValue(const DronecanDecoded& d, std::string_view name) {
    for (const auto& f : d.fields) {
        if (f.name == name) return f.value;
    }
    return {};
}

}  // namespace

void DronecanLogDecoder::noteTransfer(const dronecan::RxTransfer& t, const DronecanDecoded* d) {
    if (d == nullptr || !d->error.empty() || t.source == 0) return;
    DronecanNodeSeen& n = nodes_[t.source];
    using K = dronecan::TransferKind;
    if (t.kind == K::Message && d->typeName == "uavcan.protocol.NodeStatus") {
        if (n.haveStatus) {
            const std::uint64_t gap = t.timestampUs - n.lastStatusUs;
            if (gap > kOfflineTimeoutUs) ++n.silences;
            if (gap > n.longestGapUs) n.longestGapUs = gap;
        }
        n.haveStatus = true;
        ++n.statusCount;
        n.lastStatusUs = t.timestampUs;
        n.uptimeSec = static_cast<std::uint32_t>(std::stoul(fieldValue(*d, "uptime_sec")));
        n.health = static_cast<std::uint8_t>(std::stoul(fieldValue(*d, "health")));
        n.mode = static_cast<std::uint8_t>(std::stoul(fieldValue(*d, "mode")));
        n.subMode = static_cast<std::uint8_t>(std::stoul(fieldValue(*d, "sub_mode")));
        n.vendorStatus = static_cast<std::uint16_t>(std::stoul(fieldValue(*d, "vendor_specific_status_code")));
    } else if (t.kind == K::Response && d->typeName == "uavcan.protocol.GetNodeInfo") {
        n.name = fieldValue(*d, "name");
        n.uniqueId = fieldValue(*d, "unique_id");
    } else if (t.kind == K::Message && d->typeName == "uavcan.protocol.dynamic_node_id.Allocation") {
        allocatorUidBytes_ = std::stoul(fieldValue(*d, "unique_id_bytes"));
    }
}

bool DronecanLogDecoder::take(const hal::CanFrame& f, const std::string& iface, std::uint64_t tUs) {
    ++frames_;
    lastFrameUs_ = tUs;
    const dronecan::TypeTable table{types_};
    const dronecan::RxResult r = rx_.feed(f, tUs, table);
    if (r.status != dronecan::RxStatus::Malformed) {
        const auto source = static_cast<std::uint8_t>(f.id & 0x7Fu);
        if (source != 0) {
            DronecanNodeSeen& n = nodes_[source];
            if (n.frames == 0) n.firstUs = tUs;
            n.lastUs = tUs;
            ++n.frames;
        }
    }
    if (!r.complete()) return csv_.ok();
    const dronecan::RxTransfer& t = r.transfer;
    DronecanDecodeContext ctx;
    ctx.anonymous = t.source == 0;
    ctx.allocatorUidBytes = allocatorUidBytes_;
    const auto d = decodeDronecanTransfer(t.dataTypeId, t.kind, t.payload, ids_, ctx);
    noteTransfer(t, d ? &*d : nullptr);
    const std::string kind(transferKindName(t.kind));
    // The table holds only decodable types, so d is always set; guard anyway.
    const std::string type = d ? std::string(d->typeName) : std::to_string(t.dataTypeId);
    ++transfersByType_[kind + " " + type];
    if (d && !d->error.empty()) ++decodeErrors_;
    std::FILE* out = csv_.rows();
    if (out == nullptr) return csv_.ok();
    char head[160];
    std::snprintf(head, sizeof head, "%llu.%06llu,%s,%u,%u,%s,%s,%u,", static_cast<unsigned long long>(t.timestampUs / 1000000),
                  static_cast<unsigned long long>(t.timestampUs % 1000000), iface.c_str(), unsigned{t.source},
                  unsigned{t.destination}, kind.c_str(), type.c_str(), unsigned{t.transferId});
    const auto row = [&](const std::string& field, const std::string& value) {
        if (std::fprintf(out, "%s%s,%s\n", head, csvQuoted(field).c_str(), csvQuoted(value).c_str()) < 0) {
            csv_.noteError();
            return false;
        }
        return true;
    };
    if (!d) {
        row("(error)", "unknown type");
    } else if (!d->error.empty()) {
        row("(error)", d->error);
    } else if (d->fields.empty()) {
        row("", "");  // a transfer without fields (e.g. the GetNodeInfo request)
    } else {
        for (const auto& fld : d->fields) {
            if (!row(fld.name, fld.value)) break;
        }
    }
    return csv_.ok();
}

void DronecanLogDecoder::report(std::FILE* out) const {
    const auto& c = rx_.counters();
    std::fprintf(out, "fsmc-log: %llu frames (dronecan), %llu accepted, %llu refused, %llu transfers, %llu undecodable\n",
                 static_cast<unsigned long long>(frames_), static_cast<unsigned long long>(c.accepted),
                 static_cast<unsigned long long>(c.refused()), static_cast<unsigned long long>(c.transfers),
                 static_cast<unsigned long long>(decodeErrors_));
    std::fprintf(out,
                 "  refused: malformed %llu, unknown type %llu, missing start %llu, bad toggle %llu, wrong transfer id %llu, "
                 "crc mismatch %llu, overlong %llu, no slot %llu, table full %llu, not for us %llu\n",
                 static_cast<unsigned long long>(c.malformed), static_cast<unsigned long long>(c.unknownType),
                 static_cast<unsigned long long>(c.missingStart), static_cast<unsigned long long>(c.badToggle),
                 static_cast<unsigned long long>(c.wrongTransferId), static_cast<unsigned long long>(c.crcMismatch),
                 static_cast<unsigned long long>(c.overlong), static_cast<unsigned long long>(c.noSlot),
                 static_cast<unsigned long long>(c.tableFull), static_cast<unsigned long long>(c.notForUs));
    std::fprintf(out, "  abandoned transfers %llu, in progress at the end %zu, single frames without a slot %llu\n",
                 static_cast<unsigned long long>(c.abandoned), rx_.busySlots(),
                 static_cast<unsigned long long>(c.stateless));
    if (ids_.attitudeTarget != DronecanTypeIds{}.attitudeTarget) {
        std::fprintf(out, "  fsmc.AttitudeTarget decoded at data type ID %u\n", unsigned{ids_.attitudeTarget});
    }
    for (const auto& [name, n] : transfersByType_) {
        std::fprintf(out, "  %-48s transfers %llu\n", name.c_str(), static_cast<unsigned long long>(n));
    }
    reportNodes(out);
}

namespace {

std::string healthName(unsigned h) {
    switch (h) {
        case 0: return "OK";
        case 1: return "WARNING";
        case 2: return "ERROR";
        case 3: return "CRITICAL";
        default: return "health " + std::to_string(h);
    }
}
std::string modeName(unsigned m) {
    switch (m) {
        case 0: return "OPERATIONAL";
        case 1: return "INITIALIZATION";
        case 2: return "MAINTENANCE";
        case 3: return "SOFTWARE_UPDATE";
        case 7: return "OFFLINE";
        default: return "mode " + std::to_string(m);
    }
}
std::string seconds(std::uint64_t us) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%llu.%06llu", static_cast<unsigned long long>(us / 1000000),
                  static_cast<unsigned long long>(us % 1000000));
    return buf;
}

}  // namespace

void DronecanLogDecoder::reportNodes(std::FILE* out) const {
    std::fprintf(out, "  nodes seen: %zu (offline: no NodeStatus for more than 3 s)\n", nodes_.size());
    for (const auto& [id, n] : nodes_) {
        std::fprintf(out, "  node %3u: frames %llu, first %s s, last %s s", unsigned{id},
                     static_cast<unsigned long long>(n.frames), seconds(n.firstUs).c_str(), seconds(n.lastUs).c_str());
        if (n.haveStatus) {
            const std::uint64_t sinceLast = lastFrameUs_ - n.lastStatusUs;
            std::fprintf(out, "; NodeStatus %llu: health %s, mode %s, sub_mode %u, uptime %lu s, vendor code 0x%04X; "
                              "silent > 3 s %llu times (longest gap %s s)%s",
                         static_cast<unsigned long long>(n.statusCount), healthName(n.health).c_str(),
                         modeName(n.mode).c_str(),
                         unsigned{n.subMode}, static_cast<unsigned long>(n.uptimeSec), unsigned{n.vendorStatus},
                         static_cast<unsigned long long>(n.silences), seconds(n.longestGapUs).c_str(),
                         sinceLast > kOfflineTimeoutUs ? (", offline at the end (silent " + seconds(sinceLast) + " s)").c_str()
                                                       : "");
        } else {
            std::fprintf(out, "; no NodeStatus");
        }
        if (!n.name.empty() || !n.uniqueId.empty()) {
            std::fprintf(out, "; name %s, unique_id %s", n.name.c_str(), n.uniqueId.c_str());
        }
        std::fprintf(out, "\n");
    }
}

void DronecanLogDecoder::reportDrops(std::FILE* out, std::uint64_t socketDrops) const {
    std::fprintf(out, "  socket drops (SO_RXQ_OVFL) %llu\n", static_cast<unsigned long long>(socketDrops));
}

}  // namespace fsmc::sim
