// DSDL (DroneCAN / UAVCAN v0) serialisation primitives: a bit writer and a bit reader over a fixed
// byte buffer, the cast modes, and the float16 conversions. Payload level only: no CAN frames, no
// tail byte, no transfer CRC (that is transport.hpp).
//
// What was followed: dronecan.github.io, Specification/3._Data_structure_description_language.md,
// "Data serialization", "Cast mode" and "Byte order and bit order".
//
// Bit order. "Byte order: least significant byte first. Bit order: bits are filled from the most
// significant to the least significant." A field of N bits is taken as its little-endian bytes;
// byte k holds min(8, N - 8k) bits of the field (the last byte of a field whose width is not a
// multiple of 8 holds only its low N mod 8 bits), and these are appended to the stream most
// significant bit first. The stream fills each byte from bit 7 down to bit 0; the final byte is
// padded with zero bits. So an aligned uint16 0x1234 is `34 12`, and health=1 (u2), mode=2 (u3),
// sub_mode=5 (u3) after it give the byte 01 010 101 = 0x55 (the NodeStatus vector), and int14 1000
// (0x03E8) then 2000 (0x07D0) give E8 0F 40 7D... (the esc.RawCommand vector): E8 whole, then the
// low 6 bits of 0x03, then D0 whole, then the low 6 bits of 0x07.
//
// Cast modes (encoding a value that does not fit its field):
//  - saturated (the default of every field without a cast specifier): integers clamp to the
//    field's range (0x44 into uint4 -> 0x0F); bool is 1 for any non-zero value; a float that
//    overflows the narrower type after rounding becomes the largest finite value of its sign
//    (65536.0 -> float16 65504.0); infinities and NaN are preserved.
//  - truncated: integers keep their low N bits (0x44 into uint4 -> 0x04); a float that overflows
//    after rounding becomes the infinity of its sign; NaN is preserved.
//
// float16 rounding (the specification's rule, which is NOT IEEE's ties-to-even): a float32 value is
// rounded to the nearest float16; a value exactly halfway between two float16 values is rounded
// AWAY FROM ZERO (1 + 2^-11 -> 1 + 2^-10). A double is first rounded to float32 (IEEE
// round-to-nearest-even, as a C conversion does), then to float16 as above. Subnormals are kept on
// encoding and decoding (never flushed to zero). Overflow is decided after rounding: 65519 rounds
// to 65504 in either mode; 65520 (the halfway point to 65536) rounds away from zero, overflows, and
// becomes 65504 (saturated) or +infinity (truncated). A finite double beyond float32's range
// overflows the float16 the same way (saturated: 65504, not infinity).
//
// Reading past the end. DSDL v0 defines no implicit zero extension (that is a Cyphal v1 rule):
// a payload shorter than its fixed fields is malformed. A read that needs bits beyond the end
// reads nothing, returns 0 and latches `overrun()`; codec.hpp's decode then refuses the payload
// (Error::Truncated). Nothing is ever read or written outside the buffer.
//
// Firmware rules: header-only, constexpr, noexcept, no heap, no exceptions, no RTTI.
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>

