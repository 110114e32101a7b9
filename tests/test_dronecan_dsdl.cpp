// DroneCAN DSDL serialisation (firmware/include/fsmc/dronecan/dsdl.hpp and the codecs that
// tools/dsdl_codegen.py generates from dsdl/ into fsmc/dronecan/types.hpp), payload level.
//
// The vectors are an independent implementation's frames (docs/dronecan.md, "Test vectors"). Each
// payload below was extracted by hand from the frames: a single-frame transfer is the data minus
// its last (tail) byte; a multi-frame transfer is the data minus the tail byte of each frame,
// concatenated, minus the first two bytes (the transfer CRC). The test then checks that extraction
// twice: mechanically (framesToPayload) and through the transfer CRC (CRC-16-CCITT-FALSE over the
// type's signature, least significant byte first, then the payload), which also confirms the
// generated signatures and CRC seeds. The encoder must produce exactly those bytes; the decoder
// must give the values back (float16 values within half a float16 unit).
#include "fsmc/dronecan/dsdl.hpp"
#include "fsmc/dronecan/frame.hpp"
#include "fsmc/dronecan/raw_imu.hpp"
#include "fsmc/dronecan/types.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace {

using namespace fsmc::dronecan;
using Bytes = std::vector<std::uint8_t>;

// ---- helpers ---------------------------------------------------------------------------------------

Bytes hex(std::string_view text) {
    Bytes out;
    int nibble = -1;
    for (const char c : text) {
        int v = -1;
        if (c >= '0' && c <= '9') v = c - '0';
        if (c >= 'A' && c <= 'F') v = c - 'A' + 10;
        if (c >= 'a' && c <= 'f') v = c - 'a' + 10;
        if (v < 0) continue;  // spaces
        if (nibble < 0) {
            nibble = v;
        } else {
            out.push_back(static_cast<std::uint8_t>(nibble * 16 + v));
            nibble = -1;
        }
    }
    EXPECT_LT(nibble, 0) << "odd number of hex digits in " << text;
    return out;
}

struct Transfer {
    Bytes payload;
    std::uint16_t crc = 0;  // multi-frame only
    bool multiFrame = false;
};

// "ID#DATA" frames of one transfer -> its payload (and the CRC of a multi-frame transfer).
Transfer framesToPayload(const std::vector<std::string>& frames) {
    Bytes all;
    for (const std::string& f : frames) {
        const Bytes data = hex(f.substr(f.find('#') + 1));
        EXPECT_FALSE(data.empty());
        all.insert(all.end(), data.begin(), data.end() - 1);  // minus the tail byte
    }
    Transfer t;
    t.multiFrame = frames.size() > 1;
    if (t.multiFrame) {
        t.crc = static_cast<std::uint16_t>(all[0] | (all[1] << 8));
        all.erase(all.begin(), all.begin() + 2);
    }
    t.payload = all;
    return t;
}

// CRC-16-CCITT-FALSE (0xFFFF, 0x1021, no reflection, no final XOR) over signature then payload.
std::uint16_t transferCrc(std::uint64_t signature, const Bytes& payload) {
    std::uint16_t crc = 0xFFFF;
    auto add = [&crc](std::uint8_t b) {
        crc = static_cast<std::uint16_t>(crc ^ (b << 8));
        for (int i = 0; i < 8; ++i) {
            crc = static_cast<std::uint16_t>((crc & 0x8000) ? (crc << 1) ^ 0x1021 : (crc << 1));
        }
    };
    for (int i = 0; i < 8; ++i) add(static_cast<std::uint8_t>(signature >> (8 * i)));
    for (const std::uint8_t b : payload) add(b);
    return crc;
}

template <class T>
Bytes enc(const T& value) {
    std::array<std::uint8_t, T::kMaxBytes + 1> buf{};
    const EncodeResult r = encode(value, std::span<std::uint8_t>{buf});
    EXPECT_TRUE(r.ok()) << errorName(r.error);
    EXPECT_LE(r.size, T::kMaxBytes);
    return Bytes(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(r.size));
}

template <class T>
Error dec(const Bytes& payload, T& out) {
    return decode(std::span<const std::uint8_t>{payload.data(), payload.size()}, out);
}

template <class T>
T decOk(const Bytes& payload) {
    T out{};
    EXPECT_EQ(dec(payload, out), Error::None);
    return out;
}

// Half a float16 unit at x (the quantisation of a correct encoding).
float halfUlp(float x) {
    const float a = std::fabs(x);
    if (a < 0x1p-14f) return 0x1p-25f;
    return std::ldexp(1.0f, std::ilogb(a) - 11);
}
#define EXPECT_F16_NEAR(actual, expected) EXPECT_NEAR((actual), (expected), halfUlp(expected))

// ---- bit order and cast modes ------------------------------------------------------------------------

TEST(DsdlBits, LengthAndTagWidths) {
    EXPECT_EQ(lengthFieldBits(1), 1u);
    EXPECT_EQ(lengthFieldBits(9), 4u);
    EXPECT_EQ(lengthFieldBits(15), 4u);
    EXPECT_EQ(lengthFieldBits(16), 5u);
    EXPECT_EQ(lengthFieldBits(20), 5u);
    EXPECT_EQ(lengthFieldBits(80), 7u);
    EXPECT_EQ(lengthFieldBits(92), 7u);
    EXPECT_EQ(lengthFieldBits(127), 7u);
    EXPECT_EQ(lengthFieldBits(128), 8u);
    EXPECT_EQ(lengthFieldBits(251), 8u);  // the specification's example
    EXPECT_EQ(lengthFieldBits(255), 8u);
    EXPECT_EQ(unionTagBits(2), 1u);
    EXPECT_EQ(unionTagBits(3), 2u);
    EXPECT_EQ(unionTagBits(4), 2u);
    EXPECT_EQ(unionTagBits(5), 3u);
}

// The specification's own examples: the union {uint16 a, uint8 b, float64 c} holding b = 7 is
// 01000001 11000000; and its bit-order example (0xbeda in 12 bits, -1 in 3, -5 in 4, -1 in 2,
// 0x88 in 4; the integers that do not fit are taken truncated).
TEST(DsdlBits, SpecificationExamples) {
    std::array<std::uint8_t, 4> buf{};
    BitWriter u(buf);
    u.writeUnsigned(1, 2);  // tag: b
    u.writeUnsigned(7, 8);
    ASSERT_TRUE(u.ok());
    EXPECT_EQ(u.byteLength(), 2u);
    EXPECT_EQ(buf[0], 0b01000001);
    EXPECT_EQ(buf[1], 0b11000000);

    buf.fill(0xAA);  // the writer clears what it writes, padding included
    BitWriter w(buf);
    w.writeUnsigned(0xbeda, 12, Cast::Truncated);
    w.writeSigned(-1, 3);
    w.writeSigned(-5, 4);
    w.writeSigned(-1, 2);
    w.writeUnsigned(0x88, 4, Cast::Truncated);
    ASSERT_TRUE(w.ok());
    EXPECT_EQ(w.bitLength(), 25u);
    ASSERT_EQ(w.byteLength(), 4u);
    EXPECT_EQ(Bytes(buf.begin(), buf.end()), hex("DA EF 7C 00"));

    BitReader r(buf);
    EXPECT_EQ(r.readUnsigned(12), 0xedau);
    EXPECT_EQ(r.readSigned(3), -1);
    EXPECT_EQ(r.readSigned(4), -5);
    EXPECT_EQ(r.readSigned(2), -1);
    EXPECT_EQ(r.readUnsigned(4), 0x8u);
    EXPECT_TRUE(r.ok());
}

