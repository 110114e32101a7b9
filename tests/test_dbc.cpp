// tools/fsmc.dbc and the C++ codec agree. The DBC is parsed here (a small hand-written parser for
// its BO_ and SG_ lines, no std::regex); every DBC message exists in decodeFrame with the same ID,
// DLC, signal names, order and units; for 5,000 random payloads per message every signal decoded
// the DBC way (bits start|length@1+/-, scale, offset) equals decodeFrame's value exactly; and every
// frame of the codec is in the DBC, no other ID decodes.
#include "fsmc/can/e2e.hpp"
#include "fsmc/can/protocol.hpp"
#include "fsmc/sim/frame_decoder.hpp"
#include "fsmc/sim/log_decoders.hpp"
#include "support/read_back.hpp"

#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

namespace {

using namespace fsmc;

struct DbcSignal {
    std::string name;
    int start = 0;
    int length = 0;
    bool littleEndian = true;
    bool isSigned = false;
    double factor = 1.0;
    double offset = 0.0;
    double min = 0.0;
    double max = 0.0;
    std::string unit;
    std::vector<std::string> receivers;
};

struct DbcMessage {
    std::uint32_t id = 0;
    std::string name;
    int dlc = 0;
    std::string sender;
    std::vector<DbcSignal> signals;
};

struct Dbc {
    std::string firstLine;
    std::vector<std::string> nodes;
    bool hasNs = false;
    bool hasBs = false;
    std::vector<DbcMessage> messages;
    std::vector<std::string> otherLines;  // CM_, BA_*, VAL_ (checked for references)
};

std::vector<std::string> split(const std::string& s, char sep) {
    std::vector<std::string> out;
    std::string item;
    std::istringstream in(s);
    while (std::getline(in, item, sep))
        if (!item.empty()) out.push_back(item);
    return out;
}

/// A cursor over one line; every expectation failure marks the line as unparsed.
struct Cursor {
    const std::string& s;
    std::size_t i = 0;
    bool ok = true;