namespace fsmc::dronecan {

/// How a value that does not fit its field is written (the DSDL cast specifier).
enum class Cast : std::uint8_t {
    Saturated,  ///< the DSDL default: clamp (integers), largest finite value (floats)
    Truncated,  ///< drop the excess high bits (integers), infinity (floats)
};

/// Width of a dynamic array's length field: ceil(log2(max_items + 1)) bits (max 1 -> 1, 9 -> 4,
/// 15 -> 4, 20 -> 5, 80 -> 7, 92 -> 7, 128 -> 8, 255 -> 8).
[[nodiscard]] constexpr unsigned lengthFieldBits(std::size_t maxItems) noexcept {
    unsigned bits = 0;
    while (bits < 64 && (std::uint64_t{1} << bits) <= maxItems) {
        ++bits;
    }
    return bits;
}

/// Width of a union's tag: ceil(log2(number_of_fields)) bits (3 fields -> 2, 5 fields -> 3).
[[nodiscard]] constexpr unsigned unionTagBits(std::size_t fields) noexcept {
    unsigned bits = 0;
    while (bits < 64 && (std::uint64_t{1} << bits) < fields) {
        ++bits;
    }
    return bits;
}

// ---- float16 ---------------------------------------------------------------------------------------

inline constexpr std::uint16_t kFloat16MaxFinite = 0x7BFF;  ///< 65504
inline constexpr std::uint16_t kFloat16Infinity = 0x7C00;
inline constexpr std::uint16_t kFloat16SignBit = 0x8000;

/// float32 -> IEEE 754 binary16 bits, rounded to nearest with ties away from zero (the DSDL rule,
/// see the top of this file); overflow after rounding per `cast`; subnormals kept; NaN stays a
/// (quiet) NaN with the sign and the top payload bits; infinities stay infinities.
[[nodiscard]] constexpr std::uint16_t floatToHalf(float value, Cast cast = Cast::Saturated) noexcept {
    const std::uint32_t bits = std::bit_cast<std::uint32_t>(value);
    const auto sign = static_cast<std::uint16_t>((bits >> 16) & kFloat16SignBit);
    const std::uint32_t mag = bits & 0x7FFFFFFFu;
    const auto overflow =
        static_cast<std::uint16_t>(sign | (cast == Cast::Saturated ? kFloat16MaxFinite : kFloat16Infinity));
    if (mag > 0x7F800000u) {  // NaN: quiet it, keep the top 9 payload bits
        return static_cast<std::uint16_t>(sign | 0x7E00u | ((mag >> 13) & 0x01FFu));
    }
    if (mag == 0x7F800000u) {
        return static_cast<std::uint16_t>(sign | kFloat16Infinity);
    }
    const std::int32_t exponent = static_cast<std::int32_t>(mag >> 23) - 127;
    if (exponent > 15) {
        return overflow;  // >= 65536 before rounding
    }
    if (exponent >= -14) {
        // Normal float16 range: re-bias the exponent (127 -> 15) and drop 13 mantissa bits, adding
        // half of the dropped unit first: on the magnitude this is round half up, i.e. half away
        // from zero. A carry out of the mantissa moves into the exponent, as it should.
        const std::uint32_t rebased = mag - (std::uint32_t{127 - 15} << 23);
        const std::uint32_t rounded = (rebased + 0x1000u) >> 13;
        if (rounded >= kFloat16Infinity) {
            return overflow;
        }
        return static_cast<std::uint16_t>(sign | rounded);
    }
    if (exponent < -25) {
        return sign;  // below 2^-25 (half the smallest subnormal): rounds to a signed zero
    }
    // Subnormal float16: the value in units of 2^-24 is m * 2^(exponent + 1), m the 24-bit
    // significand; round half away from zero. Rounding up may give 0x0400, the smallest normal.
    const std::uint32_t significand = (mag & 0x007FFFFFu) | 0x00800000u;
    const auto shift = static_cast<unsigned>(-(exponent + 1));  // 14..24
    const std::uint32_t units = (significand + (std::uint32_t{1} << (shift - 1))) >> shift;
    return static_cast<std::uint16_t>(sign | units);
}

/// The overflow threshold of a double -> float32 conversion: FLT_MAX plus half its unit in the last
/// place; a value at or above it rounds (ties to even: FLT_MAX is odd) beyond float32's range.
inline constexpr double kFloat32OverflowThreshold =
    static_cast<double>(std::numeric_limits<float>::max()) + 0x1p103;

/// float64 -> float32 as the DSDL writes a float32 field from a double: round to nearest even;
/// a finite value that overflows becomes FLT_MAX (saturated) or infinity (truncated) of its sign.
[[nodiscard]] constexpr float doubleToFloat32(double value, Cast cast = Cast::Saturated) noexcept {
    if (value >= kFloat32OverflowThreshold || value <= -kFloat32OverflowThreshold) {  // NaN: neither
        constexpr float inf = std::numeric_limits<float>::infinity();
        constexpr float max = std::numeric_limits<float>::max();
        const bool infinite = value == std::numeric_limits<double>::infinity() ||
                              value == -std::numeric_limits<double>::infinity();
        if (infinite || cast == Cast::Truncated) {
            return value > 0.0 ? inf : -inf;
        }
        return value > 0.0 ? max : -max;
    }
    return static_cast<float>(value);  // NaN and in-range values: a defined IEEE conversion
}

/// float64 -> float16: first to float32 (nearest even), then to float16 (ties away from zero). A
/// finite value too large for float32 overflows the float16 per `cast` (saturated: 65504).
[[nodiscard]] constexpr std::uint16_t floatToHalf(double value, Cast cast = Cast::Saturated) noexcept {
    return floatToHalf(doubleToFloat32(value, cast), cast);
}

/// IEEE 754 binary16 bits -> float32, exactly (every float16 is a float32; subnormals kept, NaN
/// payload kept).
[[nodiscard]] constexpr float halfToFloat(std::uint16_t half) noexcept {
    const std::uint32_t sign = static_cast<std::uint32_t>(half & kFloat16SignBit) << 16;
    const std::uint32_t exponent = (static_cast<std::uint32_t>(half) >> 10) & 0x1Fu;
    std::uint32_t fraction = static_cast<std::uint32_t>(half) & 0x03FFu;
    std::uint32_t bits = 0;
    if (exponent == 0x1Fu) {
        bits = sign | 0x7F800000u | (fraction << 13);
    } else if (exponent != 0) {
        bits = sign | ((exponent + (127 - 15)) << 23) | (fraction << 13);
    } else if (fraction == 0) {
        bits = sign;
    } else {
        // Subnormal: fraction * 2^-24; normalise to 1.f * 2^e.
        std::int32_t e = -14;
        while ((fraction & 0x0400u) == 0) {
            fraction <<= 1;
            --e;
        }
        fraction &= 0x03FFu;
        bits = sign | (static_cast<std::uint32_t>(e + 127) << 23) | (fraction << 13);
    }
    return std::bit_cast<float>(bits);
}

// ---- the bit writer --------------------------------------------------------------------------------

/// Appends DSDL fields to a fixed byte buffer. A write that does not fit (or a width outside
/// 1..64) writes nothing and latches `overflow()`; `byteLength()` is the payload length so far
/// (the last byte padded with zero bits). Bytes are cleared as the stream reaches them, so the
/// buffer needs no preparation.
class BitWriter {
public:
    constexpr explicit BitWriter(std::span<std::uint8_t> buffer) noexcept : buffer_(buffer) {}

