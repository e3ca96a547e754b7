// Distance-based cycles (.vdri), acceleration limits (.vacc) and VECTO's driver, on answers that
// can be derived by hand.
#include <gtest/gtest.h>

#include <cmath>

#include "hes/cycle.hpp"
#include "hes/distance_cycle.hpp"
#include "hes/error.hpp"
#include "hes/prepared.hpp"
#include "hes/simulator.hpp"
#include "hes/vehicle_document.hpp"
#include "test_support.hpp"

namespace {

std::string rejected(const std::string& vdri) {
    try {
        hes::parse_vdri_csv(vdri, "c.vdri");
    } catch (const hes::InputError& e) {
        return e.field();
    }
    return "(accepted)";
}

hes::Result run(const std::string& vdri, hes::DriverModel driver = hes::DriverModel::Auto, double payload = 0.5) {
    auto doc = hes_test::simple_vehicle(12, 2500.0);
    doc["vehicle"]["payload_fraction"] = payload;
    const hes::Vehicle v = hes::load_vehicle_document(doc);
    hes::Options o;
    o.model.driver = driver;
    const hes::Cycle c = hes::distance_cycle(hes::parse_vdri_csv(vdri, "c.vdri"));
    return hes::simulate(*hes::prepare(v, o), c, true);
}

double col(const hes::Result& r, int c, Eigen::Index k) { return r.steps(k, c); }

}  // namespace

TEST(DistanceCycle, ParsesVectoHeadersMergesRowsAndDuplicatesStops) {
    // Rows 2 and 3 change nothing (same v, same grade): merged. Row 4 changes the grade.
    const auto d = hes::parse_vdri_csv("<s>,<v>,<grad>,<stop>\n0,0,2,5\n10,50,2,0\n100,50,2,0\n200,50,-1,0\n300,0,0,2\n", "c.vdri");
    ASSERT_EQ(d.rows(), 4u);
    EXPECT_DOUBLE_EQ(d.distance_m[2], 200);
    // The stop row drives off towards the next row's target; it must be approached at 0.
    EXPECT_DOUBLE_EQ(d.speed_mps[0], 50 / 3.6);
    EXPECT_DOUBLE_EQ(d.approach_mps[0], 0);
    EXPECT_DOUBLE_EQ(d.stop_s[0], 5);
    // Altitude from the left row's gradient: 200 m at 2 %, then 100 m at -1 %.
    EXPECT_NEAR(d.altitude_m[2], 4.0, 1e-12);
    EXPECT_NEAR(d.altitude_m[3], 3.0, 1e-12);
    std::size_t hint = 0;
    EXPECT_NEAR(d.altitude_at(150, hint), 3.0, 1e-12);
    EXPECT_DOUBLE_EQ(d.length_m(), 300);
}

TEST(DistanceCycle, UnitsInBracketsAndAltitudeColumn) {
    const auto d = hes::parse_vdri_csv("s [m],v [km/h],alt [m],stop [s]\n0,0,10,1\n100,36,12,0\n200,0,12,2\n", "c.vdri");
    ASSERT_EQ(d.rows(), 3u);
    EXPECT_NEAR(d.altitude_m[1], 2.0, 1e-12);
}

TEST(DistanceCycle, BadInputNamesFileAndColumn) {
    EXPECT_EQ(rejected("<s>,<v>,<grad>,<stop>,<foo>\n0,0,0,1,0\n10,10,0,0,0\n"), "c.vdri.foo");
    EXPECT_EQ(rejected("<s>,<v>,<grad>\n0,0,0\n10,10,0\n"), "c.vdri.stop");
    EXPECT_EQ(rejected("<s>,<v>,<grad>,<stop>\n0,10,0,1\n10,10,0,0\n"), "c.vdri.stop");  // a stop needs v = 0
    EXPECT_EQ(rejected("<s>,<v>,<grad>,<stop>\n0,0,0,1\n0,10,0,0\n"), "c.vdri.s");       // s must increase
    EXPECT_EQ(rejected("<s>,<v>,<grad>,<stop>\n0,0,0,1\n10,x,0,0\n"), "c.vdri.v");
    EXPECT_EQ(rejected("<s>,<v>,<grad>,<stop>\n0,0,0,1\n10,10,50,0\n"), "c.vdri.grad");
    EXPECT_EQ(rejected("<t>,<v>\n0,0\n1,1\n"), "c.vdri.t");
    EXPECT_EQ(rejected("<s>,<v>,<stop>,<vair_res>\n0,0,1,0\n10,10,0,0\n"), "c.vdri.vair_res");
    EXPECT_EQ(rejected("<s>,<v>,<stop>,<Padd>\n0,0,1,3\n10,10,0,0\n"), "c.vdri.Padd");
    EXPECT_EQ(rejected("<s>,<v>,<stop>,<Aux_ALT>,<n>\n0,0,1,3,0\n10,10,0,0,0\n"), "(accepted)");
}