TEST(DsdlBits, LittleEndianBytesMostSignificantBitFirst) {
    std::array<std::uint8_t, 16> buf{};
    BitWriter w(buf);
    w.writeUnsigned(0x1234, 16);  // aligned: LSB first
    w.writeUnsigned(1, 1);
    w.writeUnsigned(0x1234, 16);  // unaligned: the same bytes shifted by one bit
    w.writeUnsigned(0x3, 7);
    w.writeUnsigned(0x0102030405060708ULL, 64);
    ASSERT_TRUE(w.ok());
    EXPECT_EQ(w.byteLength(), 13u);
    EXPECT_EQ(Bytes(buf.begin(), buf.begin() + 13), hex("34 12 9A 09 03 08 07 06 05 04 03 02 01"));
    BitReader r(std::span<const std::uint8_t>{buf.data(), 13});
    EXPECT_EQ(r.readUnsigned(16), 0x1234u);
    EXPECT_TRUE(r.readBool());
    EXPECT_EQ(r.readUnsigned(16), 0x1234u);
    EXPECT_EQ(r.readUnsigned(7), 0x3u);
    EXPECT_EQ(r.readUnsigned(64), 0x0102030405060708ULL);
    EXPECT_TRUE(r.ok());
    EXPECT_EQ(r.remainingBits(), 0u);
}

TEST(DsdlBits, EveryWidthRoundTrips) {
    std::mt19937_64 rng(7);
    for (unsigned bits = 1; bits <= 64; ++bits) {
        for (int trial = 0; trial < 50; ++trial) {
            std::array<std::uint8_t, 32> buf{};
            const unsigned lead = static_cast<unsigned>(rng() % 8);
            const std::uint64_t mask = bits == 64 ? ~0ULL : (1ULL << bits) - 1;
            const std::uint64_t u = rng() & mask;
            BitWriter w(buf);
            w.writeVoid(lead);
            w.writeUnsigned(u, bits);
            const std::int64_t s = bits == 1 ? 0 : static_cast<std::int64_t>(rng()) >> (64 - bits + 1);
            w.writeSigned(s, bits);
            ASSERT_TRUE(w.ok());
            BitReader r(buf);
            r.skip(lead);
            EXPECT_EQ(r.readUnsigned(bits), u) << bits;
            if (bits > 1) {
                EXPECT_EQ(r.readSigned(bits), s) << bits;
            }
        }
    }
}

// The writer and the reader move whole bytes (a 16-bit window per byte of a field), not single
// bits: against a one-bit-at-a-time reference of the specification's rule (each little-endian byte
// of a field, min(8, N - 8k) bits of it, most significant first, into bytes filled from bit 7
// down) on random streams of mixed widths, in a buffer that starts full of ones (the writer clears
// what it enters), every byte written and every field read back must be the reference's.
TEST(DsdlBits, ByteWiseWriterAndReaderEqualABitByBitReference) {
    std::mt19937_64 rng(24);
    for (int trial = 0; trial < 400; ++trial) {
        std::array<std::uint8_t, 64> buf{};
        buf.fill(0xFF);
        std::array<std::uint8_t, 64> want{};
        std::size_t refBit = 0;
        const auto refPut = [&](std::uint64_t raw, unsigned bits) {
            for (unsigned k = 0; 8 * k < bits; ++k) {
                const unsigned count = std::min(8u, bits - 8 * k);
                const auto chunk = static_cast<unsigned>((raw >> (8 * k)) & 0xFFu);
                for (unsigned i = count; i-- > 0;) {
                    if (((chunk >> i) & 1u) != 0) want[refBit / 8] |= static_cast<std::uint8_t>(0x80u >> (refBit % 8));
                    ++refBit;
                }
            }
        };
        BitWriter w(buf);
        std::vector<std::pair<std::uint64_t, unsigned>> fields;
        while (true) {
            const unsigned bits = 1 + static_cast<unsigned>(rng() % 64);
            if (refBit + bits > 8 * buf.size()) break;
            const std::uint64_t raw = rng() & (bits == 64 ? ~0ULL : (1ULL << bits) - 1);
            w.writeRaw(raw, bits);
            refPut(raw, bits);
            fields.emplace_back(raw, bits);
        }
        ASSERT_TRUE(w.ok());
        ASSERT_EQ(w.bitLength(), refBit);
        const std::size_t n = w.byteLength();
        ASSERT_EQ(Bytes(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n)),
                  Bytes(want.begin(), want.begin() + static_cast<std::ptrdiff_t>(n)))
            << "trial " << trial;
        BitReader r(std::span<const std::uint8_t>{want.data(), n});
        for (const auto& [raw, bits] : fields) ASSERT_EQ(r.readUnsigned(bits), raw) << "trial " << trial << ", " << bits << " bits";
        EXPECT_TRUE(r.ok());
        EXPECT_LT(r.remainingBits(), 8u);
    }
}

TEST(DsdlBits, SaturatedAndTruncatedIntegers) {
    std::array<std::uint8_t, 8> buf{};
    BitWriter w(buf);
    w.writeUnsigned(0x44, 4);                   // saturated: 0xF
    w.writeUnsigned(0x44, 4, Cast::Truncated);  // 0x4
    w.writeSigned(100, 4);                      // 7
    w.writeSigned(-100, 4);                     // -8
    w.writeSigned(9000, 14);                    // 8191
    w.writeSigned(-9000, 14);                   // -8192
    w.writeSigned(0x1F, 4, Cast::Truncated);    // 0xF = -1
    ASSERT_TRUE(w.ok());
    w.writeUnsigned(~0ULL, 64);  // 48 + 64 bits > 64: refused, nothing of it written
    EXPECT_TRUE(w.overflow());
    EXPECT_EQ(w.bitLength(), 48u);
    BitReader r(buf);
    EXPECT_EQ(r.readUnsigned(4), 0xFu);
    EXPECT_EQ(r.readUnsigned(4), 0x4u);
    EXPECT_EQ(r.readSigned(4), 7);
    EXPECT_EQ(r.readSigned(4), -8);
    EXPECT_EQ(r.readSigned(14), 8191);
    EXPECT_EQ(r.readSigned(14), -8192);
    EXPECT_EQ(r.readSigned(4), -1);
    EXPECT_TRUE(r.ok());
    EXPECT_EQ(buf[6], 0);  // untouched by the refused write
}

TEST(DsdlBits, WriterNeverWritesPastItsBuffer) {
    std::array<std::uint8_t, 4> storage{0x11, 0x22, 0x33, 0x44};
    BitWriter w(std::span<std::uint8_t>{storage.data(), 2});
    w.writeUnsigned(0xABC, 12);
    EXPECT_TRUE(w.ok());
    w.writeUnsigned(0x1F, 5);  // 17 bits > 16
    EXPECT_TRUE(w.overflow());
    w.writeUnsigned(1, 1);  // latched: still refused
    EXPECT_EQ(w.bitLength(), 12u);
    EXPECT_EQ(storage[2], 0x33);
    EXPECT_EQ(storage[3], 0x44);
    BitWriter bad(storage);
    bad.writeUnsigned(0, 65);
    EXPECT_TRUE(bad.overflow());
    BitWriter zero(storage);
    zero.writeUnsigned(0, 0);
    EXPECT_TRUE(zero.overflow());
}

TEST(DsdlBits, ReaderPastTheEndReadsNothingAndLatches) {
    const std::array<std::uint8_t, 2> data{0xFF, 0xFF};
    BitReader r(data);
    EXPECT_EQ(r.readUnsigned(12), 0xFFFu);
    EXPECT_EQ(r.readUnsigned(5), 0u);  // 17 > 16: not read, no zero extension
    EXPECT_TRUE(r.overrun());
    EXPECT_EQ(r.position(), 12u);
    EXPECT_EQ(r.readUnsigned(4), 0u);  // latched
    BitReader empty(std::span<const std::uint8_t>{});
    EXPECT_EQ(empty.readUnsigned(1), 0u);
    EXPECT_TRUE(empty.overrun());
}

// ---- float16 ---------------------------------------------------------------------------------------

