// tools/dsdl_codegen.py's output for the hand-made types of tests/dsdl/codegen/ compiled under the
// firmware rules (no exceptions, no RTTI, every warning of FSMC_FIRMWARE_WARNINGS an error), every
// payload codec instantiated; test_dsdl_codegen links it and checks the codecs' bytes.
#include "dsdl_demo_types.hpp"

#include <cstdint>
#include <span>

namespace fsmc::dronecan {
// NOLINTBEGIN(bugprone-macro-parentheses)
#define FSMC_DEMO_CODEC(T)                                                        \
    template EncodeResult encode<T>(const T&, std::span<std::uint8_t>) noexcept;  \
    template EncodeResult encode<T>(const T&, Payload<T>&) noexcept;              \
    template Error decode<T>(std::span<const std::uint8_t>, T&) noexcept;         \
    template struct Payload<T>;
// NOLINTEND(bugprone-macro-parentheses)
FSMC_DRONECAN_PAYLOAD_TYPES(FSMC_DEMO_CODEC)
#undef FSMC_DEMO_CODEC
}  // namespace fsmc::dronecan