TEST(AccelerationLimits, DeclarationTruckAndExactBrakingDistance) {
    const auto& a = hes::declaration_truck_acceleration();
    EXPECT_DOUBLE_EQ(a.acc(0), 1.0);
    EXPECT_NEAR(a.acc(60 / 3.6), 0.5, 1e-12);
    EXPECT_NEAR(a.acc(100 / 3.6), 0.5, 1e-12);
    EXPECT_NEAR(a.dec(30 / 3.6), -1.0, 1e-12);
    // Constant -1 m/s2 below 50 km/h: v^2 / 2.
    EXPECT_NEAR(a.braking_distance(10, 0), 50.0, 1e-9);
    // Constant -0.5 above 60 km/h: (20^2 - (60/3.6)^2) / 1.
    EXPECT_NEAR(a.braking_distance(20, 60 / 3.6), 400 - 277.777777777778, 1e-9);
    // Across the 50-60 km/h segment (dec linear in v): against a fine numerical integral.
    double s = 0;
    const double v0 = 45 / 3.6, v1 = 65 / 3.6;
    const int n = 200000;
    for (int i = 0; i < n; ++i) {
        const double v = v0 + (v1 - v0) * (i + 0.5) / n;
        s += v / -a.dec(v) * (v1 - v0) / n;
    }
    EXPECT_NEAR(a.braking_distance(v1, v0), s, 1e-6);
    EXPECT_NEAR(a.acceleration_distance(0, 5), 12.5, 1e-9);  // 1 m/s2 below 25 km/h

    const auto vacc = hes::parse_vacc_csv("v [km/h],acc [m/s\xB2],dec [m/s\xB2]\n0,1,-1\n100,0.5,-0.5\n", "x.vacc");
    EXPECT_NEAR(vacc.acc(50 / 3.6), 0.75, 1e-12);
    try {
        hes::parse_vacc_csv("v,acc,dec\n0,1,1\n100,1,-1\n", "x.vacc");
        ADD_FAILURE();
    } catch (const hes::InputError& e) {
        EXPECT_EQ(e.field(), "x.vacc.dec");
    }
}

// 10 s stop, 1 km at 36 km/h on the flat, 2 s stop at the end.
const char* kFlat = "<s>,<v>,<grad>,<stop>\n0,0,0,10\n1000,0,0,2\n";
const char* kFlatDrive = "<s>,<v>,<grad>,<stop>\n0,0,0,10\n1,36,0,0\n1000,0,0,2\n";

TEST(VectoDriver, StopsLastTheirDurationAtIdleAndTheDistanceIsTheCycles) {
    const hes::Result r = run(kFlatDrive);
    EXPECT_EQ(r.options.model.driver, hes::DriverModel::Vecto);
    EXPECT_NEAR(r.total.distance_km, 1.0, 1e-12);
    // Standing steps: the 10 s stop as 0.5 + 9 + 0.5 s, the final 2 s as 0.5 + 1 + 0.5 s.
    double standing = 0, standing_fuel_g = 0;
    int halts = 0;
    for (Eigen::Index k = 0; k < r.steps.rows(); ++k) {
        if (col(r, hes::kSpeed, k) == 0 && (k == 0 || col(r, hes::kSpeed, k - 1) == 0)) {
            standing += col(r, hes::kStepDuration, k);
            standing_fuel_g += col(r, hes::kFuelMapRate, k) * col(r, hes::kStepDuration, k);
            ++halts;
        }
    }
    EXPECT_EQ(halts, 6);
    EXPECT_NEAR(standing, 12.0, 1e-12);
    // Idle with the 2 kW aux: T = 2000 / (600 rpm in rad/s); the map's fuel at (600, T).
    const double t_aux = 2000.0 / (600 * M_PI / 30);
    EXPECT_NEAR(standing_fuel_g, 12.0 * hes_test::map_fuel_g_per_h(600, t_aux) / 3600, 1e-9);
    EXPECT_DOUBLE_EQ(col(r, hes::kStepDuration, 0), 0.5);
    EXPECT_DOUBLE_EQ(col(r, hes::kStepDuration, 1), 9.0);
    // Drive-off: a 1 m first step at acc(0) = 1 m/s2: v = sqrt(2) m/s after sqrt(2) s.
    EXPECT_NEAR(col(r, hes::kSpeed, 3) / 3.6, std::sqrt(2.0), 1e-9);
    EXPECT_NEAR(col(r, hes::kStepDuration, 3), std::sqrt(2.0), 1e-9);
    EXPECT_NEAR(col(r, hes::kDistance, 3), 1.0, 1e-12);
}

