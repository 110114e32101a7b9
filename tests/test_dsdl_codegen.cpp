// The C++ that tools/dsdl_codegen.py writes, on the hand-made DSDL types of tests/dsdl/codegen/demo/
// (generated into the build tree as dsdl_demo_types.hpp): every rule of the specification's
// "Data structure description language" once, byte for byte. Each vector was worked out by hand
// from the rule "a field's little-endian bytes, each byte's bits most significant first, packed
// without alignment" (the bit strings are in the comments). The real types' vectors are in
// test_dronecan_dsdl.cpp.
#include "dsdl_demo_types.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace {

using namespace fsmc::dronecan;
using Bytes = std::vector<std::uint8_t>;

Bytes hex(std::string_view text) {
    Bytes out;
    int nibble = -1;
    for (const char c : text) {
        int v = -1;
        if (c >= '0' && c <= '9') v = c - '0';
        if (c >= 'A' && c <= 'F') v = c - 'A' + 10;
        if (v < 0) continue;
        if (nibble < 0) {
            nibble = v;
        } else {
            out.push_back(static_cast<std::uint8_t>(nibble * 16 + v));
            nibble = -1;
        }
    }
    return out;
}

template <class T>
Bytes enc(const T& value) {
    Payload<T> p;
    const EncodeResult r = encode(value, p);
    EXPECT_TRUE(r.ok()) << errorName(r.error);
    const auto v = p.view();
    return Bytes(v.begin(), v.end());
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

template <std::size_t N>
BoundedArray<std::uint8_t, N> bytesOf(std::string_view s) {
    BoundedArray<std::uint8_t, N> a;
    EXPECT_TRUE(assignText(a, s));
    return a;
}

// ---- void padding, cast modes, float16 ---------------------------------------------------------------

TEST(DsdlCodegen, VoidPaddingIsZeroWhenWrittenAndIgnoredWhenRead) {
    Padded p;
    p.a = 5;
    p.b = 0xAB;
    p.c = true;
    // 101 00000 | 10101011 | 00 1 (pad 00000)
    EXPECT_EQ(enc(p), hex("A0 AB 20"));
    EXPECT_EQ(decOk<Padded>(hex("BF AB FF")), p);  // void and pad bits set: ignored
    EXPECT_EQ(Padded::kMaxBits, 19u);
    EXPECT_EQ(Padded::kMaxBytes, 3u);
    Padded q;
    EXPECT_EQ(dec(hex("A0 AB"), q), Error::Truncated);
}

TEST(DsdlCodegen, SaturatedAndTruncatedCastsAndFloat16) {
    Casts c;
    c.su = 0x44;                    // uint4 saturated -> 1111
    c.tu = 0x44;                    // uint4 truncated -> 0100
    c.si = -100;                    // int5 saturated -> -16 = 10000
    c.ti = -100;                    // int5 truncated -> low 5 bits 11100
    c.sf = 65520.0f;                // rounds beyond 65504: saturated 0x7BFF
    c.tf = 65520.0f;                // truncated: +infinity 0x7C00
    c.rounded = 1.0f + 0x1p-11f;    // a tie: away from zero, 0x3C01
    c.flag = true;
    // 1111 0100 | 10000 111 | 00 + FF, 7B, 00, 7C, 01, 3C (each LSB byte first) | 1
    EXPECT_EQ(enc(c), hex("F4 87 3F DE C0 1F 00 4F 20"));
    const Casts d = decOk<Casts>(hex("F4 87 3F DE C0 1F 00 4F 20"));
    EXPECT_EQ(d.su, 15);
    EXPECT_EQ(d.tu, 4);
    EXPECT_EQ(d.si, -16);
    EXPECT_EQ(d.ti, -4);  // 11100 read as int5
    EXPECT_EQ(d.sf, 65504.0f);
    EXPECT_TRUE(std::isinf(d.tf) && d.tf > 0);
    EXPECT_EQ(d.rounded, 1.0f + 0x1p-10f);
    EXPECT_TRUE(d.flag);
    // Infinity and NaN survive the saturated mode.
    Casts e;
    e.sf = -std::numeric_limits<float>::infinity();
    e.tf = std::numeric_limits<float>::quiet_NaN();
    const Casts f = decOk<Casts>(enc(e));
    EXPECT_TRUE(std::isinf(f.sf) && f.sf < 0);
    EXPECT_TRUE(std::isnan(f.tf));
}

// ---- arrays ------------------------------------------------------------------------------------------

TEST(DsdlCodegen, StaticAndDynamicArraysBeforeTheLastField) {
    Arrays a;
    a.fixed = {1, 2, 3};
    for (const int x : {-8, 7, -1}) ASSERT_TRUE(a.small.push_back(static_cast<std::int8_t>(x)));
    a.halves = {1.5f, -2.0f};
    ASSERT_TRUE(a.octets.push_back(0xAA));
    a.guard = 9;
    // 01 02 03 | 011 (3 items) 1000 0111 1111 | 3E00 0xC000 (float16 1.5, -2) | 01 10101010 | 1001
    EXPECT_EQ(enc(a), hex("01 02 03 70 FE 00 7C 01 80 D5 48"));
    EXPECT_EQ(decOk<Arrays>(enc(a)), a);
    EXPECT_EQ(Arrays::kMaxSmall, 5u);
    EXPECT_EQ(Arrays::kMaxOctets, 2u);  // [<3]
    EXPECT_EQ(Arrays::kMaxBits, 24u + 3u + 20u + 32u + 2u + 16u + 4u);
    // A length prefix above the maximum: small's 3 bits say 6.
    Arrays b;
    EXPECT_EQ(dec(hex("01 02 03 C0 00 00 00 00 00 00 00"), b), Error::ArrayTooLong);
    Arrays c = a;
    c.octets.size = 3;
    Payload<Arrays> p;
    EXPECT_EQ(encode(c, p).error, Error::ArrayTooLong);
}

TEST(DsdlCodegen, TailArrayOptimisationAtTheTopLevel) {
    Tail t;
    t.head = 1;
    ASSERT_TRUE(t.items.push_back(0xABC));
    ASSERT_TRUE(t.items.push_back(0x123));
    // 01 | BC 1010 | 23 0001: no length prefix
    EXPECT_EQ(enc(t), hex("01 BC A2 31"));
    EXPECT_EQ(decOk<Tail>(hex("01 BC A2 31")), t);
    Tail u;
    EXPECT_EQ(dec(hex("01"), u), Error::None);
    EXPECT_TRUE(u.items.empty());
    EXPECT_EQ(dec(hex("01 BC A2 31 00"), u), Error::TrailingBytes);  // 8 bits left: no item, not padding
    EXPECT_EQ(dec(hex("01 BC A2 31 00 00"), u), Error::None);        // 40 bits: 3 items, 4 of padding
    EXPECT_EQ(u.items.size, 3u);
    EXPECT_EQ(dec(Bytes(9, 0x00), u), Error::ArrayTooLong);          // 64 bits after head: 5 items
    EXPECT_EQ(dec(Bytes(8, 0x00), u), Error::TrailingBytes);         // 56: 4 items and 8 bits
    EXPECT_EQ(dec(Bytes(7, 0x00), u), Error::None);                  // 48: 4 items exactly
    EXPECT_EQ(u.items.size, 4u);
}

TEST(DsdlCodegen, NoOptimisationForItemsUnderEightBits) {
    BitTail b;
    b.head = 0x80;
    for (const bool f : {true, false, true}) ASSERT_TRUE(b.flags.push_back(f));
    // 80 | 0011 1 0 1 (pad 0)
    EXPECT_EQ(enc(b), hex("80 3A"));
    EXPECT_EQ(decOk<BitTail>(hex("80 3A")), b);
    BitTail c;
    EXPECT_EQ(dec(hex("80"), c), Error::Truncated);  // the prefix is due
}

TEST(DsdlCodegen, NestedTypesTheOptimisationReachesOnlyTheLast) {
    Nested n;
    n.first.head = 2;
    ASSERT_TRUE(n.first.items.push_back(0x111));
    n.n = 5;
    n.last.head = 3;
    ASSERT_TRUE(n.last.items.push_back(0xFFF));
    ASSERT_TRUE(n.last.items.push_back(0x001));
    // 02 | 001 (prefix) 11 0001 | 0101 | 03 | FF 1111 | 01 0000 (no prefix)
    EXPECT_EQ(enc(n), hex("02 22 22 A0 7F FE 02 00"));
    EXPECT_EQ(decOk<Nested>(hex("02 22 22 A0 7F FE 02 00")), n);
    Nested m;
    EXPECT_EQ(dec(hex("02 A0 00 00 00 00 00 00"), m), Error::ArrayTooLong);  // first's prefix 5 > 4
}

TEST(DsdlCodegen, SpecificationRootX) {
    X x;
    Q a;
    a.fooz = -1;
    ASSERT_TRUE(a.array.push_back(1));
    ASSERT_TRUE(a.array.push_back(2));
    Q b;
    b.fooz = 3;
    ASSERT_TRUE(b.array.push_back(9));
    ASSERT_TRUE(x.array.push_back(a));
    ASSERT_TRUE(x.array.push_back(b));
    // 10 (2 items: Q is under 8 bits, so a prefix) | 1111 10 01 02 (first Q: prefix 2) | 0011 09 (last Q: none)
    EXPECT_EQ(enc(x), hex("BE 01 02 30 90"));
    EXPECT_EQ(decOk<X>(hex("BE 01 02 30 90")), x);
}

TEST(DsdlCodegen, SpecificationRootZVariableLengthTail) {
    Z z;
    A a;
    a.foo = 7;
    for (const std::uint8_t v : {1, 2, 3}) ASSERT_TRUE(a.array.push_back(v));
    A b;
    b.foo = 8;
    ASSERT_TRUE(z.array.push_back(a));
    ASSERT_TRUE(z.array.push_back(b));
    // no outer prefix | 07 0011 01 02 03 | 08 0000: the items' arrays keep theirs
    EXPECT_EQ(enc(z), hex("07 30 10 20 30 80"));
    EXPECT_EQ(decOk<Z>(hex("07 30 10 20 30 80")), z);
    Z y;
    EXPECT_EQ(dec(hex("07 30 10 20 30 80 01 00"), y), Error::ArrayTooLong);  // a third item
    EXPECT_EQ(dec(hex("07 30 10 20"), y), Error::Truncated);                 // the first item cut short
    EXPECT_EQ(dec(Bytes{}, y), Error::None);
    EXPECT_TRUE(y.array.empty());
}

// ---- unions ------------------------------------------------------------------------------------------

TEST(DsdlCodegen, SpecificationUnionExample) {
    EXPECT_EQ(Choice::kTagBits, 2u);
    EXPECT_EQ(Choice::kFields, 3u);
    EXPECT_EQ(Choice::kFoo, 42);  // a constant, not a field
    // The specification: b = 7 is 01000001 11000000.
    EXPECT_EQ(enc(Choice::makeB(7)), hex("41 C0"));
    const Choice d = decOk<Choice>(hex("41 C0"));
    EXPECT_EQ(d.tag, Choice::Tag::B);
    EXPECT_EQ(d.b, 7);
    EXPECT_EQ(d, Choice::makeB(7));
    EXPECT_NE(d, Choice::makeA(7));
    const Choice c = decOk<Choice>(enc(Choice::makeC(-0.5)));
    EXPECT_EQ(c.c, -0.5);
    Choice bad;
    EXPECT_EQ(dec(hex("C0 00 00"), bad), Error::BadUnionTag);  // tag 3 of 3 fields
    bad.tag = static_cast<Choice::Tag>(3);
    Payload<Choice> p;
    EXPECT_EQ(encode(bad, p).error, Error::BadUnionTag);
}

TEST(DsdlCodegen, UnionArmOptimisedOnlyWhenLast) {
    Holder h;
    h.inner = Pick::makeText("hi");
    h.outer = Pick::makeText("abc");
    // 1 010 'h' 'i' (inner: the text keeps its 3-bit prefix) | 1 'a' 'b' 'c' (outer, last: none)
    EXPECT_EQ(enc(h), hex("A6 86 9B 0B 13 18"));
    EXPECT_EQ(decOk<Holder>(hex("A6 86 9B 0B 13 18")), h);
    h.inner = Pick::makeSmall(0x55);
    h.outer = Pick::makeSmall(0x66);
    EXPECT_EQ(enc(h), hex("2A 99 80"));  // 0 01010101 0 01100110
    EXPECT_EQ(decOk<Holder>(hex("2A 99 80")), h);
    EXPECT_EQ(Pick::makeText(std::string(5, 'x')).text.size, 0u);  // too long for [<=4]
    EXPECT_EQ(Pick::makeText(bytesOf<4>("wxyz")), Pick::makeText("wxyz"));
    // At the top level the text arm is optimised too.
    EXPECT_EQ(enc(Pick::makeText("ok")), hex("B7 B5 80"));  // 1 'o' 'k'
    EXPECT_EQ(decOk<Pick>(hex("B7 B5 80")).text, bytesOf<4>("ok"));
}

// ---- services, constants, signatures ---------------------------------------------------------------

TEST(DsdlCodegen, ServiceRequestAndResponse) {
    EXPECT_EQ(Ping::kKind, Kind::Service);
    EXPECT_EQ(Ping::kDataTypeId, 7);
    EXPECT_EQ(Ping::Request::kKindEcho, 1);
    EXPECT_TRUE(Ping::Response::kOk);
    Ping::Request q;
    q.kind = Ping::Request::kKindEcho;
    ASSERT_TRUE(q.payload.push_back(0xDE));
    ASSERT_TRUE(q.payload.push_back(0xAD));
    EXPECT_EQ(enc(q), hex("01 DE AD"));  // the payload is the request's tail array
    EXPECT_EQ(decOk<Ping::Request>(hex("01 DE AD")), q);
    Ping::Response r;
    r.ok = true;
    r.code = -1000;
    EXPECT_EQ(enc(r), hex("8C 60"));  // 1 | 0x18 1100 (int12 -1000 = 0xC18)
    EXPECT_EQ(decOk<Ping::Response>(hex("8C 60")), r);
    r.ok = false;
    r.code = 5000;  // int12 saturates at 2047
    EXPECT_EQ(enc(r), hex("7F B8"));
    EXPECT_EQ(Ping::Request::kMaxBytes, 10u);  // 8 + 4 + 64 bits
    EXPECT_EQ(Ping::Response::kMaxBytes, 2u);
}

TEST(DsdlCodegen, ConstantsOfEveryInitializer) {
    static_assert(Consts::kEnabled);
    static_assert(Consts::kNegative == -42);
    static_assert(Consts::kHex == 0xBEEF);
    static_assert(Consts::kBinary == 5 && Consts::kOctal == 15);
    static_assert(Consts::kLetter == 'a' && Consts::kNewline == '\n');
    static_assert(Consts::kHalf == 12.5f && Consts::kQuarter == 0.25f && Consts::kWhole == 3.0f);
    static_assert(Consts::kHuge == 1e300);
    static_assert(Consts::kLargest == std::numeric_limits<std::uint64_t>::max());
    static_assert(Consts::kSmallest == std::numeric_limits<std::int64_t>::min());
    static_assert(Consts::kMinus == std::numeric_limits<std::int32_t>::min());
    EXPECT_EQ(Consts::kDataTypeId, 20001);
    EXPECT_EQ(enc(Consts{7}), hex("07"));  // constants take no bits
}

// kCrcSeed is where the transfer CRC (CRC-16-CCITT-FALSE) stands after the signature's 8 bytes,
// least significant first: a plain bitwise CRC here against the generator's value.
std::uint16_t crcAfterSignature(std::uint64_t signature) {
    std::uint16_t crc = 0xFFFF;
    for (int i = 0; i < 8; ++i) {
        crc = static_cast<std::uint16_t>(crc ^ (((signature >> (8 * i)) & 0xFFu) << 8));
        for (int k = 0; k < 8; ++k) {
            crc = static_cast<std::uint16_t>((crc & 0x8000u) != 0 ? (crc << 1) ^ 0x1021u : crc << 1);
        }
    }
    return crc;
}

TEST(DsdlCodegen, CrcSeedFollowsTheSignature) {
    EXPECT_EQ(Ping::kCrcSeed, crcAfterSignature(Ping::kSignature));
    EXPECT_EQ(Consts::kCrcSeed, crcAfterSignature(Consts::kSignature));
    EXPECT_EQ(Z::kCrcSeed, crcAfterSignature(Z::kSignature));
    EXPECT_NE(Z::kSignature, A::kSignature);  // Z's signature is extended by A's
}

// The payload list: the listed types in their order, a service as its request and response.
TEST(DsdlCodegen, PayloadList) {
    std::vector<std::string> names;
#define FSMC_NAME(T) names.emplace_back(#T);
    FSMC_DRONECAN_PAYLOAD_TYPES(FSMC_NAME)
#undef FSMC_NAME
    const std::vector<std::string> want{
        "fsmc::dronecan::Padded",  "fsmc::dronecan::Casts",         "fsmc::dronecan::Arrays",
        "fsmc::dronecan::Tail",    "fsmc::dronecan::BitTail",       "fsmc::dronecan::Nested",
        "fsmc::dronecan::X",       "fsmc::dronecan::Z",             "fsmc::dronecan::Choice",
        "fsmc::dronecan::Holder",  "fsmc::dronecan::Ping::Request", "fsmc::dronecan::Ping::Response",
        "fsmc::dronecan::Consts"};
    EXPECT_EQ(names, want);
}

}  // namespace