TEST(DsdlFloat16, ExactValues) {
    EXPECT_EQ(floatToHalf(0.0f), 0x0000);
    EXPECT_EQ(floatToHalf(-0.0f), 0x8000);
    EXPECT_EQ(floatToHalf(1.0f), 0x3C00);
    EXPECT_EQ(floatToHalf(-2.0f), 0xC000);
    EXPECT_EQ(floatToHalf(0.5f), 0x3800);
    EXPECT_EQ(floatToHalf(-0.25f), 0xB400);
    EXPECT_EQ(floatToHalf(65504.0f), 0x7BFF);
    EXPECT_EQ(floatToHalf(-65504.0f), 0xFBFF);
    EXPECT_EQ(floatToHalf(0x1p-14f), 0x0400);  // smallest normal
    EXPECT_EQ(floatToHalf(0x1p-24f), 0x0001);  // smallest subnormal
    EXPECT_EQ(floatToHalf(1023.0f * 0x1p-24f), 0x03FF);  // largest subnormal
    EXPECT_EQ(floatToHalf(-0x1p-24f), 0x8001);
    // The vectors' values.
    EXPECT_EQ(floatToHalf(0.1f), 0x2E66);
    EXPECT_EQ(floatToHalf(0.2f), 0x3266);
    EXPECT_EQ(floatToHalf(0.3f), 0x34CD);
    EXPECT_EQ(floatToHalf(0.927f), 0x3B6A);
    EXPECT_EQ(floatToHalf(-9.81f), 0xC8E8);
    EXPECT_EQ(floatToHalf(0.0504f), 0x2A74);
    EXPECT_EQ(floatToHalf(0.1143f), 0x2F51);
    EXPECT_EQ(floatToHalf(-0.1404f), 0xB07E);
}

TEST(DsdlFloat16, TiesRoundAwayFromZero) {
    // The specification's examples: 1 + 2^-11 -> 1 + 2^-10 (IEEE ties-to-even would give 1.0).
    EXPECT_EQ(floatToHalf(1.0f + 0x1p-11f), 0x3C01);
    EXPECT_EQ(floatToHalf(-(1.0f + 0x1p-11f)), 0xBC01);
    // 1 + 2^-11 - 2^-25 (a double) first rounds to float32 1 + 2^-11, then away from zero.
    EXPECT_EQ(floatToHalf(1.0 + 0x1p-11 - 0x1p-25), 0x3C01);
    // Just below the halfway point rounds down; 1 + 3*2^-11 (halfway, odd below) rounds up.
    EXPECT_EQ(floatToHalf(std::nextafter(1.0f + 0x1p-11f, 0.0f)), 0x3C00);
    EXPECT_EQ(floatToHalf(1.0f + 3.0f * 0x1p-11f), 0x3C02);
    EXPECT_EQ(floatToHalf(1.0f + 5.0f * 0x1p-11f), 0x3C03);  // ties-to-even would give 0x3C02
    // Subnormal ties: 2^-25 is half the smallest subnormal -> 2^-24; 2.5 units -> 3.
    EXPECT_EQ(floatToHalf(0x1p-25f), 0x0001);
    EXPECT_EQ(floatToHalf(-0x1p-25f), 0x8001);
    EXPECT_EQ(floatToHalf(std::nextafter(0x1p-25f, 0.0f)), 0x0000);
    EXPECT_EQ(floatToHalf(2.5f * 0x1p-24f), 0x0003);
    EXPECT_EQ(floatToHalf(0x1p-26f), 0x0000);
    EXPECT_EQ(floatToHalf(std::numeric_limits<float>::denorm_min()), 0x0000);
    EXPECT_EQ(floatToHalf(-std::numeric_limits<float>::denorm_min()), 0x8000);
    // Rounding up out of the subnormals gives the smallest normal.
    EXPECT_EQ(floatToHalf(1023.5f * 0x1p-24f), 0x0400);
    // A carry into the exponent: 2 - 2^-12 rounds to 2.
    EXPECT_EQ(floatToHalf(2.0f - 0x1p-12f), 0x4000);
}

TEST(DsdlFloat16, OverflowPerCastMode) {
    // 65519 rounds to 65504 in either mode; 65520 (halfway to 65536) rounds away and overflows.
    EXPECT_EQ(floatToHalf(65519.0f, Cast::Saturated), 0x7BFF);
    EXPECT_EQ(floatToHalf(65519.0f, Cast::Truncated), 0x7BFF);
    EXPECT_EQ(floatToHalf(65520.0f, Cast::Saturated), 0x7BFF);
    EXPECT_EQ(floatToHalf(65520.0f, Cast::Truncated), 0x7C00);
    EXPECT_EQ(floatToHalf(65536.0f), 0x7BFF);  // the specification's example
    EXPECT_EQ(floatToHalf(-1e6f), 0xFBFF);
    EXPECT_EQ(floatToHalf(-1e6f, Cast::Truncated), 0xFC00);
    EXPECT_EQ(floatToHalf(std::numeric_limits<float>::max()), 0x7BFF);
    // Infinity and NaN are preserved in both modes.
    const float inf = std::numeric_limits<float>::infinity();
    EXPECT_EQ(floatToHalf(inf), 0x7C00);
    EXPECT_EQ(floatToHalf(-inf), 0xFC00);
    EXPECT_EQ(floatToHalf(inf, Cast::Truncated), 0x7C00);
    const std::uint16_t nan = floatToHalf(std::numeric_limits<float>::quiet_NaN());
    EXPECT_EQ(nan & 0x7C00, 0x7C00);
    EXPECT_NE(nan & 0x03FF, 0);
    EXPECT_NE(floatToHalf(std::numeric_limits<float>::signaling_NaN()) & 0x03FF, 0);
    EXPECT_TRUE(std::isnan(halfToFloat(nan)));
    EXPECT_TRUE(std::isnan(halfToFloat(floatToHalf(-std::numeric_limits<float>::quiet_NaN()))));
    // A finite double beyond float32 overflows the float16 the same way (saturated: not infinity).
    EXPECT_EQ(floatToHalf(1e300), 0x7BFF);
    EXPECT_EQ(floatToHalf(-1e300), 0xFBFF);
    EXPECT_EQ(floatToHalf(1e300, Cast::Truncated), 0x7C00);
    EXPECT_EQ(floatToHalf(std::numeric_limits<double>::infinity()), 0x7C00);
    EXPECT_TRUE(std::isnan(halfToFloat(floatToHalf(std::numeric_limits<double>::quiet_NaN()))));
}

TEST(DsdlFloat16, Float32FromDouble) {
    EXPECT_EQ(doubleToFloat32(1.0 + 0x1p-24), 1.0f);  // the specification's example (ties to even)
    EXPECT_EQ(doubleToFloat32(1e300), std::numeric_limits<float>::max());
    EXPECT_EQ(doubleToFloat32(-1e300), -std::numeric_limits<float>::max());
    EXPECT_EQ(doubleToFloat32(1e300, Cast::Truncated), std::numeric_limits<float>::infinity());
    EXPECT_EQ(doubleToFloat32(static_cast<double>(std::numeric_limits<float>::max()) + 0x1p102, Cast::Truncated),
              std::numeric_limits<float>::max());  // rounds back to FLT_MAX: no overflow
    EXPECT_EQ(doubleToFloat32(-std::numeric_limits<double>::infinity()), -std::numeric_limits<float>::infinity());
}

TEST(DsdlFloat16, DecodeIsExactAndEveryHalfRoundTrips) {
    EXPECT_EQ(halfToFloat(0x0001), 0x1p-24f);
    EXPECT_EQ(halfToFloat(0x03FF), 1023.0f * 0x1p-24f);
    EXPECT_EQ(halfToFloat(0x0400), 0x1p-14f);
    EXPECT_EQ(halfToFloat(0x7BFF), 65504.0f);
    EXPECT_EQ(halfToFloat(0x3C01), 1.0f + 0x1p-10f);
    EXPECT_TRUE(std::signbit(halfToFloat(0x8000)));
    EXPECT_EQ(halfToFloat(0x8000), 0.0f);
    EXPECT_EQ(halfToFloat(0x7C00), std::numeric_limits<float>::infinity());
    EXPECT_EQ(halfToFloat(0xFC00), -std::numeric_limits<float>::infinity());
    int checked = 0;
    for (std::uint32_t h = 0; h <= 0xFFFF; ++h) {
        const auto bits = static_cast<std::uint16_t>(h);
        const float f = halfToFloat(bits);
        if (std::isnan(f)) {
            EXPECT_EQ(bits & 0x7C00, 0x7C00);
            continue;
        }
        ASSERT_EQ(floatToHalf(f), bits) << std::hex << h;
        ++checked;
    }
    EXPECT_EQ(checked, 65536 - 2 * 1023);
}

