// libFuzzer harness: selector byte + payload -> the DroneCAN payload decoders (fsmc/dronecan/
// types.hpp, generated from dsdl/ by tools/dsdl_codegen.py). The selector (modulo the number of
// payload types) picks the type, in the order of FSMC_DRONECAN_PAYLOAD_TYPES (dsdl/types.txt's:
// 0 NodeStatus ... 12 safety.ArmingStatus, 13 fsmc.AttitudeTarget, then any type appended); the
// rest is the payload. Any input must decode without reading out of bounds (ASan) or undefined
// behaviour (UBSan). An accepted payload must re-encode to exactly as many bytes as it
// had (decode refuses trailing bytes, and a decoded value always fits its fields), the re-encoded
// payload must decode again, and encoding is then idempotent (the bytes may differ from the input
// only in void and padding bits and in NaN payloads, which the first round normalises).
#include "fsmc/dronecan/types.hpp"

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <span>

namespace {

using namespace fsmc::dronecan;

[[noreturn]] void die(const char* type, const char* what) {
    std::fprintf(stderr, "fuzz_dronecan_dsdl: %s: %s\n", type, what);
    std::abort();
}

template <class T>
void check(const char* name, std::span<const std::uint8_t> payload) {
    static T first;  // static: the largest types are a few hundred bytes; keep the stack small
    static T second;
    if (decode(payload, first) != Error::None) {
        return;
    }
    Payload<T> a;
    if (!encode(first, a).ok()) die(name, "a decoded value does not encode");
    if (a.size != payload.size()) die(name, "re-encoded length differs from the accepted payload");
    if (decode(a.view(), second) != Error::None) die(name, "a re-encoded payload does not decode");
    Payload<T> b;
    if (!encode(second, b).ok()) die(name, "second encode failed");
    const auto va = a.view();
    const auto vb = b.view();
    if (!std::equal(va.begin(), va.end(), vb.begin(), vb.end())) {
        die(name, "encode(decode(encode(decode(x)))) != encode(decode(x))");
    }
}

// The payload types, counted.
#define FSMC_COUNT_TYPE(T) +1
constexpr std::size_t kTypes = 0 FSMC_DRONECAN_PAYLOAD_TYPES(FSMC_COUNT_TYPE);
#undef FSMC_COUNT_TYPE

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size == 0) {
        return 0;
    }
    const std::span<const std::uint8_t> payload{data + 1, size - 1};
    const std::size_t pick = data[0] % kTypes;
    std::size_t index = 0;
#define FSMC_CHECK_TYPE(T)               \
    if (pick == index++) {               \
        check<T>(#T, payload);           \
    }
    FSMC_DRONECAN_PAYLOAD_TYPES(FSMC_CHECK_TYPE)
#undef FSMC_CHECK_TYPE
    return 0;
}