TEST(VectoDriver, AccelerationNeverExceedsTheLimitsAndTheLedgerCloses) {
    for (const char* cycle : {kFlatDrive, "<s>,<v>,<grad>,<stop>\n0,0,0,2\n500,80,0,0\n3000,30,0,0\n3500,80,-3,0\n6000,0,2,3\n"}) {
        const hes::Result r = run(cycle);
        const auto& lim = hes::declaration_truck_acceleration();
        double v0 = 0;
        for (Eigen::Index k = 0; k < r.steps.rows(); ++k) {
            const double v1 = col(r, hes::kSpeed, k) / 3.6, dt = col(r, hes::kStepDuration, k);
            const double a = (v1 - v0) / dt;
            EXPECT_LE(a, lim.acc(v0) + 1e-9) << "step " << k;
            // Braking: the look-ahead decelerates at most as the limits say (coasting at most 0.5).
            EXPECT_GE(a, std::min(lim.dec(v0), lim.dec(v1)) - 1e-6) << "step " << k;
            v0 = v1;
        }
        EXPECT_NEAR(r.total.ledger_residual_kwh(), 0.0, 1e-9 * std::max(1.0, std::abs(r.total.engine_kwh)));
        EXPECT_NEAR(r.total.distance_km * 1000, hes::parse_vdri_csv(cycle, "c").length_m(), 1e-9);
        EXPECT_EQ(col(r, hes::kSpeed, r.steps.rows() - 1), 0.0);
    }
}

TEST(VectoDriver, ReachesALowerTargetAtItsDistanceNotLaterAndNotMuchEarlier) {
    // 72 km/h, then 36 km/h from 2000 m. Look-ahead coasting starts at 2000 - (20^2 - 10^2)/(2 * 0.5)
    // = 1700 m at the latest speed; the vehicle must be at (or below) 36 km/h when it reaches 2000 m.
    const hes::Result r = run("<s>,<v>,<grad>,<stop>\n0,0,0,2\n1,72,0,0\n2000,36,0,0\n3000,0,0,2\n");
    bool at_row = false;
    for (Eigen::Index k = 0; k < r.steps.rows(); ++k) {
        const double s = col(r, hes::kDistance, k), v = col(r, hes::kSpeed, k);
        if (std::abs(s - 2000) < 1e-6) {
            at_row = true;
            EXPECT_LE(v, 36 + 1e-6);
            EXPECT_GE(v, 36 - 0.5);  // not much slower: the driver aims at the target, not below
        }
        if (s > 1000 && s < 1650) EXPECT_GT(v, 71.5) << "slowed down too early at " << s << " m";
        if (s > 2000 && s < 3000 - 200) EXPECT_GE(v, 35.5) << "s " << s;
    }
    EXPECT_TRUE(at_row) << "no step ends on the row where the target drops";
}

TEST(VectoDriver, OverspeedDownhillCoastsUpToTargetPlus5) {
    // A long 4 % descent at 80 km/h: the vehicle coasts above the target but never beyond +5 km/h.
    const hes::Result r = run("<s>,<v>,<grad>,<stop>\n0,0,0,2\n1,80,0,0\n1500,80,-4,0\n5000,80,0,0\n6000,0,0,2\n", hes::DriverModel::Auto, 1.0);
    double v_max = 0;
    for (Eigen::Index k = 0; k < r.steps.rows(); ++k) v_max = std::max(v_max, col(r, hes::kSpeed, k));
    EXPECT_GT(v_max, 80.5);
    EXPECT_LE(v_max, 85 + 1e-6);
}

