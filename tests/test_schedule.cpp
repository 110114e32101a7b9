// fsmc-send's setpoint schedule parser (fsmc/sim/schedule.hpp): good files, comments and blank
// lines, every kind of bad line with its line number, non-finite values, the pitch limit, order.
#include "fsmc/sim/schedule.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>

namespace {

using fsmc::sim::checkSetpointTarget;
using fsmc::sim::parseSchedule;
using fsmc::sim::Setpoint;

std::vector<Setpoint> parse(const std::string& text) {
    std::istringstream in(text);
    return parseSchedule(in, "sched.txt");
}

/// The message parseSchedule throws for `text` ("" when it accepts it).
std::string errorOf(const std::string& text) {
    try {
        (void)parse(text);
    } catch (const std::invalid_argument& e) {
        return e.what();
    }
    return "";
}

TEST(Schedule, GoodFile) {
    const auto s = parse("0 0 0 0\n1.5 0.3 0.7 1.2\n3 -0.1 -0.2 -3.2767\n");
    ASSERT_EQ(s.size(), 3u);
    EXPECT_EQ(s[0].t, 0.0);
    EXPECT_EQ(s[1].t, 1.5);
    EXPECT_EQ(s[1].target, Eigen::Vector3d(0.3, 0.7, 1.2));
    EXPECT_EQ(s[2].target, Eigen::Vector3d(-0.1, -0.2, -3.2767));
}

TEST(Schedule, CommentsBlankLinesAndSeparators) {
    const auto s = parse("# t phi theta psi\n\n   \t\n0 0 0 0   # start level\n"
                         "1,0.1;0.2\t0.3\r\n  # indented comment\n2e0 +1e-1 -2E-1 .3\n");
    ASSERT_EQ(s.size(), 3u);
    EXPECT_EQ(s[1].t, 1.0);
    EXPECT_EQ(s[1].target, Eigen::Vector3d(0.1, 0.2, 0.3));
    EXPECT_EQ(s[2].t, 2.0);
    EXPECT_EQ(s[2].target, Eigen::Vector3d(0.1, -0.2, 0.3));
}

TEST(Schedule, NoFinalNewline) { EXPECT_EQ(parse("0 0 0 0\n1 0 0 0").size(), 2u); }

TEST(Schedule, EqualTimesAreAllowed) { EXPECT_EQ(parse("1 0 0 0\n1 0.1 0 0\n").size(), 2u); }

TEST(Schedule, TimesMustNotDecrease) {
    EXPECT_EQ(errorOf("2 0 0 0\n3 0 0 0\n1 0 0 0\n"), "sched.txt:3: times must not decrease");
}

TEST(Schedule, NoSetpoints) {
    EXPECT_EQ(errorOf(""), "schedule 'sched.txt' has no setpoints");
    EXPECT_EQ(errorOf("# only a comment\n\n"), "schedule 'sched.txt' has no setpoints");
}

TEST(Schedule, WrongFieldCountNamesTheLine) {
    EXPECT_EQ(errorOf("0 0 0 0\n# c\n1 0 0\n"), "sched.txt:3: expected 't phi theta psi' (seconds, radians), found 3 fields");
    EXPECT_EQ(errorOf("1 0 0 0 0\n"), "sched.txt:1: expected 't phi theta psi' (seconds, radians), found 5 fields");
    EXPECT_EQ(errorOf("\n\n1\n"), "sched.txt:3: expected 't phi theta psi' (seconds, radians), found 1 field");
}

TEST(Schedule, NotANumberNamesTheField) {
    EXPECT_EQ(errorOf("x 0 0 0\n"), "sched.txt:1: time 'x' is not a number");
    EXPECT_EQ(errorOf("0 0.1.2 0 0\n"), "sched.txt:1: phi '0.1.2' is not a number");
    EXPECT_EQ(errorOf("0 0 1rad 0\n"), "sched.txt:1: theta '1rad' is not a number");
    EXPECT_EQ(errorOf("0 0 0 ++1\n"), "sched.txt:1: psi '++1' is not a number");
    EXPECT_EQ(errorOf("0 0 0 0x10\n"), "sched.txt:1: psi '0x10' is not a number");
    // Control characters and long fields are shown safely, on one line.
    const std::string e = errorOf("0 0 0 \x01\x1b[2J" + std::string(100, 'z') + "\n");
    EXPECT_EQ(e.find('\n'), std::string::npos);
    EXPECT_EQ(e.find('\x1b'), std::string::npos);
    EXPECT_LT(e.size(), 100u);
}

TEST(Schedule, NonFiniteValuesAreRefused) {
    EXPECT_EQ(errorOf("nan 0 0 0\n"), "sched.txt:1: time must be a finite number of seconds in [0, 1e7]");
    EXPECT_EQ(errorOf("inf 0 0 0\n"), "sched.txt:1: time must be a finite number of seconds in [0, 1e7]");
    EXPECT_EQ(errorOf("0 nan 0 0\n"), "sched.txt:1: target angles must be finite numbers");
    EXPECT_EQ(errorOf("0 0 -inf 0\n"), "sched.txt:1: target angles must be finite numbers");
    EXPECT_EQ(errorOf("0 0 0 infinity\n"), "sched.txt:1: target angles must be finite numbers");
    EXPECT_EQ(errorOf("0 1e400 0 0\n"), "sched.txt:1: phi '1e400' is out of range");
    // Underflow reads as zero, as strtod has it.
    EXPECT_EQ(parse("0 1e-400 0 0\n")[0].target(0), 0.0);
}

TEST(Schedule, TimeRange) {
    EXPECT_EQ(errorOf("-1 0 0 0\n"), "sched.txt:1: time must be a finite number of seconds in [0, 1e7]");
    EXPECT_EQ(errorOf("1e7 0 0 0\n1.00001e7 0 0 0\n"), "sched.txt:2: time must be a finite number of seconds in [0, 1e7]");
    EXPECT_EQ(parse("-0 0 0 0\n1e7 0 0 0\n").size(), 2u);
}

TEST(Schedule, AngleRange) {
    EXPECT_EQ(parse("0 3.2767 0 -3.2767\n").size(), 1u);
    EXPECT_EQ(errorOf("0 3.27671 0 0\n"), "sched.txt:1: target angles must lie within +-3.2767 rad (the frame's range)");
    EXPECT_EQ(errorOf("0 0 0 -3.2768\n"), "sched.txt:1: target angles must lie within +-3.2767 rad (the frame's range)");
}

TEST(Schedule, PitchAtTheLimit) {
    const double below = std::nextafter(M_PI / 2, 0.0);
    EXPECT_TRUE(checkSetpointTarget(Eigen::Vector3d(0, below, 0)).empty());
    EXPECT_TRUE(checkSetpointTarget(Eigen::Vector3d(0, -below, 0)).empty());
    EXPECT_EQ(checkSetpointTarget(Eigen::Vector3d(0, M_PI / 2, 0)), "the pitch target must lie strictly inside +-pi/2");
    EXPECT_EQ(checkSetpointTarget(Eigen::Vector3d(0, -M_PI / 2, 0)), "the pitch target must lie strictly inside +-pi/2");
    EXPECT_EQ(parse("0 0 1.5707 0\n").size(), 1u);
    EXPECT_EQ(errorOf("0 0 0 0\n1 0 1.5708 0\n"), "sched.txt:2: the pitch target must lie strictly inside +-pi/2");
    EXPECT_EQ(errorOf("0 0 -1.5708 0\n"), "sched.txt:1: the pitch target must lie strictly inside +-pi/2");
}

TEST(Schedule, CheckSetpointTarget) {
    EXPECT_TRUE(checkSetpointTarget(Eigen::Vector3d(0.3, 0.7, 1.2)).empty());
    const double nan = std::numeric_limits<double>::quiet_NaN();
    EXPECT_EQ(checkSetpointTarget(Eigen::Vector3d(nan, 0, 0)), "target angles must be finite numbers");
    EXPECT_EQ(checkSetpointTarget(Eigen::Vector3d(0, 0, 4)), "target angles must lie within +-3.2767 rad (the frame's range)");
}

TEST(Schedule, FirstBadLineWinsAndSourceIsNamed) {
    std::istringstream in("0 0 0 0\nbad\n-1 0 0 0\n");
    try {
        (void)parseSchedule(in, "dir/my schedule.txt");
        FAIL() << "accepted";
    } catch (const std::invalid_argument& e) {
        EXPECT_STREQ(e.what(), "dir/my schedule.txt:2: expected 't phi theta psi' (seconds, radians), found 1 field");
    }
}

}  // namespace