    /// The low `bits` bits of `raw`, as they are (two's complement for signed values).
    constexpr void writeRaw(std::uint64_t raw, unsigned bits) noexcept {
        if (!reserve(bits)) {
            return;
        }
        for (unsigned k = 0; 8 * k < bits; ++k) {
            const unsigned count = bits - 8 * k < 8 ? bits - 8 * k : 8;
            putBits(static_cast<std::uint8_t>((raw >> (8 * k)) & 0xFFu), count);
        }
    }

    /// uintN, N in 1..64.
    constexpr void writeUnsigned(std::uint64_t value, unsigned bits, Cast cast = Cast::Saturated) noexcept {
        if (cast == Cast::Saturated && bits < 64) {
            const std::uint64_t max = (std::uint64_t{1} << bits) - 1;
            value = value > max ? max : value;
        }
        writeRaw(value, bits);
    }

    /// intN, N in 1..64 (DSDL defines signed fields of 2..64 bits).
    constexpr void writeSigned(std::int64_t value, unsigned bits, Cast cast = Cast::Saturated) noexcept {
        if (cast == Cast::Saturated && bits >= 1 && bits < 64) {
            const std::int64_t max = static_cast<std::int64_t>((std::uint64_t{1} << (bits - 1)) - 1);
            const std::int64_t min = -max - 1;
            value = value > max ? max : (value < min ? min : value);
        }
        writeRaw(static_cast<std::uint64_t>(value), bits);
    }

    constexpr void writeBool(bool value) noexcept { writeRaw(value ? 1u : 0u, 1); }

    /// voidN: N zero bits (any N; split into 64-bit pieces).
    constexpr void writeVoid(unsigned bits) noexcept {
        while (bits > 64) {
            writeRaw(0, 64);
            bits -= 64;
        }
        if (bits > 0) {
            writeRaw(0, bits);
        }
    }

    constexpr void writeFloat16(float value, Cast cast = Cast::Saturated) noexcept {
        writeRaw(floatToHalf(value, cast), 16);
    }
    constexpr void writeFloat32(float value) noexcept { writeRaw(std::bit_cast<std::uint32_t>(value), 32); }
    constexpr void writeFloat32(double value, Cast cast = Cast::Saturated) noexcept {
        writeFloat32(doubleToFloat32(value, cast));
    }
    constexpr void writeFloat64(double value) noexcept { writeRaw(std::bit_cast<std::uint64_t>(value), 64); }

    [[nodiscard]] constexpr bool overflow() const noexcept { return overflow_; }
    [[nodiscard]] constexpr bool ok() const noexcept { return !overflow_; }
    [[nodiscard]] constexpr std::size_t bitLength() const noexcept { return bit_; }
    [[nodiscard]] constexpr std::size_t byteLength() const noexcept { return (bit_ + 7) / 8; }
    [[nodiscard]] constexpr std::size_t capacityBits() const noexcept { return buffer_.size() * 8; }

private:
    constexpr bool reserve(unsigned bits) noexcept {
        if (overflow_ || bits == 0 || bits > 64 || bit_ + bits > capacityBits()) {
            overflow_ = true;
            return false;
        }
        return true;
    }

