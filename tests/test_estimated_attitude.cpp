// node::EstimatedAttitude, the FC's attitude source with sensors imu (estimated_attitude.hpp):
// the Q16 estimate's exact way into the float AttitudeSample, and the adapter's gating.
#include "fsmc/node/estimated_attitude.hpp"

#include "fsmc/math/q16.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>

namespace {

using fsmc::Q16;
using fsmc::node::floatOfFixed;

float castOf(std::int32_t raw) { return static_cast<float>(Q16::fromRaw(raw)); }

TEST(FloatOfFixed, EqualsTheFloatConversionOnEveryRawValueOfTheAnglesAndRates) {
    // |raw| < 2^22 covers |angle| <= pi (205,887) and |rate| <= 32.767 rad/s (2,147,418): every value.
    for (std::int32_t raw = -(1 << 22); raw <= (1 << 22); ++raw) {
        const float f = floatOfFixed(Q16::fromRaw(raw));
        ASSERT_EQ(f, castOf(raw)) << raw;
        ASSERT_EQ(fsmc::fixed::fromFloatBits<Q16>(f).raw(), raw) << raw;  // back bit for bit
    }
}

TEST(FloatOfFixed, RoundsWideValuesTiesToEvenAsTheConversion) {
    // Beyond 24 significant bits the float is the nearest, ties to even.
    EXPECT_EQ(floatOfFixed(Q16::fromRaw((1 << 24) + 1)), 256.0f);          // tie: down to even
    EXPECT_EQ(floatOfFixed(Q16::fromRaw((1 << 24) + 3)), 256.0f + 4.0f / 65536.0f);  // tie: up to even
    EXPECT_EQ(floatOfFixed(Q16::fromRaw(0x7FFF'FFFF)), 32768.0f);           // rounds up a binade
    EXPECT_EQ(floatOfFixed(Q16::fromRaw(-0x7FFF'FFFF - 1)), -32768.0f);
    for (std::int32_t raw = 0x7FFF'0000; raw < 0x7FFF'FFFF - 997; raw += 997) {
        ASSERT_EQ(floatOfFixed(Q16::fromRaw(raw)), castOf(raw)) << raw;
        ASSERT_EQ(floatOfFixed(Q16::fromRaw(-raw)), castOf(-raw)) << raw;
    }
}

TEST(FloatOfFixed, FloatIsItself) {
    EXPECT_EQ(floatOfFixed(0.1234567f), 0.1234567f);
    EXPECT_EQ(floatOfFixed(Q16::fromRaw(0)), 0.0f);
    EXPECT_EQ(floatOfFixed(Q16::fromRaw(1)), 1.0f / 65536.0f);
    EXPECT_EQ(floatOfFixed(Q16::fromRaw(-205887)), -205887.0f / 65536.0f);
}

}  // namespace