// An independent reference: the sorted table of every finite positive float16, the nearest entry,
// ties (exact midpoints, computed in double) away from zero.
TEST(DsdlFloat16, MatchesANearestTableReferenceOnRandomFloats) {
    std::vector<double> table;
    for (std::uint32_t h = 0; h <= 0x7BFF; ++h) table.push_back(static_cast<double>(halfToFloat(static_cast<std::uint16_t>(h))));
    auto reference = [&table](float f) -> std::uint16_t {
        const double a = std::fabs(static_cast<double>(f));
        const std::uint16_t sign = std::signbit(f) ? 0x8000 : 0;
        if (a >= 65504.0) return static_cast<std::uint16_t>(sign | 0x7BFF);  // saturated beyond 65520
        const auto it = std::upper_bound(table.begin(), table.end(), a);
        const auto lo = static_cast<std::size_t>(it - table.begin()) - 1;
        const double mid = (table[lo] + table[lo + 1]) / 2.0;
        return static_cast<std::uint16_t>(sign | (a >= mid ? lo + 1 : lo));
    };
    std::mt19937 rng(2012);
    std::uniform_int_distribution<std::uint32_t> bitsDist;
    int tested = 0;
    for (int i = 0; i < 400000; ++i) {
        // Random float32s of every magnitude that float16 can reach (exponents -27..16).
        std::uint32_t bits = bitsDist(rng);
        const std::uint32_t exponent = 100 + (bits >> 8) % 44;
        bits = (bits & 0x807FFFFFu) | (exponent << 23);
        const float f = std::bit_cast<float>(bits);
        ASSERT_EQ(floatToHalf(f), reference(f)) << f;
        ++tested;
    }
    // and every exact midpoint between neighbours (the ties), both signs
    for (std::size_t h = 0; h + 1 < table.size(); h += 37) {
        const auto mid = static_cast<float>((table[h] + table[h + 1]) / 2.0);
        ASSERT_EQ(floatToHalf(mid), reference(mid));
        ASSERT_EQ(floatToHalf(-mid), reference(-mid));
        ASSERT_EQ(floatToHalf(mid), h + 1);
    }
    EXPECT_EQ(tested, 400000);
}

// ---- the vectors -----------------------------------------------------------------------------------

TEST(DronecanVectors, ExtractionAndTransferCrc) {
    const Transfer cmd = framesToPayload({"0803F20A#D3C60002742A0185", "0803F20A#02512F02027EB065"});
    EXPECT_EQ(cmd.payload, hex("00 02 74 2A 01 02 51 2F 02 02 7E B0"));
    EXPECT_EQ(cmd.crc, transferCrc(ActuatorArrayCommand::kSignature, cmd.payload));
    const Transfer ahrs = framesToPayload({"0803E814#4A74E80300000081", "0803E814#0000662E6632CD21",
                                           "0803E814#346A3B0000380001", "0803E814#B4003C0000000021",
                                           "0803E814#00E8C841"});
    EXPECT_EQ(ahrs.payload.size(), 29u);
    EXPECT_EQ(ahrs.crc, transferCrc(AhrsSolution::kSignature, ahrs.payload));
    const Transfer getset = framesToPayload(
        {"180B8AFF#F79600020000A082", "180B8AFF#4066736D632E6C22", "180B8AFF#616D6264615F7842"});
    EXPECT_EQ(getset.crc, transferCrc(ParamGetSet::kSignature, getset.payload));
    EXPECT_EQ(framesToPayload({"0801550A#0C000000003412C3"}).payload, hex("0C 00 00 00 00 34 12"));
    EXPECT_EQ(framesToPayload({"18018AFF#C9"}).payload, Bytes{});
    // A wrong signature does not match (the CRC check has teeth).
    EXPECT_NE(cmd.crc, transferCrc(EscRawCommand::kSignature, cmd.payload));
}

TEST(DronecanVectors, NodeStatusOperational) {
    const Bytes payload = hex("0C 00 00 00 00 34 12");  // 0801550A#0C000000003412C3
    NodeStatus s;
    s.uptime_sec = 12;
    s.health = NodeStatus::kHealthOk;
    s.mode = NodeStatus::kModeOperational;
    s.sub_mode = 0;
    s.vendor_specific_status_code = 0x1234;
    EXPECT_EQ(enc(s), payload);
    EXPECT_EQ(decOk<NodeStatus>(payload), s);
}

TEST(DronecanVectors, NodeStatusMaintenanceWarning) {
    const Bytes payload = hex("70 11 01 00 55 00 00");  // 1001550A#70110100550000DF
    NodeStatus s;
    s.uptime_sec = 70000;
    s.health = NodeStatus::kHealthWarning;
    s.mode = NodeStatus::kModeMaintenance;
    s.sub_mode = 5;
    s.vendor_specific_status_code = 0;
    EXPECT_EQ(enc(s), payload);
    const auto d = decOk<NodeStatus>(payload);
    EXPECT_EQ(d.uptime_sec, 70000u);
    EXPECT_EQ(d.health, 1);
    EXPECT_EQ(d.mode, 2);
    EXPECT_EQ(d.sub_mode, 5);
    EXPECT_EQ(d, s);
}

TEST(DronecanVectors, ActuatorArrayCommand) {
    // 0803F20A#D3C60002742A0185 0803F20A#02512F02027EB065: CRC D3C6 dropped.
    const Bytes payload = hex("00 02 74 2A  01 02 51 2F  02 02 7E B0");
    ActuatorArrayCommand m;
    const std::array<float, 3> values{0.0504f, 0.1143f, -0.1404f};
    for (std::uint8_t i = 0; i < 3; ++i) {
        ASSERT_TRUE(m.commands.push_back({i, ActuatorCommand::kCommandTypeForce, values[i]}));
    }
    EXPECT_EQ(enc(m), payload);
    const auto d = decOk<ActuatorArrayCommand>(payload);
    ASSERT_EQ(d.commands.size, 3u);
    for (std::size_t i = 0; i < 3; ++i) {
        EXPECT_EQ(static_cast<std::size_t>(d.commands.items[i].actuator_id), i);
        EXPECT_EQ(d.commands.items[i].command_type, ActuatorCommand::kCommandTypeForce);
        EXPECT_F16_NEAR(d.commands.items[i].command_value, values[i]);
    }
}

TEST(DronecanVectors, EscRawCommand) {
    const Bytes payload = hex("E8 0F 40 7D 4F BF DF");  // 0804060A#E80F407D4FBFDFC7
    EscRawCommand m;
    for (const int v : {1000, 2000, -300, 8191}) ASSERT_TRUE(m.cmd.push_back(static_cast<std::int16_t>(v)));
    EXPECT_EQ(enc(m), payload);
    EXPECT_EQ(decOk<EscRawCommand>(payload), m);
}

TEST(DronecanVectors, AhrsSolution) {
    // Five frames of node 20; CRC 4A74 dropped. 29 bytes: timestamp (7), quaternion (8), void4 +
    // covariance length 0 (1), angular velocity (6), void4 + length 0 (1), acceleration (6), tail.
    const Bytes payload = hex(
        "E8 03 00 00 00 00 00  66 2E 66 32 CD 34 6A 3B  00  00 38 00 B4 00 3C  00  00 00 00 00 E8 C8");
    AhrsSolution m;
    m.timestamp.usec = 1000;
    m.orientation_xyzw = {0.1f, 0.2f, 0.3f, 0.927f};
    m.angular_velocity = {0.5f, -0.25f, 1.0f};
    m.linear_acceleration = {0.0f, 0.0f, -9.81f};
    EXPECT_EQ(enc(m), payload);
    const auto d = decOk<AhrsSolution>(payload);
    EXPECT_EQ(d.timestamp.usec, 1000u);
    for (std::size_t i = 0; i < 4; ++i) EXPECT_F16_NEAR(d.orientation_xyzw[i], m.orientation_xyzw[i]);
    for (std::size_t i = 0; i < 3; ++i) {
        EXPECT_F16_NEAR(d.angular_velocity[i], m.angular_velocity[i]);
        EXPECT_F16_NEAR(d.linear_acceleration[i], m.linear_acceleration[i]);
    }
    EXPECT_EQ(d.orientation_covariance.size, 0u);
    EXPECT_EQ(d.angular_velocity_covariance.size, 0u);
    EXPECT_EQ(d.linear_acceleration_covariance.size, 0u);
}

