#include <gtest/gtest.h>

#include <cmath>

#include "hes/cycle.hpp"
#include "hes/error.hpp"
#include "hes/run.hpp"

namespace {
std::string rejected_field(const std::string& csv) {
    try {
        hes::parse_cycle_csv(csv);
    } catch (const hes::InputError& e) {
        return e.field();
    }
    return "(accepted)";
}
}  // namespace

TEST(Cycle, ParsesCommentsBomPhasesAndVariableSteps) {
    const auto c = hes::parse_cycle_csv("\xEF\xBB\xBF# demo\ntime_s,speed_kmh,grade_percent,phase\n0,0,1.5,urban # start\n0.5,3.6,1.5,urban\n2,7.2,-2,rural\n");
    ASSERT_EQ(c.samples(), 3u);
    EXPECT_DOUBLE_EQ(c.speed_mps[1], 1.0);
    EXPECT_DOUBLE_EQ(c.grade[2], -0.02);
    EXPECT_EQ(c.phase_names, (std::vector<std::string>{"urban", "rural"}));
    EXPECT_EQ(c.phase[2], 1);
    EXPECT_DOUBLE_EQ(c.time_s[1], 0.5);
}

TEST(Cycle, GradeFromAltitudeOverTheTargetDistance) {
    // 36 km/h = 10 m/s for 10 s = 100 m while climbing 3 m: 3 %.
    const auto c = hes::parse_cycle_csv("time_s,speed_kmh,altitude_m\n0,36,100\n10,36,103\n20,36,103\n");
    EXPECT_TRUE(c.grade_from_altitude);
    EXPECT_NEAR(c.grade[0], 0.03, 1e-12);
    EXPECT_NEAR(c.grade[1], 0.0, 1e-12);
}

TEST(Cycle, WithoutGradeTheRoadIsFlat) {
    const auto c = hes::parse_cycle_csv("time_s,speed_kmh\n0,0\n1,2\n");
    EXPECT_EQ(c.grade, (std::vector<double>{0.0, 0.0}));
    EXPECT_EQ(c.phase[0], -1);
}

TEST(Cycle, TheEmbeddedDemonstrationCycleHasThreePhases) {
    const auto c = hes::parse_cycle_csv(hes::default_cycle_csv());
    EXPECT_EQ(c.steps(), 1800u);
    EXPECT_EQ(c.phase_names, (std::vector<std::string>{"urban", "rural", "motorway"}));
}

TEST(Cycle, ReadsUnitBracketHeadersOnlyWithTheExpectedUnits) {
    const auto c = hes::parse_cycle_csv("time [s],v [km/h],grad [%],gear [-]\n0,0,1,0\n1,3.6,1,1\n");
    EXPECT_DOUBLE_EQ(c.speed_mps[1], 1.0);
    EXPECT_DOUBLE_EQ(c.grade[0], 0.01);
    EXPECT_EQ(c.gear, (std::vector<int>{0, 1}));
    EXPECT_EQ(hes::parse_cycle_csv("Time [s],Speed [km/h],Altitude [m]\n0,36,0\n10,36,1\n").grade_from_altitude, true);
    try {
        hes::parse_cycle_csv("time [s],speed [m/s]\n0,0\n1,1\n");
        FAIL() << "accepted m/s as km/h";
    } catch (const hes::InputError& e) {
        EXPECT_EQ(e.field(), "cycle.speed_kmh");
    }
}

TEST(Cycle, RejectsMalformedFilesNamingTheColumn) {
    EXPECT_EQ(rejected_field(""), "cycle");
    EXPECT_EQ(rejected_field("time_s,speed_kmh\n0,0\n"), "cycle.time_s");  // one sample
    EXPECT_EQ(rejected_field("time,speed_kmh\n0,0\n1,1\n"), "cycle");      // unknown column
    EXPECT_EQ(rejected_field("speed_kmh,grade_percent\n0,0\n1,1\n"), "cycle.time_s");
    EXPECT_EQ(rejected_field("time_s,speed_kmh\n0,0\n0,1\n"), "cycle.time_s");
    EXPECT_EQ(rejected_field("time_s,speed_kmh\n0,0\n1,-4\n"), "cycle.speed_kmh");
    EXPECT_EQ(rejected_field("time_s,speed_kmh\n0,0\n1,abc\n"), "cycle.speed_kmh");
    EXPECT_EQ(rejected_field("time_s,speed_kmh\n0,0\n1,nan\n"), "cycle.speed_kmh");
    EXPECT_EQ(rejected_field("time_s,speed_kmh\n0,0\n1\n"), "cycle");
    EXPECT_EQ(rejected_field("time_s,speed_kmh,grade_percent\n0,0,0\n1,1,90\n"), "cycle.grade_percent");
    EXPECT_EQ(rejected_field("time_s,speed_kmh,grade_percent,altitude_m\n0,0,0,0\n1,1,0,0\n"), "cycle.altitude_m");
    EXPECT_EQ(rejected_field("time_s,speed_kmh,altitude_m\n0,36,0\n1,36,9\n"), "cycle.altitude_m");  // 90 % grade
    EXPECT_EQ(rejected_field("time_s,speed_kmh,phase\n0,0,urban\n1,1,\n"), "cycle.phase");
}