    bool eat(std::string_view lit) {
        if (ok && s.compare(i, lit.size(), lit) == 0) {
            i += lit.size();
            return true;
        }
        ok = false;
        return false;
    }
    std::string ident() {
        const std::size_t b = i;
        while (i < s.size() && (std::isalnum(static_cast<unsigned char>(s[i])) != 0 || s[i] == '_')) ++i;
        if (i == b || std::isdigit(static_cast<unsigned char>(s[b])) != 0) ok = false;
        return s.substr(b, i - b);
    }
    std::string until(char c) {
        const std::size_t e = s.find(c, i);
        if (e == std::string::npos) {
            ok = false;
            return {};
        }
        std::string out = s.substr(i, e - i);
        i = e;
        return out;
    }
    double number() {
        if (!ok) return 0.0;
        const char* begin = s.c_str() + i;
        char* stop = nullptr;
        const double v = std::strtod(begin, &stop);
        if (stop == begin) ok = false;
        i += static_cast<std::size_t>(stop - begin);
        return v;
    }
    long integer() {
        const double v = number();
        if (v != std::floor(v)) ok = false;
        return static_cast<long>(v);
    }
    char one() {
        if (i >= s.size()) {
            ok = false;
            return 0;
        }
        return s[i++];
    }
    std::string rest() {
        std::string r = s.substr(std::min(i, s.size()));
        while (!r.empty() && std::isspace(static_cast<unsigned char>(r.back())) != 0) r.pop_back();
        i = s.size();
        return r;
    }
};

// BO_ <id> <name>: <dlc> <sender>
std::optional<DbcMessage> parseBo(const std::string& line) {
    Cursor c{line};
    DbcMessage m;
    c.eat("BO_ ");
    m.id = static_cast<std::uint32_t>(c.integer());
    c.eat(" ");
    m.name = c.ident();
    c.eat(": ");
    m.dlc = static_cast<int>(c.integer());
    c.eat(" ");
    m.sender = c.ident();
    if (!c.rest().empty()) c.ok = false;
    return c.ok ? std::optional<DbcMessage>(m) : std::nullopt;
}

//  SG_ <name> : <start>|<length>@<1|0><+|-> (<factor>,<offset>) [<min>|<max>] "<unit>" <rx>,<rx>
std::optional<DbcSignal> parseSg(const std::string& line) {
    Cursor c{line};
    DbcSignal s;
    c.eat(" SG_ ");
    s.name = c.ident();
    c.eat(" : ");
    s.start = static_cast<int>(c.integer());
    c.eat("|");
    s.length = static_cast<int>(c.integer());
    c.eat("@");
    const char order = c.one();
    const char sign = c.one();
    if ((order != '0' && order != '1') || (sign != '+' && sign != '-')) c.ok = false;
    s.littleEndian = order == '1';
    s.isSigned = sign == '-';
    c.eat(" (");
    s.factor = c.number();
    c.eat(",");
    s.offset = c.number();
    c.eat(") [");
    s.min = c.number();
    c.eat("|");
    s.max = c.number();
    c.eat("] \"");
    s.unit = c.until('"');
    c.eat("\" ");
    s.receivers = split(c.rest(), ',');
    if (s.receivers.empty()) c.ok = false;
    return c.ok ? std::optional<DbcSignal>(s) : std::nullopt;
}

Dbc parseDbc(const std::string& path) {
    std::ifstream in(path);
    EXPECT_TRUE(in.good()) << path;
    Dbc dbc;
    std::string line;
    bool first = true;
    while (std::getline(in, line)) {
        if (!line.empty() && line.back() == '\r') line.pop_back();
        if (first) {
            dbc.firstLine = line;
            first = false;
        }
        if (line.rfind("BO_ ", 0) == 0) {
            const auto m = parseBo(line);
            if (!m) {
                ADD_FAILURE() << "unparsed BO_ line: " << line;
                continue;
            }
            dbc.messages.push_back(*m);
        } else if (line.rfind(" SG_ ", 0) == 0) {
            const auto sig = parseSg(line);
            if (!sig || dbc.messages.empty()) {
                ADD_FAILURE() << "unparsed or orphan SG_ line: " << line;
                continue;
            }
            dbc.messages.back().signals.push_back(*sig);
        } else if (line.find("SG_ ") != std::string::npos && line.rfind("CM_ ", 0) != 0) {
            ADD_FAILURE() << "misplaced SG_ line: " << line;
        } else if (line.rfind("NS_ :", 0) == 0) {
            dbc.hasNs = true;
        } else if (line.rfind("BS_:", 0) == 0) {
            dbc.hasBs = true;
        } else if (line.rfind("BU_:", 0) == 0) {
            std::istringstream nodes(line.substr(4));
            std::string n;
            while (nodes >> n) dbc.nodes.push_back(n);
        } else if (line.rfind("CM_ ", 0) == 0 || line.rfind("BA_", 0) == 0 || line.rfind("VAL_ ", 0) == 0) {
            dbc.otherLines.push_back(line);
        }
    }
    return dbc;
}

const Dbc& dbc() {
    static const Dbc d = parseDbc(std::string(FSMC_SOURCE_DIR) + "/tools/fsmc.dbc");
    return d;
}

/// The DBC's decoding of one signal: Intel (little-endian) bit field, sign extension, scale, offset.
double dbcDecode(const DbcSignal& s, const hal::CanFrame& f) {
    std::uint64_t payload = 0;
    for (std::size_t i = 0; i < 8; ++i) payload |= std::uint64_t{f.data[i]} << (8 * i);
    const std::uint64_t mask = s.length == 64 ? ~0ull : ((1ull << s.length) - 1);
    const std::uint64_t raw = (payload >> s.start) & mask;
    double value;
    if (s.isSigned && (raw >> (s.length - 1)) != 0) {
        value = static_cast<double>(static_cast<std::int64_t>(raw) - (std::int64_t{1} << s.length));
    } else {
        value = static_cast<double>(raw);
    }
    return value * s.factor + s.offset;
}

hal::CanFrame randomFrame(std::uint32_t id, std::mt19937_64& rng) {
    hal::CanFrame f{};
    f.id = id;
    f.dlc = 8;
    const std::uint64_t bits = rng();
    for (std::size_t i = 0; i < 8; ++i) f.data[i] = static_cast<std::uint8_t>(bits >> (8 * i));
    return f;
}

TEST(Dbc, HasTheVectorStructure) {
    const Dbc& d = dbc();
    EXPECT_EQ(d.firstLine.rfind("VERSION \"", 0), 0u) << d.firstLine;
    EXPECT_TRUE(d.hasNs);
    EXPECT_TRUE(d.hasBs);
    EXPECT_EQ(d.nodes, (std::vector<std::string>{"FC", "VEHICLE", "TOOL"}));
    EXPECT_EQ(d.messages.size(), can::kFrames.size());
    const std::set<std::string> nodes(d.nodes.begin(), d.nodes.end());
    for (const auto& m : d.messages) {
        EXPECT_TRUE(nodes.count(m.sender)) << m.name;
        EXPECT_EQ(m.dlc, 8) << m.name;
        EXPECT_LE(m.id, 0x7FFu) << m.name;  // standard IDs (bit 31 would mark an extended one)
        std::uint64_t used = 0;
        std::set<std::string> names;
        for (const auto& s : m.signals) {
            EXPECT_TRUE(names.insert(s.name).second) << m.name << "." << s.name << " twice";
            EXPECT_TRUE(s.littleEndian) << m.name << "." << s.name;
            ASSERT_GE(s.length, 1);
            ASSERT_LE(s.start + s.length, 8 * m.dlc) << m.name << "." << s.name;
            const std::uint64_t bits = (s.length == 64 ? ~0ull : ((1ull << s.length) - 1)) << s.start;
            EXPECT_EQ(used & bits, 0u) << m.name << "." << s.name << " overlaps";
            used |= bits;
            for (const auto& r : s.receivers) EXPECT_TRUE(nodes.count(r)) << m.name << "." << s.name << " " << r;
            // [min|max] lies inside what the raw field can represent.
            const double rawMin = s.isSigned ? -std::ldexp(1.0, s.length - 1) : 0.0;
            const double rawMax = s.isSigned ? std::ldexp(1.0, s.length - 1) - 1 : std::ldexp(1.0, s.length) - 1;
            EXPECT_GE(s.min, rawMin * s.factor + s.offset - 1e-9) << m.name << "." << s.name;
            EXPECT_LE(s.max, rawMax * s.factor + s.offset + 1e-9) << m.name << "." << s.name;
            EXPECT_LT(s.min, s.max) << m.name << "." << s.name;
        }
        // Every message carries the E2E header at the same place.
        bool counter = false;
        bool crc = false;
        for (const auto& s : m.signals) {
            if (s.name == "AliveCounter") counter = s.start == 48 && s.length == 4 && !s.isSigned;
            if (s.name == "CRC") crc = s.start == 56 && s.length == 8 && !s.isSigned;
        }
        EXPECT_TRUE(counter && crc) << m.name;
    }
}

TEST(Dbc, CommentsAttributesAndValueTablesReferToExistingMessagesAndSignals) {
    std::map<std::uint32_t, std::set<std::string>> signalsOf;
    for (const auto& m : dbc().messages)
        for (const auto& s : m.signals) signalsOf[m.id].insert(s.name);
    int valTables = 0;
    int signalComments = 0;
    int messageRefs = 0;
    for (const auto& line : dbc().otherLines) {
        std::istringstream in(line);
        std::vector<std::string> tok;
        for (std::string t; in >> t && tok.size() < 6;) tok.push_back(t);
        ASSERT_GE(tok.size(), 2u) << line;
        // CM_ SG_ <id> <signal> "..." ; VAL_ <id> <signal> ... ; CM_ BO_ <id> ; BA_ "<name>" BO_ <id> <value>
        if ((tok[0] == "CM_" && tok[1] == "SG_") || tok[0] == "VAL_") {
            const std::size_t at = tok[0] == "VAL_" ? 1 : 2;
            ASSERT_GT(tok.size(), at + 1) << line;
            const auto id = static_cast<std::uint32_t>(std::stoul(tok[at]));
            ASSERT_TRUE(signalsOf.count(id)) << line;
            EXPECT_TRUE(signalsOf[id].count(tok[at + 1])) << line;
            (tok[0] == "VAL_" ? valTables : signalComments) += 1;
        } else if ((tok[0] == "CM_" && tok[1] == "BO_") || (tok[0] == "BA_" && tok.size() > 3 && tok[2] == "BO_")) {
            const std::size_t at = tok[0] == "CM_" ? 2 : 3;
            EXPECT_TRUE(signalsOf.count(static_cast<std::uint32_t>(std::stoul(tok[at])))) << line;
            ++messageRefs;
        }
        EXPECT_EQ(line.back(), ';') << line;
    }
    EXPECT_EQ(valTables, 3);  // ArmRequest, Mode and BusErrorState
    EXPECT_GT(signalComments, 20);
    EXPECT_GE(messageRefs, 16 + 16);  // a comment and a cycle-time or send-type attribute per message
}

TEST(Dbc, EveryDbcMessageIsDecodedWithTheSameIdDlcAndSignals) {
    for (const auto& m : dbc().messages) {
        hal::CanFrame f{};
        f.id = m.id;
        f.dlc = static_cast<std::uint8_t>(m.dlc);
        const auto d = sim::decodeFrame(f);
        ASSERT_TRUE(d.has_value()) << m.name;
        EXPECT_EQ(d->message, m.name);
        ASSERT_EQ(d->count, m.signals.size()) << m.name;
        for (std::size_t i = 0; i < d->count; ++i) {
            EXPECT_EQ(d->signals[i].name, m.signals[i].name) << m.name;
            EXPECT_EQ(d->signals[i].unit, m.signals[i].unit) << m.name << "." << m.signals[i].name;
        }
        const sim::MessageInfo* info = sim::findMessage(m.id);
        ASSERT_NE(info, nullptr) << m.name;
        EXPECT_EQ(info->name, m.name);
        EXPECT_EQ(info->dlc, m.dlc);
        ASSERT_EQ(info->signals.size(), m.signals.size());
        // Other DLCs are not this message.
        for (std::uint8_t dlc = 0; dlc <= 8; ++dlc) {
            if (dlc == m.dlc) continue;
            f.dlc = dlc;
            EXPECT_FALSE(sim::decodeFrame(f).has_value()) << m.name << " dlc " << int(dlc);
        }
        f.dlc = 8;
        f.extended = true;
        EXPECT_FALSE(sim::decodeFrame(f).has_value()) << m.name << " extended";
    }
}

TEST(Dbc, EveryCodecMessageIsInTheDbcAndNoOtherIdDecodes) {
    std::map<std::uint32_t, std::string> dbcIds;
    for (const auto& m : dbc().messages) dbcIds[m.id] = m.name;
    for (const auto& fi : can::kFrames) {
        ASSERT_TRUE(dbcIds.count(fi.id)) << fi.name;
        EXPECT_EQ(dbcIds[fi.id], fi.name);
    }
    EXPECT_EQ(sim::messageCatalogue().size(), dbcIds.size());
    std::size_t decodable = 0;
    for (std::uint32_t id = 0; id <= 0x7FF; ++id) {
        hal::CanFrame f{};
        f.id = id;
        f.dlc = 8;
        const bool decoded = sim::decodeFrame(f).has_value();
        EXPECT_EQ(decoded, dbcIds.count(id) == 1) << std::hex << id;
        decodable += decoded ? 1 : 0;
    }
    EXPECT_EQ(decodable, dbcIds.size());
}

TEST(Dbc, RandomPayloadsDecodeToTheSamePhysicalValues) {
    std::mt19937_64 rng(2024);
    std::size_t compared = 0;
    for (const auto& m : dbc().messages) {
        for (int k = 0; k < 5000; ++k) {
            hal::CanFrame f = randomFrame(m.id, rng);
            if (k == 0) f.data = {0x00, 0x80, 0xFF, 0x7F, 0xFF, 0xFF, 0xFF, 0xFF};  // int16 limits, all flags
            if (k == 1) f.data = {};
            if (k == 2) can::e2eProtect(f, 9);  // a correctly protected one
            const auto d = sim::decodeFrame(f);
            ASSERT_TRUE(d.has_value()) << m.name;
            ASSERT_EQ(d->count, m.signals.size());
            for (std::size_t i = 0; i < m.signals.size(); ++i) {
                const double expected = dbcDecode(m.signals[i], f);
                ASSERT_EQ(d->signals[i].value, expected)
                    << m.name << "." << m.signals[i].name << " payload k=" << k;
                ++compared;
            }
            ASSERT_EQ(d->counter, f.data[6] & 0x0F);
            ASSERT_EQ(d->flags, f.data[6] >> 4);
            ASSERT_EQ(d->crcOk, f.data[7] == can::e2eCrc(f));
            if (k == 2) {
                ASSERT_TRUE(d->crcOk) << m.name;
            }
        }
    }
    EXPECT_EQ(compared, 5000u * 99u);  // 99 signals in the 16 messages
}

TEST(Dbc, ScalesMatchTheCodecConstants) {
    std::map<std::string, double> factor;
    for (const auto& m : dbc().messages)
        for (const auto& s : m.signals) factor[m.name + "." + s.name] = s.factor;
    EXPECT_EQ(factor["MOMENT_CMD.l"], can::kMomentLsb);
    EXPECT_EQ(factor["ATTITUDE.psi"], can::kAttitudeLsb);
    EXPECT_EQ(factor["RATES.Q"], can::kRateLsb);
    EXPECT_EQ(factor["SETPOINT.theta0"], can::kSetpointLsb);
    EXPECT_EQ(factor["TELEM_S.S3"], can::kSlidingLsb);
    EXPECT_EQ(factor["TELEM_ETA.eta1"], can::kEtaLsb);
    EXPECT_EQ(factor["IMU_GYRO.q"], can::kImuGyroLsb);
    EXPECT_EQ(factor["IMU_ACCEL.az"], can::kImuAccelLsb);
    EXPECT_EQ(factor["MAG.bx"], can::kMagLsb);
}

TEST(FrameDecoder, DecodesAProtectedFrameInSiUnits) {
    hal::CanFrame f = can::encodeMomentCommand(math::Vec3<float>(0.1234f, -5.0f, 1.0f), 0);
    can::e2eProtect(f, 6);
    const auto d = sim::decodeFrame(f);
    ASSERT_TRUE(d.has_value());
    EXPECT_EQ(d->message, "MOMENT_CMD");
    EXPECT_TRUE(d->crcOk);
    EXPECT_EQ(d->counter, 6);
    EXPECT_EQ(d->flags, 0b010);  // m saturated
    ASSERT_EQ(d->count, 8u);
    EXPECT_EQ(d->signals[0].name, "l");
    EXPECT_DOUBLE_EQ(d->signals[0].value, 0.1234);
    EXPECT_EQ(d->signals[0].unit, "N.m");
    EXPECT_DOUBLE_EQ(d->signals[1].value, -3.2768);
    EXPECT_EQ(d->signals[4].name, "SatM");
    EXPECT_EQ(d->signals[4].value, 1.0);
    f.data[0] ^= 1;
    EXPECT_FALSE(sim::decodeFrame(f)->crcOk);

    EXPECT_EQ(sim::messageNames().front(), "ARM_CMD");
    EXPECT_EQ(sim::messageNames().size(), 16u);
    EXPECT_EQ(sim::qualifiedSignalNames(can::kAttitudeId),
              (std::vector<std::string>{"ATTITUDE.phi", "ATTITUDE.theta", "ATTITUDE.psi",
                                        "ATTITUDE.AliveCounter", "ATTITUDE.CRC"}));
    EXPECT_TRUE(sim::qualifiedSignalNames(0x7FF).empty());
    EXPECT_EQ(sim::findMessage(0x7FF), nullptr);
}

TEST(FrameDecoder, FsmcLogWritesTheRawSensorFramesSignals) {
    // fsmc-log's CSV of an IMU pair (one counter) and a MAG frame: one row per signal, SI units.
    sim::FsmcLogDecoder dec;
    const std::string csv = (std::filesystem::temp_directory_path() / "fsmc_log_raw_sensor_frames.csv").string();
    std::string err;
    ASSERT_TRUE(dec.openCsv(csv, err)) << err;
    ASSERT_TRUE(dec.take(can::encodeImuGyro(std::array<float, 3>{1.5f, -2.0f, 0.25f}, 3, 0b100), "vcan0", 1'000'000));
    ASSERT_TRUE(dec.take(can::encodeImuAccel(std::array<float, 3>{0.0f, 1.0f, -9.805f}, 3), "vcan0", 1'000'000));
    ASSERT_TRUE(dec.take(can::encodeMag(std::array<float, 3>{0.25f, -0.0412f, 9.0f}, 9), "vcan0", 1'001'000));
    ASSERT_TRUE(dec.closeCsv(err)) << err;
    const std::string all = fsmc::test::readBackAndRemove(csv);
    for (const char* row : {"1.000000,vcan0,0x112,IMU_GYRO,3,initial,p,1.5,rad/s\n",
                            "1.000000,vcan0,0x112,IMU_GYRO,3,initial,q,-2,rad/s\n",
                            "1.000000,vcan0,0x112,IMU_GYRO,3,initial,r,0.25,rad/s\n",
                            "1.000000,vcan0,0x112,IMU_GYRO,3,initial,ClipX,0,\n",
                            "1.000000,vcan0,0x112,IMU_GYRO,3,initial,ClipZ,1,\n",
                            "1.000000,vcan0,0x113,IMU_ACCEL,3,initial,ax,0,m/s^2\n",
                            "1.000000,vcan0,0x113,IMU_ACCEL,3,initial,ay,1,m/s^2\n",
                            "1.001000,vcan0,0x114,MAG,9,initial,bx,0.25,gauss\n",
                            "1.001000,vcan0,0x114,MAG,9,initial,ClipZ,1,\n"}) {
        EXPECT_NE(all.find(row), std::string::npos) << row << all;
    }
    // -9.805 m/s^2 is -1961 LSB of 5e-3: -9.8050000000000015 in double (raw * LSB, as every decoder)
    EXPECT_NE(all.find(",IMU_ACCEL,3,initial,az,-9.80"), std::string::npos) << all;
    EXPECT_NE(all.find(",MAG,9,initial,bz,3.276"), std::string::npos) << all;  // clamped to the frame
}

}  // namespace