    // The low `count` (1..8) bits of `chunk`, most significant first: at most two bytes touched,
    // the bits below the stream's end left zero (a byte the stream enters starts cleared, so the
    // padding is zero). reserve() has checked the room.
    constexpr void putBits(std::uint8_t chunk, unsigned count) noexcept {
        const std::size_t index = bit_ / 8;
        const auto offset = static_cast<unsigned>(bit_ % 8);  // bits of byte `index` already used
        const unsigned bits = static_cast<unsigned>(chunk) & ((1u << count) - 1u);
        // The chunk placed in a 16-bit window whose top byte is byte `index`.
        const unsigned window = bits << (16u - offset - count);
        const auto high = static_cast<std::uint8_t>(window >> 8);
        buffer_[index] = offset == 0 ? high : static_cast<std::uint8_t>(buffer_[index] | high);
        if (offset + count > 8u) buffer_[index + 1] = static_cast<std::uint8_t>(window & 0xFFu);
        bit_ += count;
    }

    std::span<std::uint8_t> buffer_;
    std::size_t bit_ = 0;
    bool overflow_ = false;
};

// ---- the bit reader --------------------------------------------------------------------------------

/// Reads DSDL fields from a received payload. A read that needs bits past the end (or a width
/// outside 1..64) reads nothing, returns 0 and latches `overrun()` (see the top of this file).
class BitReader {
public:
    constexpr explicit BitReader(std::span<const std::uint8_t> payload) noexcept : payload_(payload) {}

    /// The raw `bits` bits (1..64), zero-extended.
    [[nodiscard]] constexpr std::uint64_t readUnsigned(unsigned bits) noexcept {
        if (overrun_ || bits == 0 || bits > 64 || bits > remainingBits()) {
            overrun_ = true;
            return 0;
        }
        if (bit_ % 8 == 0 && bits % 8 == 0 && bits <= 32) {
            // A whole-byte field on a byte boundary (RawIMU's are all): its bytes as they stand,
            // least significant first.
            const std::uint8_t* p = payload_.data() + bit_ / 8;
            std::uint32_t v = 0;
            for (unsigned k = 0; 8 * k < bits; ++k) v |= static_cast<std::uint32_t>(p[k]) << (8 * k);
            bit_ += bits;
            return v;
        }
        std::uint64_t value = 0;
        for (unsigned k = 0; 8 * k < bits; ++k) {
            const unsigned count = bits - 8 * k < 8 ? bits - 8 * k : 8;
            value |= static_cast<std::uint64_t>(getBits(count)) << (8 * k);
        }
        return value;
    }

    /// intN (two's complement), sign-extended.
    [[nodiscard]] constexpr std::int64_t readSigned(unsigned bits) noexcept {
        std::uint64_t raw = readUnsigned(bits);
        if (bits >= 1 && bits < 64 && ((raw >> (bits - 1)) & 1u) != 0) {
            raw |= ~((std::uint64_t{1} << bits) - 1);
        }
        return static_cast<std::int64_t>(raw);
    }

    [[nodiscard]] constexpr bool readBool() noexcept { return readUnsigned(1) != 0; }

    /// voidN: skipped (contents ignored, as the specification says).
    constexpr void skip(unsigned bits) noexcept {
        if (overrun_ || bits > remainingBits()) {
            overrun_ = true;
            return;
        }
        bit_ += bits;
    }

    [[nodiscard]] constexpr float readFloat16() noexcept {
        return halfToFloat(static_cast<std::uint16_t>(readUnsigned(16)));
    }
    [[nodiscard]] constexpr float readFloat32() noexcept {
        return std::bit_cast<float>(static_cast<std::uint32_t>(readUnsigned(32)));
    }
    [[nodiscard]] constexpr double readFloat64() noexcept { return std::bit_cast<double>(readUnsigned(64)); }

    [[nodiscard]] constexpr bool overrun() const noexcept { return overrun_; }
    [[nodiscard]] constexpr bool ok() const noexcept { return !overrun_; }
    [[nodiscard]] constexpr std::size_t position() const noexcept { return bit_; }
    [[nodiscard]] constexpr std::size_t totalBits() const noexcept { return payload_.size() * 8; }
    [[nodiscard]] constexpr std::size_t remainingBits() const noexcept { return totalBits() - bit_; }

private:
    // `count` (1..8) bits, the first read becoming the most significant: the two bytes the bits
    // span as one 16-bit window (the second only when they reach into it; readUnsigned has checked
    // that they are there).
    constexpr std::uint8_t getBits(unsigned count) noexcept {
        const std::size_t index = bit_ / 8;
        const auto offset = static_cast<unsigned>(bit_ % 8);
        unsigned window = static_cast<unsigned>(payload_[index]) << 8;
        if (offset + count > 8u) window |= payload_[index + 1];
        bit_ += count;
        return static_cast<std::uint8_t>((window >> (16u - offset - count)) & ((1u << count) - 1u));
    }

    std::span<const std::uint8_t> payload_;
    std::size_t bit_ = 0;
    bool overrun_ = false;
};

}  // namespace fsmc::dronecan
