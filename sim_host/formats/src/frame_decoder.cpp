#include "fsmc/sim/frame_decoder.hpp"

#include "fsmc/can/e2e.hpp"
#include "fsmc/can/protocol.hpp"

#include <algorithm>

namespace fsmc::sim {

namespace {

// Units as written in tools/fsmc.dbc (ASCII).
constexpr std::string_view kNm = "N.m";
constexpr std::string_view kRad = "rad";
constexpr std::string_view kRadS = "rad/s";
constexpr std::string_view kRadS2 = "rad/s^2";
constexpr std::string_view kMS2 = "m/s^2";
constexpr std::string_view kGauss = "gauss";
constexpr std::string_view kNone = "";

struct Builder {
    DecodedFrame d{};
    void add(std::string_view name, double value, std::string_view unit) {
        d.signals.at(d.count++) = DecodedSignal{name, value, unit};
    }
    /// The header signals every message ends with.
    void addE2e(const hal::CanFrame& f) {
        add("AliveCounter", static_cast<double>(can::e2eCounterOf(f)), kNone);
        add("CRC", static_cast<double>(f.data[can::kE2eCrcByte]), kNone);
    }
};

template <std::uint32_t Id>
void addTriple(Builder& b, const can::Int16x3Raw<Id>& raw, const std::array<std::string_view, 3>& names,
               double lsb, std::string_view unit) {
    for (std::size_t i = 0; i < 3; ++i) b.add(names[i], can::physicalOf<double>(raw.value[i], lsb), unit);
}

/// A raw sensor frame: its three signals, then its clip flags (ClipX, ClipY, ClipZ).
template <std::uint32_t Id>
void addSensor(Builder& b, const can::SensorRaw<Id>& raw, const std::array<std::string_view, 3>& names,
               double lsb, std::string_view unit) {
    for (std::size_t i = 0; i < 3; ++i) b.add(names[i], can::physicalOf<double>(raw.value[i], lsb), unit);
    b.add("ClipX", static_cast<double>(raw.clipped & 1u), kNone);
    b.add("ClipY", static_cast<double>((raw.clipped >> 1) & 1u), kNone);
    b.add("ClipZ", static_cast<double>((raw.clipped >> 2) & 1u), kNone);
}

/// The signals of one message, decoded; false when the frame is not one of ours.
bool decodeSignals(const hal::CanFrame& f, Builder& b) {
    switch (f.id) {
        case can::kArmCommandId: {
            const auto r = can::unpackArmCommand(f);
            if (!r) return false;
            b.d.message = "ARM_CMD";
            b.add("ArmRequest", static_cast<double>(r->request), kNone);
            return true;
        }
        case can::kMomentCommandId: {
            const auto r = can::unpackMomentCommand(f);
            if (!r) return false;
            b.d.message = "MOMENT_CMD";
            b.add("l", can::momentFromRaw(r->moment[0]), kNm);
            b.add("m", can::momentFromRaw(r->moment[1]), kNm);
            b.add("n", can::momentFromRaw(r->moment[2]), kNm);
            b.add("SatL", static_cast<double>(r->saturated & 1u), kNone);
            b.add("SatM", static_cast<double>((r->saturated >> 1) & 1u), kNone);
            b.add("SatN", static_cast<double>((r->saturated >> 2) & 1u), kNone);
            return true;
        }
        case can::kAttitudeId: {
            const auto r = can::unpackAttitude(f);
            if (!r) return false;
            b.d.message = "ATTITUDE";
            addTriple(b, *r, {"phi", "theta", "psi"}, can::kAttitudeLsb, kRad);
            return true;
        }
        case can::kRatesId: {
            const auto r = can::unpackRates(f);
            if (!r) return false;
            b.d.message = "RATES";
            addTriple(b, *r, {"P", "Q", "R"}, can::kRateLsb, kRadS);
            return true;
        }
        case can::kImuGyroId: {
            const auto r = can::unpackImuGyro(f);
            if (!r) return false;
            b.d.message = "IMU_GYRO";
            addSensor(b, *r, {"p", "q", "r"}, can::kImuGyroLsb, kRadS);
            return true;
        }
        case can::kImuAccelId: {
            const auto r = can::unpackImuAccel(f);
            if (!r) return false;
            b.d.message = "IMU_ACCEL";
            addSensor(b, *r, {"ax", "ay", "az"}, can::kImuAccelLsb, kMS2);
            return true;
        }
        case can::kMagId: {
            const auto r = can::unpackMag(f);
            if (!r) return false;
            b.d.message = "MAG";
            addSensor(b, *r, {"bx", "by", "bz"}, can::kMagLsb, kGauss);
            return true;
        }
        case can::kSetpointId: {
            const auto r = can::unpackSetpoint(f);
            if (!r) return false;
            b.d.message = "SETPOINT";
            addTriple(b, *r, {"phi0", "theta0", "psi0"}, can::kSetpointLsb, kRad);
            return true;
        }
        case can::kFcStatusId: {
            const auto r = can::unpackFcStatus(f);
            if (!r) return false;
            b.d.message = "FC_STATUS";
            b.add("Mode", static_cast<double>(r->mode), kNone);
            b.add("Faults", static_cast<double>(r->faults), kNone);
            b.add("LoopOverruns", static_cast<double>(r->loopOverruns), kNone);
            b.add("SensorFramesRejected", static_cast<double>(r->sensorFramesRejected), kNone);
            return true;
        }
        case can::kFcE2eId: {
            const auto r = can::unpackFcE2e(f);
            if (!r) return false;
            b.d.message = "FC_E2E";
            b.add("RxOk", static_cast<double>(r->ok), kNone);
            b.add("RxRepeated", static_cast<double>(r->repeated), kNone);
            b.add("RxOkSomeLost", static_cast<double>(r->okSomeLost), kNone);
            b.add("RxWrongSequence", static_cast<double>(r->wrongSequence), kNone);
            b.add("RxWrongCrc", static_cast<double>(r->wrongCrc), kNone);
            b.add("RxWrongLength", static_cast<double>(r->wrongLength), kNone);
            return true;
        }
        case can::kFcHealthId: {
            const auto r = can::unpackFcHealth(f);
            if (!r) return false;
            b.d.message = "FC_HEALTH";
            b.add("SetpointsNonFinite", static_cast<double>(r->setpointsNonFinite), kNone);
            b.add("SetpointsPitchAtLimit", static_cast<double>(r->setpointsPitchAtLimit), kNone);
            b.add("SetpointsOutOfRange", static_cast<double>(r->setpointsOutOfRange), kNone);
            b.add("NonFiniteTicks", static_cast<double>(r->nonFiniteTicks), kNone);
            b.add("SaturatedFrames", static_cast<double>(r->saturatedFrames), kNone);
            return true;
        }
        case can::kFcCanId: {
            const auto r = can::unpackFcCan(f);
            if (!r) return false;
            b.d.message = "FC_CAN";
            b.add("BusErrorState", static_cast<double>(r->errorState), kNone);
            b.add("TxErrorCount", static_cast<double>(r->txErrorCount), kNone);
            b.add("RxErrorCount", static_cast<double>(r->rxErrorCount), kNone);
            b.add("BusOffEntries", static_cast<double>(r->busOffEntries), kNone);
            b.add("TxTimedOut", static_cast<double>(r->txTimedOut), kNone);
            b.add("RxFramesLost", static_cast<double>(r->rxFramesLost), kNone);
            return true;
        }
        case can::kFcTargetId: {
            const auto r = can::unpackFcTarget(f);
            if (!r) return false;
            b.d.message = "FC_TARGET";
            addTriple(b, *r, {"phi0", "theta0", "psi0"}, can::kTargetLsb, kRad);
            return true;
        }
        case can::kTelemSId: {
            const auto r = can::unpackTelemS(f);
            if (!r) return false;
            b.d.message = "TELEM_S";
            addTriple(b, *r, {"S1", "S2", "S3"}, can::kSlidingLsb, kRadS);
            return true;
        }
        case can::kTelemEtaId: {
            const auto r = can::unpackTelemEta(f);
            if (!r) return false;
            b.d.message = "TELEM_ETA";
            addTriple(b, *r, {"eta1", "eta2", "eta3"}, can::kEtaLsb, kRadS2);
            return true;
        }
        case can::kTelemSdotId: {
            const auto r = can::unpackTelemSdot(f);
            if (!r) return false;
            b.d.message = "TELEM_SDOT";
            addTriple(b, *r, {"Sdot1", "Sdot2", "Sdot3"}, can::kSdotLsb, kRadS2);
            return true;
        }
        default:
            return false;
    }
}

std::vector<MessageInfo> buildCatalogue() {
    std::vector<MessageInfo> out;
    for (const auto& info : can::kFrames) {
        // Decode a blank frame of each ID: the signal list and units come from the one decoder.
        hal::CanFrame f{};
        f.id = info.id;
        f.dlc = can::kFrameDlc;
        const auto d = decodeFrame(f);
        if (!d) continue;
        MessageInfo m;
        m.id = info.id;
        m.name = d->message;
        m.dlc = can::kFrameDlc;
        for (std::size_t i = 0; i < d->count; ++i) m.signals.push_back({d->signals[i].name, d->signals[i].unit});
        out.push_back(std::move(m));
    }
    return out;
}

}  // namespace

std::optional<DecodedFrame> decodeFrame(const hal::CanFrame& f) {
    if (f.extended || f.dlc != can::kFrameDlc) return std::nullopt;
    Builder b;
    if (!decodeSignals(f, b)) return std::nullopt;
    b.addE2e(f);
    b.d.counter = can::e2eCounterOf(f);
    b.d.flags = can::e2eFlagsOf(f);
    b.d.crcOk = can::e2eCrcOk(f);
    return b.d;
}

const std::vector<MessageInfo>& messageCatalogue() {
    static const std::vector<MessageInfo> catalogue = buildCatalogue();
    return catalogue;
}

std::vector<std::string_view> messageNames() {
    std::vector<std::string_view> names;
    for (const auto& m : messageCatalogue()) names.push_back(m.name);
    return names;
}

const MessageInfo* findMessage(std::uint32_t id) {
    const auto& c = messageCatalogue();
    const auto it = std::find_if(c.begin(), c.end(), [id](const MessageInfo& m) { return m.id == id; });
    return it == c.end() ? nullptr : &*it;
}

std::vector<std::string> qualifiedSignalNames(std::uint32_t id) {
    std::vector<std::string> out;
    if (const MessageInfo* m = findMessage(id)) {
        for (const auto& s : m->signals) {
            std::string q(m->name);
            q += '.';
            q += s.name;
            out.push_back(std::move(q));
        }
    }
    return out;
}

}  // namespace fsmc::sim