TEST(DronecanVectors, ArmingStatusFullyArmed) {
    const Bytes payload = hex("FF");  // 10044C1E#FFC0
    SafetyArmingStatus m;
    m.status = SafetyArmingStatus::kStatusFullyArmed;
    EXPECT_EQ(enc(m), payload);
    EXPECT_EQ(decOk<SafetyArmingStatus>(payload).status, 255);
}

TEST(DronecanVectors, ParamGetSetRequestByName) {
    // 180B8AFF#F79600020000A082 #4066736D632E6C22 #616D6264615F7842: CRC F796 dropped.
    // index u13 = 0 and the 3-bit tag 2 (real) share bytes 0-1; float32 5.0; the name, no prefix.
    const Bytes payload = hex("00 02 00 00 A0 40 66 73 6D 63 2E 6C 61 6D 62 64 61 5F 78");
    ParamGetSet::Request q;
    q.index = 0;
    q.value = ParamValue::makeRealValue(5.0f);
    ASSERT_TRUE(assignText(q.name, "fsmc.lambda_x"));
    EXPECT_EQ(enc(q), payload);
    const auto d = decOk<ParamGetSet::Request>(payload);
    EXPECT_EQ(d.index, 0);
    EXPECT_EQ(d.value.tag, ParamValue::Tag::RealValue);
    EXPECT_EQ(d.value.real_value, 5.0f);
    EXPECT_EQ(textView(d.name), "fsmc.lambda_x");
    EXPECT_EQ(d, q);
}

TEST(DronecanVectors, GetNodeInfoRequestIsEmpty) {
    EXPECT_EQ(enc(GetNodeInfo::Request{}), Bytes{});  // 18018AFF#C9: the tail byte only
    GetNodeInfo::Request r;
    EXPECT_EQ(dec(Bytes{}, r), Error::None);
    EXPECT_EQ(dec(hex("00"), r), Error::TrailingBytes);
}

// ---- round trips -----------------------------------------------------------------------------------

TEST(DronecanRoundTrip, GetSetResponseExactBytesForIntegers) {
    ParamGetSet::Response p;
    p.value = ParamValue::makeIntegerValue(42);
    p.default_value = ParamValue::makeIntegerValue(7);
    p.max_value = ParamNumericValue::makeIntegerValue(100);
    p.min_value = ParamNumericValue::makeIntegerValue(-1);
    ASSERT_TRUE(assignText(p.name, "x"));
    // void5 + tag 1 = 0x01, int64; void5 + tag = 0x01, int64; void6 + 2-bit tag 1 = 0x01, int64
    // (twice); then the name without a prefix.
    const Bytes expected = hex(
        "01 2A 00 00 00 00 00 00 00  01 07 00 00 00 00 00 00 00"
        "01 64 00 00 00 00 00 00 00  01 FF FF FF FF FF FF FF FF  78");
    EXPECT_EQ(enc(p), expected);
    EXPECT_EQ(decOk<ParamGetSet::Response>(expected), p);
}

TEST(DronecanRoundTrip, GetSetResponseNoSuchParameter) {
    const ParamGetSet::Response none{};
    EXPECT_EQ(enc(none), hex("00 00 00 00"));
    const auto d = decOk<ParamGetSet::Response>(hex("00 00 00 00"));
    EXPECT_EQ(d.value.tag, ParamValue::Tag::Empty);
    EXPECT_TRUE(d.name.empty());
}

TEST(DronecanRoundTrip, GetSetResponseEveryUnionArm) {
    const std::array<ParamValue, 6> values{ParamValue::makeEmpty(),
                                           ParamValue::makeIntegerValue(std::numeric_limits<std::int64_t>::min()),
                                           ParamValue::makeRealValue(-3.25e-7f),
                                           ParamValue::makeBooleanValue(true),
                                           ParamValue::makeStringValue("hello, fsmc"),
                                           ParamValue::makeStringValue(std::string(128, 'z'))};
    const std::array<ParamNumericValue, 3> numerics{ParamNumericValue::makeEmpty(), ParamNumericValue::makeIntegerValue(-123456789),
                                                    ParamNumericValue::makeRealValue(1.5f)};
    int trips = 0;
    for (const ParamValue& v : values) {
        for (const ParamValue& dv : values) {
            for (const ParamNumericValue& mx : numerics) {
                ParamGetSet::Response p;
                p.value = v;
                p.default_value = dv;
                p.max_value = mx;
                p.min_value = numerics[(static_cast<std::size_t>(trips) + 1) % numerics.size()];
                ASSERT_TRUE(assignText(p.name, std::string(static_cast<std::size_t>(trips % 93), 'n')));
                const Bytes b = enc(p);
                ASSERT_LE(b.size(), ParamGetSet::Response::kMaxBytes);
                ParamGetSet::Response d;
                ASSERT_EQ(dec(b, d), Error::None);
                ASSERT_EQ(d, p);
                ++trips;
            }
        }
    }
    EXPECT_EQ(trips, 108);
    // The boolean arm is a uint8 (saturated: a non-zero raw value stays what it is on the wire).
    ParamGetSet::Request q;
    q.value.tag = ParamValue::Tag::BooleanValue;
    q.value.boolean_value = 1;
    q.index = 9000;  // uint13 saturates at 8191
    const Bytes b = enc(q);
    EXPECT_EQ(b, hex("FF FB 01"));  // 8191 = FF + 5 bits 11111, then tag 011; value 01
    EXPECT_EQ(decOk<ParamGetSet::Request>(b).index, 8191);
}

TEST(DronecanRoundTrip, GetSetLargestPayloads) {
    ParamGetSet::Response p;
    p.value = ParamValue::makeStringValue(std::string(128, 'a'));
    p.default_value = ParamValue::makeStringValue(std::string(128, 'b'));
    p.max_value = ParamNumericValue::makeIntegerValue(1);
    p.min_value = ParamNumericValue::makeIntegerValue(2);
    ASSERT_TRUE(assignText(p.name, std::string(92, 'c')));
    const Bytes b = enc(p);
    EXPECT_EQ(b.size(), 370u);  // 371 less the tail array's 7-bit prefix, rounded
    EXPECT_EQ(decOk<ParamGetSet::Response>(b), p);
    ParamGetSet::Request q;
    q.value = ParamValue::makeStringValue(std::string(128, 's'));
    ASSERT_TRUE(assignText(q.name, std::string(92, 'n')));
    EXPECT_EQ(enc(q).size(), 223u);
    EXPECT_FALSE(assignText(q.name, std::string(93, 'n')));
}