TEST(VectoDriver, TraceDriverFollowsTheCyclesTimeTrace) {
    const auto d = hes::parse_vdri_csv(kFlatDrive, "c.vdri");
    const hes::Cycle t = hes::time_trace(d, hes::declaration_truck_acceleration());
    // The trace covers the cycle's distance and both stops.
    double s = 0, standing = 0;
    for (std::size_t i = 0; i + 1 < t.samples(); ++i) {
        const double dt = t.time_s[i + 1] - t.time_s[i];
        s += 0.5 * (t.speed_mps[i] + t.speed_mps[i + 1]) * dt;
        if (t.speed_mps[i] == 0 && t.speed_mps[i + 1] == 0) standing += dt;
        EXPECT_LE((t.speed_mps[i + 1] - t.speed_mps[i]) / dt, 1.0 + 1e-9);
    }
    EXPECT_NEAR(s, 1000.0, 1e-9);
    EXPECT_NEAR(standing, 12.0, 1e-12);
    const hes::Result r = run(kFlatDrive, hes::DriverModel::Trace);
    EXPECT_EQ(r.options.model.driver, hes::DriverModel::Trace);
    EXPECT_NEAR(r.total.distance_km, 1.0, 1e-9);
    EXPECT_EQ(r.total.reduced_speed_steps, 0);
}

TEST(VectoDriver, RefusedOnATimeCycle) {
    const auto v = hes::load_vehicle_document(hes_test::simple_vehicle());
    hes::Options o;
    o.model.driver = hes::DriverModel::Vecto;
    try {
        hes::simulate(*hes::prepare(v, o), hes_test::constant_cycle(10, 20), false);
        ADD_FAILURE();
    } catch (const hes::InputError& e) {
        EXPECT_EQ(e.field(), "model.driver");
    }
}

#include "../../cpp/src/control/vecto_driver.hpp"

TEST(VectoDriver, RollsWithTheClutchOpenUnderTheRoadLoadsAlone) {
    // What a VECTO shift strategy uses in a traction interruption: the end speed over the step's
    // distance at which the open driveline needs neither brake nor traction. With an efficiency
    // axle and no retarder nothing turns against the wheels but the road loads, so
    // (m + I_w / r^2) a = -(m g f_r + 1/2 rho CdA v_mean^2).
    const hes::Vehicle v = hes::load_vehicle_document(hes_test::simple_vehicle());
    const auto p = hes::prepare(v, {});
    hes::RunState state;
    hes::Powertrain pt(*p, state);
    const auto d = hes::parse_vdri_csv("<s>,<v>,<grad>,<stop>\n0,0,0,1\n1,72,0,0\n5000,0,0,1\n", "c.vdri");
    hes::VectoDriver driver(d, hes::declaration_truck_acceleration());
    const hes::DriverStep st = driver.plan(1000, 20.0);  // cruising at 72 km/h: a 10 m step
    ASSERT_NEAR(driver.step_distance(), 10.0, 1e-12);
    const hes::Slope flat(0.0);
    const hes::StepInput in{0, 0, 20.0, 0.5, &flat};
    double v1 = 0;
    const hes::OperatingPoint op = driver.roll(pt, in, st.v_max, v1);
    EXPECT_EQ(op.gear, 0);
    EXPECT_NEAR(op.p[hes::kBrake], 0.0, 0.5);  // within VECTO's search tolerance, 0.5 W
    EXPECT_NEAR(op.p[hes::kTractionShortfall], 0.0, 0.5);
    const double m = 12000, m_eff = m + 40.0 / 0.25, vm = 0.5 * (20 + v1);
    const double a = (v1 * v1 - 400) / (2 * 10.0);
    EXPECT_NEAR(a * m_eff, -(m * hes::kGravity * 0.007 + 0.5 * hes::kAirDensity * 6.0 * vm * vm), 1.0);
    // Downhill at 8 % it would speed up: held at v_max by the brakes.
    const hes::Slope down(-0.08);
    const hes::StepInput in2{0, 0, 20.0, 0.5, &down};
    const hes::OperatingPoint op2 = driver.roll(pt, in2, 20.0, v1);
    EXPECT_DOUBLE_EQ(v1, 20.0);
    EXPECT_GT(op2.p[hes::kBrake], 0.0);
}
