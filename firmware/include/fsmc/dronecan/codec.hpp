// What the generated DSDL codecs (fsmc/dronecan/types.hpp, written at build time by
// tools/dsdl_codegen.py from dsdl/) and their callers share: the errors, the dynamic array, the
// text helpers, and encode/decode of a whole payload. The bit writer and reader are dsdl.hpp's.
//
// A generated type T has `template <bool Tao> static Error encodeFields(BitWriter&, const T&)` and
// `decodeFields<Tao>(BitReader&, T&)`; Tao is true for the top-level type, whose last field may use
// the tail array optimisation (Specification/3._Data_structure_description_language.md, "Dynamic
// arrays"), and is decided at compile time. encode/decode below call them with Tao = true.
//
// Decoding refuses (returns an Error, never reads out of bounds): a payload shorter than its
// fields (Truncated), an array length above its maximum (ArrayTooLong, including a tail array with
// more items than its maximum), a union tag beyond the last field (BadUnionTag), and a payload
// longer than the fields it holds rounded up to a byte (TrailingBytes: the re-encoded length must
// equal the received one). On an error the output struct is partly written: do not use it.
// Encoding refuses a struct whose array size or union tag is out of range, and a buffer that is
// too small; a buffer of T::kMaxBytes always suffices.
//
// Firmware rules: header-only, constexpr, noexcept, no heap (fixed std::array + length), no
// exceptions, no RTTI.
#pragma once

#include "fsmc/dronecan/dsdl.hpp"

#include <array>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace fsmc::dronecan {

/// Message (broadcast) or service (request/response pair).
enum class Kind : std::uint8_t { Message, Service };

/// Why a payload could not be encoded or decoded.
enum class Error : std::uint8_t {
    None,
    Truncated,       ///< decode: the payload ends inside a field
    ArrayTooLong,    ///< a dynamic array's length exceeds its maximum
    BadUnionTag,     ///< a union tag names no field
    TrailingBytes,   ///< decode: bytes after the last field (more than the padding)
    BufferTooSmall,  ///< encode: the output buffer cannot hold the payload
};

[[nodiscard]] constexpr std::string_view errorName(Error e) noexcept {
    switch (e) {
        case Error::None: return "none";
        case Error::Truncated: return "truncated";
        case Error::ArrayTooLong: return "array too long";
        case Error::BadUnionTag: return "bad union tag";
        case Error::TrailingBytes: return "trailing bytes";
        case Error::BufferTooSmall: return "buffer too small";
    }
    return "unknown";
}

/// Result of an encode: the payload length in bytes when `error` is None.
struct EncodeResult {
    Error error = Error::None;
    std::size_t size = 0;
    [[nodiscard]] constexpr bool ok() const noexcept { return error == Error::None; }
};

/// A DSDL dynamic array T[<=N]: fixed storage and a length. `size` may be set directly; an encode
/// refuses a size above N (Error::ArrayTooLong). Equality compares the first `size` items only.
template <class T, std::size_t N>
struct BoundedArray {
    static constexpr std::size_t kCapacity = N;
    std::array<T, N> items{};
    std::size_t size = 0;

    /// Appends `v`; false (nothing changed) when full.
    constexpr bool push_back(const T& v) noexcept {
        if (size >= N) {
            return false;
        }
        items[size++] = v;
        return true;
    }
    constexpr void clear() noexcept { size = 0; }
    [[nodiscard]] constexpr bool empty() const noexcept { return size == 0; }
    [[nodiscard]] constexpr const T* begin() const noexcept { return items.data(); }
    [[nodiscard]] constexpr const T* end() const noexcept { return items.data() + (size <= N ? size : N); }

    friend constexpr bool operator==(const BoundedArray& a, const BoundedArray& b) noexcept {
        if (a.size != b.size) {
            return false;
        }
        const std::size_t n = a.size <= N ? a.size : N;
        for (std::size_t i = 0; i < n; ++i) {
            if (!(a.items[i] == b.items[i])) {
                return false;
            }
        }
        return true;
    }
};

/// Text fields (uint8 arrays): replaces the content with `text`; false (and empty) when it is
/// longer than N.
template <std::size_t N>
constexpr bool assignText(BoundedArray<std::uint8_t, N>& a, std::string_view text) noexcept {
    if (text.size() > N) {
        a.size = 0;
        return false;
    }
    for (std::size_t i = 0; i < text.size(); ++i) {
        a.items[i] = static_cast<std::uint8_t>(text[i]);
    }
    a.size = text.size();
    return true;
}

/// Text fields: the content as characters (the bytes as they are).
template <std::size_t N>
[[nodiscard]] std::string_view textView(const BoundedArray<std::uint8_t, N>& a) noexcept {
    return {reinterpret_cast<const char*>(a.items.data()), a.size <= N ? a.size : N};
}

/// A type with a payload codec (a message, a service's Request or Response, or a nested type).
template <class T>
concept DsdlCodec = requires(BitWriter& w, BitReader& r, const T& c, T& m) {
    { T::kMaxBytes } -> std::convertible_to<std::size_t>;
    { T::template encodeFields<true>(w, c) } -> std::same_as<Error>;
    { T::template decodeFields<true>(r, m) } -> std::same_as<Error>;
};

/// Serialises `value` as a top-level payload (tail array optimisation on its last field) into
/// `out`; a buffer of T::kMaxBytes always suffices. On an error nothing usable is in `out`.
template <DsdlCodec T>
[[nodiscard]] constexpr EncodeResult encode(const T& value, std::span<std::uint8_t> out) noexcept {
    BitWriter w(out);
    const Error e = T::template encodeFields<true>(w, value);
    if (e != Error::None) {
        return {e, 0};
    }
    if (!w.ok()) {
        return {Error::BufferTooSmall, 0};
    }
    return {Error::None, w.byteLength()};
}

/// Deserialises a whole received payload into `out` (see the top of this file for what is
/// refused). Error::None: `out` holds the value; otherwise do not use `out`.
template <DsdlCodec T>
[[nodiscard]] constexpr Error decode(std::span<const std::uint8_t> payload, T& out) noexcept {
    BitReader r(payload);
    const Error e = T::template decodeFields<true>(r, out);
    if (!r.ok()) {
        return Error::Truncated;
    }
    if (e != Error::None) {
        return e;
    }
    if ((r.position() + 7) / 8 != payload.size()) {
        return Error::TrailingBytes;
    }
    return Error::None;
}

/// A payload buffer sized for T, with its length.
template <DsdlCodec T>
struct Payload {
    std::array<std::uint8_t, T::kMaxBytes> bytes{};
    std::size_t size = 0;
    [[nodiscard]] constexpr std::span<const std::uint8_t> view() const noexcept { return {bytes.data(), size}; }
};

/// Encodes into a Payload<T>; the payload is empty on an error.
template <DsdlCodec T>
[[nodiscard]] constexpr EncodeResult encode(const T& value, Payload<T>& out) noexcept {
    const EncodeResult res = encode(value, std::span<std::uint8_t>{out.bytes});
    out.size = res.size;
    return res;
}

}  // namespace fsmc::dronecan