TEST(DronecanRoundTrip, GetNodeInfoResponseLargest) {
    GetNodeInfo::Response r;
    r.status = {123456, NodeStatus::kHealthCritical, NodeStatus::kModeSoftwareUpdate, 7, 0xBEEF};
    r.software_version = {1, 2, SoftwareVersion::kOptionalFieldFlagVcsCommit | SoftwareVersion::kOptionalFieldFlagImageCrc,
                          0xDEADBEEF, 0x0123456789ABCDEFULL};
    r.hardware_version.major = 3;
    r.hardware_version.minor = 4;
    for (std::size_t i = 0; i < 16; ++i) r.hardware_version.unique_id[i] = static_cast<std::uint8_t>(0xA0 + i);
    for (std::size_t i = 0; i < 255; ++i) {
        ASSERT_TRUE(r.hardware_version.certificate_of_authenticity.push_back(static_cast<std::uint8_t>(i)));
    }
    EXPECT_FALSE(r.hardware_version.certificate_of_authenticity.push_back(0));
    const std::string name = "org.fsmc.flight_controller." + std::string(80 - 27, 'q');
    ASSERT_TRUE(assignText(r.name, name));
    const Bytes b = enc(r);
    ASSERT_EQ(b.size(), 376u);  // 377 (the DSDL maximum) less the name's 7-bit prefix
    EXPECT_EQ(Bytes(b.begin(), b.begin() + 7), hex("40 E2 01 00 DF EF BE"));  // health 3, mode 3, sub_mode 7: 11 011 111
    EXPECT_EQ(Bytes(b.begin() + 7, b.begin() + 22), hex("01 02 03 EF BE AD DE EF CD AB 89 67 45 23 01"));
    EXPECT_EQ(b[22], 3);
    EXPECT_EQ(b[23], 4);
    EXPECT_EQ(b[24], 0xA0);
    EXPECT_EQ(b[39], 0xAF);
    EXPECT_EQ(b[40], 255);  // the certificate keeps its 8-bit prefix (not the last field)
    EXPECT_EQ(b[41], 0);
    EXPECT_EQ(b[295], 254);
    EXPECT_EQ(std::string(b.begin() + 296, b.end()), name);  // the name has none
    EXPECT_EQ(decOk<GetNodeInfo::Response>(b), r);

    GetNodeInfo::Response small;
    small.status.uptime_sec = 1;
    ASSERT_TRUE(assignText(small.name, "org.fsmc"));
    const Bytes s = enc(small);
    EXPECT_EQ(s.size(), 7u + 15u + 18u + 1u + 8u);
    EXPECT_EQ(decOk<GetNodeInfo::Response>(s), small);
}

TEST(DronecanRoundTrip, ExecuteOpcode) {
    ParamExecuteOpcode::Request q;
    q.opcode = ParamExecuteOpcode::Request::kOpcodeErase;
    q.argument = -2;
    EXPECT_EQ(enc(q), hex("01 FE FF FF FF FF FF"));
    EXPECT_EQ(decOk<ParamExecuteOpcode::Request>(enc(q)), q);
    q.argument = std::int64_t{1} << 50;  // int48 saturates
    EXPECT_EQ(decOk<ParamExecuteOpcode::Request>(enc(q)).argument, (std::int64_t{1} << 47) - 1);

    ParamExecuteOpcode::Response r;
    r.ok = true;
    EXPECT_EQ(enc(r), hex("00 00 00 00 00 00 80"));
    EXPECT_EQ(decOk<ParamExecuteOpcode::Response>(enc(r)), r);
    r.ok = false;
    r.argument = -(std::int64_t{1} << 47);
    EXPECT_EQ(enc(r), hex("00 00 00 00 00 80 00"));
    EXPECT_EQ(decOk<ParamExecuteOpcode::Response>(enc(r)), r);
}

TEST(DronecanRoundTrip, RestartNode) {
    RestartNode::Request q;
    q.magic_number = RestartNode::Request::kMagicNumber;
    EXPECT_EQ(RestartNode::Request::kMagicNumber, 0xACCE551B1EULL);  // the DSDL's MAGIC_NUMBER
    EXPECT_EQ(enc(q), hex("1E 1B 55 CE AC"));
    const auto d = decOk<RestartNode::Request>(hex("1E 1B 55 CE AC"));
    EXPECT_EQ(d.magic_number, RestartNode::Request::kMagicNumber);
    // A wrong magic is a well-formed request the node must refuse (RestartNode::Response ok=false).
    EXPECT_EQ(decOk<RestartNode::Request>(hex("1E 1B 55 CE AD")).magic_number, 0xADCE551B1EULL);
    RestartNode::Request q2;
    EXPECT_EQ(dec(hex("1E 1B 55 CE"), q2), Error::Truncated);

    RestartNode::Response ok{true};
    EXPECT_EQ(enc(ok), hex("80"));
    EXPECT_TRUE(decOk<RestartNode::Response>(hex("80")).ok);
    EXPECT_FALSE(decOk<RestartNode::Response>(hex("00")).ok);
    EXPECT_TRUE(decOk<RestartNode::Response>(hex("FF")).ok);  // padding bits are ignored
}

TEST(DronecanRoundTrip, AhrsWithCovariances) {
    AhrsSolution m;
    m.timestamp.usec = (std::uint64_t{1} << 56) + 5;  // truncated uint56: the low 56 bits
    m.orientation_xyzw = {0.0f, 0.0f, 0.0f, 1.0f};
    for (int i = 0; i < 9; ++i) ASSERT_TRUE(m.orientation_covariance.push_back(0.001f * static_cast<float>(i)));
    for (int i = 0; i < 9; ++i) ASSERT_TRUE(m.angular_velocity_covariance.push_back(0.5f));
    for (int i = 0; i < 9; ++i) ASSERT_TRUE(m.linear_acceleration_covariance.push_back(static_cast<float>(i)));
    const Bytes b = enc(m);
    EXPECT_EQ(b.size(), 83u);  // 84 less the tail's 4-bit prefix
    const auto d = decOk<AhrsSolution>(b);
    EXPECT_EQ(d.timestamp.usec, 5u);
    ASSERT_EQ(d.orientation_covariance.size, 9u);
    for (std::size_t i = 0; i < 9; ++i) EXPECT_F16_NEAR(d.orientation_covariance.items[i], m.orientation_covariance.items[i]);
    ASSERT_EQ(d.angular_velocity_covariance.size, 9u);
    EXPECT_EQ(d.angular_velocity_covariance.items[0], 0.5f);
    EXPECT_EQ(d.linear_acceleration_covariance, m.linear_acceleration_covariance);  // exact in float16
}

TEST(DronecanRoundTrip, CommandsEveryLength) {
    for (std::size_t n = 0; n <= 20; ++n) {
        EscRawCommand m;
        for (std::size_t i = 0; i < n; ++i) m.cmd.push_back(static_cast<std::int16_t>(8191 - 819 * static_cast<int>(i)));
        const Bytes b = enc(m);
        EXPECT_EQ(b.size(), (n * 14 + 7) / 8);
        EXPECT_EQ(decOk<EscRawCommand>(b), m) << n;
    }
    for (std::size_t n = 0; n <= 15; ++n) {
        ActuatorArrayCommand m;
        for (std::size_t i = 0; i < n; ++i) {
            m.commands.push_back({static_cast<std::uint8_t>(i * 17), ActuatorCommand::kCommandTypePwm, 1500.0f});
        }
        const Bytes b = enc(m);
        EXPECT_EQ(b.size(), n * 4);
        EXPECT_EQ(decOk<ActuatorArrayCommand>(b), m) << n;
    }
    EscRawCommand sat;
    sat.cmd.push_back(9000);
    sat.cmd.push_back(-9000);
    const auto d = decOk<EscRawCommand>(enc(sat));
    ASSERT_EQ(d.cmd.size, 2u);
    EXPECT_EQ(d.cmd.items[0], 8191);   // int14 saturates at its maximum
    EXPECT_EQ(d.cmd.items[1], -8192);  // and at its minimum
}

TEST(DronecanRoundTrip, NodeStatusSaturatesNarrowFields) {
    NodeStatus s;
    s.health = 9;   // uint2 -> 3
    s.mode = 200;   // uint3 -> 7
    s.sub_mode = 8; // uint3 -> 7
    const auto d = decOk<NodeStatus>(enc(s));
    EXPECT_EQ(d.health, 3);
    EXPECT_EQ(d.mode, 7);
    EXPECT_EQ(d.sub_mode, 7);
}

// ---- refusals --------------------------------------------------------------------------------------

