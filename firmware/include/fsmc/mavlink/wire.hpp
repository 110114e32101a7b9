// Little-endian field access for the generated MAVLink codecs (fsmc/mavlink/messages.hpp): every
// MAVLink field travels least significant byte first; floats as their IEEE 754 bit pattern.
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>
#include <type_traits>

namespace fsmc::mavlink::wire {

template <class T>
struct UnsignedOf;
template <> struct UnsignedOf<std::uint8_t> { using type = std::uint8_t; };
template <> struct UnsignedOf<std::int8_t> { using type = std::uint8_t; };
template <> struct UnsignedOf<char> { using type = std::uint8_t; };
template <> struct UnsignedOf<std::uint16_t> { using type = std::uint16_t; };
template <> struct UnsignedOf<std::int16_t> { using type = std::uint16_t; };
template <> struct UnsignedOf<std::uint32_t> { using type = std::uint32_t; };
template <> struct UnsignedOf<std::int32_t> { using type = std::uint32_t; };
template <> struct UnsignedOf<float> { using type = std::uint32_t; };
template <> struct UnsignedOf<std::uint64_t> { using type = std::uint64_t; };
template <> struct UnsignedOf<std::int64_t> { using type = std::uint64_t; };
template <> struct UnsignedOf<double> { using type = std::uint64_t; };

/// Writes `v` at `p`, sizeof(T) bytes, least significant first.
template <class T>
constexpr void put(std::uint8_t* p, T v) noexcept {
    using U = typename UnsignedOf<T>::type;
    const U u = std::bit_cast<U>(v);
    for (std::size_t i = 0; i < sizeof(T); ++i) p[i] = static_cast<std::uint8_t>(u >> (8U * i));
}

/// Reads a T from `p`, sizeof(T) bytes, least significant first.
template <class T>
[[nodiscard]] constexpr T get(const std::uint8_t* p) noexcept {
    using U = typename UnsignedOf<T>::type;
    U u = 0;
    for (std::size_t i = 0; i < sizeof(T); ++i) u = static_cast<U>(u | static_cast<U>(static_cast<U>(p[i]) << (8U * i)));
    return std::bit_cast<T>(u);
}

}  // namespace fsmc::mavlink::wire