TEST(DronecanRefuse, TooShortOrTooLong) {
    NodeStatus s;
    EXPECT_EQ(dec(hex("0C 00 00 00 00 34"), s), Error::Truncated);
    EXPECT_EQ(dec(Bytes{}, s), Error::Truncated);
    EXPECT_EQ(dec(hex("0C 00 00 00 00 34 12 00"), s), Error::TrailingBytes);
    SafetyArmingStatus a;
    EXPECT_EQ(dec(Bytes{}, a), Error::Truncated);
    EXPECT_EQ(dec(hex("FF 00"), a), Error::TrailingBytes);
    ParamExecuteOpcode::Response r;
    EXPECT_EQ(dec(hex("00 00 00 00 00 00"), r), Error::Truncated);
    EXPECT_EQ(dec(hex("00 00 00 00 00 00 80 00"), r), Error::TrailingBytes);

    // Every prefix of the 29-byte Solution that ends inside a fixed field is refused.
    const Bytes ahrs = hex("E8 03 00 00 00 00 00 66 2E 66 32 CD 34 6A 3B 00 00 38 00 B4 00 3C 00 00 00 00 00 E8 C8");
    for (std::size_t n = 0; n < ahrs.size(); ++n) {
        AhrsSolution m;
        EXPECT_EQ(dec(Bytes(ahrs.begin(), ahrs.begin() + static_cast<std::ptrdiff_t>(n)), m), Error::Truncated) << n;
    }
    // A tail array that ends in part of an item: the leftover byte is trailing garbage.
    AhrsSolution m;
    Bytes odd = ahrs;
    odd.push_back(0x3C);
    EXPECT_EQ(dec(odd, m), Error::TrailingBytes);
    ActuatorArrayCommand c;
    EXPECT_EQ(dec(hex("00 02 74 2A 01"), c), Error::TrailingBytes);
    EscRawCommand e;
    EXPECT_EQ(dec(hex("E8"), e), Error::TrailingBytes);  // 8 bits: no int14, and not padding
}

TEST(DronecanRefuse, ArrayLengthAboveMaximum) {
    // Tail arrays with one item too many.
    EscRawCommand e;
    EXPECT_EQ(dec(Bytes(37, 0x00), e), Error::ArrayTooLong);  // 296 bits = 21 int14
    EXPECT_EQ(dec(Bytes(35, 0x00), e), Error::None);          // 280 bits = 20 int14
    ActuatorArrayCommand c;
    EXPECT_EQ(dec(Bytes(64, 0x00), c), Error::ArrayTooLong);
    EXPECT_EQ(dec(Bytes(60, 0x00), c), Error::None);
    GetNodeInfo::Response g;
    Bytes info(41 + 81, 0x00);  // empty certificate, 81 name bytes
    EXPECT_EQ(dec(info, g), Error::ArrayTooLong);
    info.pop_back();
    EXPECT_EQ(dec(info, g), Error::None);
    EXPECT_EQ(g.name.size, 80u);

    // Length prefixes above the maximum: covariance (4 bits, max 9).
    Bytes ahrs = hex("E8 03 00 00 00 00 00 66 2E 66 32 CD 34 6A 3B 00 00 38 00 B4 00 3C 00 00 00 00 00 E8 C8");
    AhrsSolution m;
    ahrs[15] = 0x0A;  // void4, then length 10
    EXPECT_EQ(dec(ahrs, m), Error::ArrayTooLong);
    ahrs[15] = 0xF0;  // the void bits are ignored, length 0
    EXPECT_EQ(dec(ahrs, m), Error::None);
    Bytes tail = hex("E8 03 00 00 00 00 00 66 2E 66 32 CD 34 6A 3B 00 00 38 00 B4 00 3C 00 00 00 00 00 E8 C8");
    tail.resize(tail.size() + 20, 0x00);  // 10 tail covariances
    EXPECT_EQ(dec(tail, m), Error::ArrayTooLong);
    tail.erase(tail.end() - 2, tail.end());  // 9 tail covariances
    EXPECT_EQ(dec(tail, m), Error::None);
    EXPECT_EQ(m.linear_acceleration_covariance.size, 9u);

    // The Value string (8-bit prefix, max 128): 129.
    ParamGetSet::Request q;
    Bytes s = hex("00 04 81");
    s.resize(3 + 129, 'a');
    EXPECT_EQ(dec(s, q), Error::ArrayTooLong);
    s[2] = 128;
    s.pop_back();
    EXPECT_EQ(dec(s, q), Error::None);
    EXPECT_EQ(q.value.string_value.size, 128u);
    EXPECT_TRUE(q.name.empty());
    // A certificate longer than the payload is truncated data, not a short array.
    Bytes cert(41, 0x00);
    cert[40] = 10;
    EXPECT_EQ(dec(cert, g), Error::Truncated);
}

TEST(DronecanRefuse, UnionTagOutOfRange) {
    ParamGetSet::Request q;
    for (std::uint8_t tag = 5; tag <= 7; ++tag) {
        EXPECT_EQ(dec(Bytes{0x00, tag}, q), Error::BadUnionTag) << int(tag);
    }
    EXPECT_EQ(dec(Bytes{0x00, 0x00}, q), Error::None);
    ParamGetSet::Response r;
    EXPECT_EQ(dec(hex("05"), r), Error::BadUnionTag);           // value
    EXPECT_EQ(dec(hex("00 07"), r), Error::BadUnionTag);        // default_value
    EXPECT_EQ(dec(hex("00 00 03"), r), Error::BadUnionTag);     // max_value: 2-bit tag 3
    EXPECT_EQ(dec(hex("00 00 00 03"), r), Error::BadUnionTag);  // min_value
    EXPECT_EQ(dec(hex("E0 E0 FC FC"), r), Error::None);         // pad bits ignored
}

TEST(DronecanRefuse, EncodeOutOfRangeOrTooSmall) {
    std::array<std::uint8_t, 64> buf{};
    EscRawCommand e;
    e.cmd.size = 21;
    EXPECT_EQ(encode(e, std::span<std::uint8_t>{buf}).error, Error::ArrayTooLong);
    ParamGetSet::Request q;
    q.value.tag = static_cast<ParamValue::Tag>(5);
    EXPECT_EQ(encode(q, std::span<std::uint8_t>{buf}).error, Error::BadUnionTag);
    ParamGetSet::Response r;
    r.min_value.tag = static_cast<ParamNumericValue::Tag>(3);
    EXPECT_EQ(encode(r, std::span<std::uint8_t>{buf}).error, Error::BadUnionTag);
    AhrsSolution a;
    a.angular_velocity_covariance.size = 10;
    EXPECT_EQ(encode(a, std::span<std::uint8_t>{buf}).error, Error::ArrayTooLong);
    NodeStatus s;
    const EncodeResult small = encode(s, std::span<std::uint8_t>{buf.data(), 6});
    EXPECT_EQ(small.error, Error::BufferTooSmall);
    EXPECT_EQ(small.size, 0u);
    EXPECT_EQ(errorName(Error::BufferTooSmall), "buffer too small");

    // Payload<T> holds any payload of T.
    Payload<GetNodeInfo::Response> p;
    GetNodeInfo::Response g;
    g.hardware_version.certificate_of_authenticity.size = 255;
    g.name.size = 80;
    ASSERT_TRUE(encode(g, p).ok());
    EXPECT_EQ(p.size, 376u);
    GetNodeInfo::Response back;
    EXPECT_EQ(decode(p.view(), back), Error::None);
    EXPECT_EQ(back, g);
}

TEST(DronecanTypes, Constants) {
    EXPECT_EQ(NodeStatus::kDataTypeId, 341);
    EXPECT_EQ(GetNodeInfo::kDataTypeId, 1);
    EXPECT_EQ(ParamGetSet::kDataTypeId, 11);
    EXPECT_EQ(ParamExecuteOpcode::kDataTypeId, 10);
    EXPECT_EQ(RestartNode::kDataTypeId, 5);
    EXPECT_EQ(AhrsSolution::kDataTypeId, 1000);
    EXPECT_EQ(ActuatorArrayCommand::kDataTypeId, 1010);
    EXPECT_EQ(EscRawCommand::kDataTypeId, 1030);
    EXPECT_EQ(SafetyArmingStatus::kDataTypeId, 1100);
    EXPECT_EQ(GetNodeInfo::kKind, Kind::Service);
    EXPECT_EQ(NodeStatus::kKind, Kind::Message);
    EXPECT_EQ(GetNodeInfo::Response::kMaxBytes, 377u);
    EXPECT_EQ(ParamGetSet::Request::kMaxBytes, 224u);
    EXPECT_EQ(ParamGetSet::Response::kMaxBytes, 371u);
    EXPECT_EQ(AhrsSolution::kMaxBytes, 84u);
    EXPECT_EQ(ActuatorArrayCommand::kMaxBytes, 61u);
    EXPECT_EQ(EscRawCommand::kMaxBytes, 36u);
    EXPECT_EQ(SafetyArmingStatus::kMaxBytes, 1u);
    EXPECT_EQ(NodeStatus::kMaxBytes, 7u);
    EXPECT_EQ(AttitudeTarget::kDataTypeId, 20720);  // dsdl/fsmc/20720.AttitudeTarget.uavcan, clear of dsdl/public_ids.txt
    EXPECT_EQ(AttitudeTarget::kMaxBytes, 12u);
    EXPECT_EQ(RestartNode::Request::kMaxBytes, 5u);
    EXPECT_EQ(ParamExecuteOpcode::Response::kMaxBytes, 7u);
    EXPECT_EQ(GetNodeInfo::Request::kMaxBytes, 0u);
}

// The generated signatures against the independent implementation's (docs/dronecan.md) and
// fsmc.AttitudeTarget's (dsdl/README.md); the CRC seeds against the transport's CRC-16.
TEST(DronecanTypes, SignaturesAndCrcSeeds) {
    EXPECT_EQ(NodeStatus::kSignature, 0x0F0868D0C1A7C6F1ULL);
    EXPECT_EQ(GetNodeInfo::kSignature, 0xEE468A8121C46A9EULL);
    EXPECT_EQ(ParamGetSet::kSignature, 0xA7B622F939D1A4D5ULL);
    EXPECT_EQ(ParamExecuteOpcode::kSignature, 0x3B131AC5EB69D2CDULL);
    EXPECT_EQ(RestartNode::kSignature, 0x569E05394A3017F0ULL);
    EXPECT_EQ(AhrsSolution::kSignature, 0x72A63A3C6F41FA9BULL);
    EXPECT_EQ(ActuatorArrayCommand::kSignature, 0xD8A7486238EC3AF3ULL);
    EXPECT_EQ(EscRawCommand::kSignature, 0x217F5C87D7EC951DULL);
    EXPECT_EQ(SafetyArmingStatus::kSignature, 0x8700F375556A8003ULL);
    EXPECT_EQ(AttitudeTarget::kSignature, 0xA8AD5AC02E69E70CULL);
    const auto seed = [](std::uint64_t signature) {
        Crc16 c;
        c.addSignature(signature);
        return c.value();
    };
#define FSMC_SEED(T) EXPECT_EQ(T::kCrcSeed, seed(T::kSignature)) << #T;
    FSMC_SEED(NodeStatus)
    FSMC_SEED(GetNodeInfo)
    FSMC_SEED(ParamGetSet)
    FSMC_SEED(ParamExecuteOpcode)
    FSMC_SEED(RestartNode)
    FSMC_SEED(AhrsSolution)
    FSMC_SEED(ActuatorArrayCommand)
    FSMC_SEED(EscRawCommand)
    FSMC_SEED(SafetyArmingStatus)
    FSMC_SEED(AttitudeTarget)
    FSMC_SEED(ParamValue)
#undef FSMC_SEED
    // The transfer CRC of the ahrs.Solution vector continues from the seed.
    const Transfer ahrs = framesToPayload({"0803E814#4A74E80300000081", "0803E814#0000662E6632CD21",
                                           "0803E814#346A3B0000380001", "0803E814#B4003C0000000021",
                                           "0803E814#00E8C841"});
    Crc16 fromSeed(AhrsSolution::kCrcSeed);
    fromSeed.add(std::span<const std::uint8_t>{ahrs.payload});
    EXPECT_EQ(fromSeed.value(), ahrs.crc);
    EXPECT_EQ(ahrs.crc, 0x744A);
}

// The codecs are constexpr: the NodeStatus vector holds at compile time.
constexpr bool nodeStatusAtCompileTime() {
    std::array<std::uint8_t, 7> buf{};
    NodeStatus s;
    s.uptime_sec = 70000;
    s.health = 1;
    s.mode = 2;
    s.sub_mode = 5;
    const EncodeResult r = encode(s, std::span<std::uint8_t>{buf});
    return r.ok() && r.size == 7 && buf[0] == 0x70 && buf[1] == 0x11 && buf[2] == 0x01 && buf[4] == 0x55;
}
static_assert(nodeStatusAtCompileTime());
static_assert(floatToHalf(1.0f + 0x1p-11f) == 0x3C01);

// The FC's RawIMU decode (raw_imu.hpp: the latest gyro and accelerometer only) against the
// generated decoder, the old path: the same verdict on every length and, when it decodes, the
// same six values bit for bit (NaN payloads included), on random payloads and real messages.
TEST(RawImuLatest, TheGeneratedDecodersVerdictAndValues) {
    std::mt19937 rng(20241225);
    std::uniform_int_distribution<int> byte(0, 255);
    int decodedCount = 0;
    for (int trial = 0; trial < 20000; ++trial) {
        const std::size_t n = static_cast<std::size_t>(trial % 141);  // 0 .. 140 bytes
        std::vector<std::uint8_t> p(n);
        for (auto& b : p) b = static_cast<std::uint8_t>(byte(rng));
        AhrsRawIMU ref{};
        const Error want = decode(std::span<const std::uint8_t>(p), ref);
        RawImuLatest got{};
        got.gyro = {1.5f, 1.5f, 1.5f};
        const Error e = decodeRawImuLatest(std::span<const std::uint8_t>(p), got);
        ASSERT_EQ(e, want) << "size " << n;
        if (want != Error::None) {
            EXPECT_EQ(std::bit_cast<std::uint32_t>(got.gyro[0]), std::bit_cast<std::uint32_t>(1.5f));  // untouched
            continue;
        }
        ++decodedCount;
        for (std::size_t i = 0; i < 3; ++i) {
            ASSERT_EQ(std::bit_cast<std::uint32_t>(got.gyro[i]), std::bit_cast<std::uint32_t>(ref.rate_gyro_latest[i])) << n;
            ASSERT_EQ(std::bit_cast<std::uint32_t>(got.accel[i]), std::bit_cast<std::uint32_t>(ref.accelerometer_latest[i])) << n;
        }
    }
    EXPECT_GT(decodedCount, 5000);  // sizes 47, 49, ... 119: 37 of 141
    // An encoded message (covariance of 0, 9 and 36 items) decodes to its own samples.
    for (const std::size_t items : {std::size_t{0}, std::size_t{9}, std::size_t{36}}) {
        AhrsRawIMU m{};
        m.timestamp.usec = 123456789;
        m.integration_interval = 0.004f;
        m.rate_gyro_latest = {0.125f, -2.5f, 3.0f};
        m.rate_gyro_integral = {1.0f, 2.0f, 3.0f};
        m.accelerometer_latest = {-1.703125f, -3.302734375f, -9.078125f};
        m.accelerometer_integral = {4.0f, 5.0f, 6.0f};
        m.covariance.size = items;
        for (std::size_t i = 0; i < items; ++i) m.covariance.items[i] = 0.01f * static_cast<float>(i);
        Payload<AhrsRawIMU> p;
        ASSERT_TRUE(encode(m, p).ok());
        EXPECT_EQ(p.size, kRawImuFixedBytes + 2 * items);
        RawImuLatest got{};
        ASSERT_EQ(decodeRawImuLatest(p.view(), got), Error::None);
        EXPECT_EQ(got.gyro, m.rate_gyro_latest);
        EXPECT_EQ(got.accel, m.accelerometer_latest);
    }
}

}  // namespace
