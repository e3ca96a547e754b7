// VECTO's shift strategy (shift_strategy=vecto): polygon corners by hand (notes 5.2), the upshift
// at the step the operating point crosses the up line, the traction interruption with the idle
// controller's engine speed course, the minimum engaged time, the emergency upshift; and the
// full-load fallback of both strategies on a long climb.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "hes/distance_cycle.hpp"
#include "hes/prepared.hpp"
#include "hes/run.hpp"
#include "hes/simulator.hpp"
#include "hes/units.hpp"
#include "test_support.hpp"

namespace {

using hes_test::json;
constexpr double kRpm = hes::kRpmToRadps;

hes::Curve1D curve_rpm(const std::vector<double>& n_rpm, const std::vector<double>& t) {
    std::vector<double> w;
    for (double n : n_rpm) w.push_back(n * kRpm);
    return hes::Curve1D(w, t, "test");
}

hes::Options vecto_shift_options(const std::string& strategy = "vecto") {
    hes::Options o;
    // The paper's model with VECTO's step scheme (its idle controller runs the interruption).
    hes::set_model(o, "paper", {{"step", "vecto_end_of_step"}, {"shift_strategy", strategy}});
    return o;
}

// A polygon that depends on speed only: down at `down_rpm`, up at `up_rpm` for every torque.
json speed_only_polygon(double down_rpm, double up_rpm) {
    return {{"engine_torque_nm", {-2000.0, 4000.0}}, {"downshift_rpm", {down_rpm, down_rpm}}, {"upshift_rpm", {up_rpm, up_rpm}}};
}

// Gearbox input speed (rpm) of the simple vehicle in gear g (ratios 6.0 3.6 2.2 1.5 1.0 0.8,
// axle 4, radius 0.5 m) at v km/h.
double input_rpm(double v_kmh, double gear_ratio) { return v_kmh / 3.6 / 0.5 * 4.0 * gear_ratio / kRpm; }

hes::Cycle ramp(double from_kmh, double to_kmh, double kmh_per_s) {
    hes::CycleColumns c;
    const int n = static_cast<int>(std::round((to_kmh - from_kmh) / kmh_per_s));
    for (int t = 0; t <= n; ++t) c.time_s.push_back(t), c.speed_kmh.push_back(from_kmh + kmh_per_s * t);
    return hes::build_cycle(c);
}

}  // namespace

// Notes 5.2 by hand on a curve (rpm, Nm): 600/1000, 1000/2000, 1600/2000, 2200/1000, idle 600.
// P = n T: P_max = 1600 * 2000 = 3.2e6 (the falling segment T = 14000/3 - 5n/3 peaks at 1400,
// outside it). n_lo on the first segment, T = 2.5 n - 500: 2.5 n^2 - 500 n = 0.55 P_max.
// n_95h on the last: (5/3) n^2 - (14000/3) n + 0.95 P_max = 0, the higher root. n_pref: the
// integral from 600 reaches 0.51 A (A from idle to n_95h) on the flat segment.
TEST(VectoShift, PolygonCornersByHand) {
    const hes::Curve1D fl = curve_rpm({600, 1000, 1600, 2200}, {1000, 2000, 2000, 1000});
    const hes::PolygonCorners c = hes::polygon_corners(fl, 600 * kRpm);
    const double p_max = 3.2e6;
    const double n_lo = (500 + std::sqrt(500.0 * 500 + 4 * 2.5 * 0.55 * p_max)) / 5;
    const double a = 5.0 / 3, b = -14000.0 / 3, cc = 0.95 * p_max;
    const double n_95h = (-b + std::sqrt(b * b - 4 * a * cc)) / (2 * a);
    const double t_95h = 14000.0 / 3 - 5.0 / 3 * n_95h;
    const double area = 1500.0 * 400 + 2000.0 * 600 + 0.5 * (2000 + t_95h) * (n_95h - 1600);
    const double n_pref = 1000 + (0.51 * area - 1500.0 * 400) / 2000;
    EXPECT_NEAR(c.t_max, 2000, 1e-9);
    EXPECT_NEAR(c.p_max, p_max * kRpm, 1e-6);
    EXPECT_NEAR(c.n_lo / kRpm, n_lo, 1e-6);
    EXPECT_NEAR(c.n_95h / kRpm, n_95h, 1e-6);
    EXPECT_NEAR(c.n_pref / kRpm, n_pref, 1e-6);

    const hes::ShiftPolygon p = hes::computed_polygon(fl, 600 * kRpm);
    ASSERT_EQ(p.down.speed.size(), 3u);
    EXPECT_NEAR(p.down.torque_nm[1], 2000 * 600 / (n_pref + n_lo - 600), 1e-6);
    EXPECT_NEAR(p.down.speed[2] / kRpm, 0.5 * (n_pref + n_lo), 1e-6);
    EXPECT_NEAR(p.up.torque_nm[1], 2000 * (n_pref - 600) / (n_95h - 600), 1e-6);
    EXPECT_NEAR(p.up.speed[0] / kRpm, n_pref, 1e-6);
    EXPECT_NEAR(p.up.speed[2] / kRpm, n_95h, 1e-6);
    // Left of the down line at full torque, right of the up line halfway up its sloped part.
    EXPECT_TRUE(p.below_down(0.5 * (n_pref + n_lo) * kRpm - 1e-6, 2000));
    EXPECT_FALSE(p.below_down(0.5 * (n_pref + n_lo) * kRpm + 1e-6, 2000));
    const double t_mid = 0.5 * (p.up.torque_nm[1] + 2000), n_mid = 0.5 * (n_pref + n_95h);
    EXPECT_TRUE(p.above_up(n_mid * kRpm + 1e-6, t_mid));
    EXPECT_FALSE(p.above_up(n_mid * kRpm - 1e-6, t_mid));
    EXPECT_TRUE(p.below_down(590 * kRpm, -100));  // below idle
}

// The 40 t engine of VECTO's examples (its .vfld points): the corners the notes list (table 5.2).
TEST(VectoShift, PolygonCornersOfTheFortyTonneEngine) {
    const hes::Curve1D fl = curve_rpm({560, 600, 799.9999999, 1000, 1200, 1400, 1599.999999, 1800, 2000.000001, 2100},
                                      {1180, 1282, 1791, 2300, 2300, 2300, 2079, 1857, 1352, 1100});
    const hes::PolygonCorners c = hes::polygon_corners(fl, 560 * kRpm);
    EXPECT_NEAR(c.n_lo / kRpm, 900.0, 0.5);
    EXPECT_NEAR(c.n_pref / kRpm, 1248.0, 0.5);
    EXPECT_NEAR(c.n_95h / kRpm, 1857.5, 0.5);
    EXPECT_NEAR(c.p_max * 1e-3, 350.5, 0.1);
}

// A manual box with a speed-only polygon (down 700 rpm, up 1500 rpm), early upshift off: starting
// at 20 km/h in gear 3 (933 rpm; gear 4 would turn 636 rpm, below its down line) on a ramp of
// 0.5 km/h per second, the upshift starts at the first step whose end speed turns gear 3 above
// 1500 rpm; then 2 s without traction (two 1 s steps in neutral) and gear 4.
TEST(VectoShift, UpshiftAtTheUpLineThenTwoSecondsOfInterruptionWithTheIdleController) {
    json j = hes_test::simple_vehicle(6);
    j["gearbox"]["type"] = "mt";
    for (auto& g : j["gearbox"]["gears"]) g["shift_polygon"] = speed_only_polygon(700, 1500);
    const hes::Vehicle v = hes::load_vehicle_json(j.dump());
    EXPECT_DOUBLE_EQ(v.gearbox.traction_interruption_s, 2.0);
    EXPECT_FALSE(v.gearbox.early_upshift);
    const hes::Options o = vecto_shift_options();
    const hes::Result r = hes::simulate(*hes::prepare(v, o), ramp(20, 40, 0.5), true);
    const auto& s = r.steps;
    ASSERT_EQ(s(0, hes::kGear), 3);
    int k_up = 0;  // the first step whose end speed is above 1500 rpm in gear 3
    while (input_rpm(20 + 0.5 * (k_up + 1), 2.2) <= 1500) ++k_up;
    for (int k = 0; k < k_up; ++k) ASSERT_EQ(s(k, hes::kGear), 3) << "step " << k;
    EXPECT_EQ(s(k_up, hes::kGear), 0);
    EXPECT_EQ(s(k_up + 1, hes::kGear), 0);
    EXPECT_EQ(s(k_up + 2, hes::kGear), 4);
    EXPECT_EQ(r.total.gear_shifts, 1);
    const double aux = 2000.0, inertia = r.engine_inertia_kgm2;
    double w_prev = s(k_up - 1, hes::kEngineSpeed) * kRpm;
    const double p0 = s(k_up - 1, hes::kEnginePower) * 1e3;
    for (int i = 0; i < 2; ++i) {
        const int k = k_up + i;
        // No traction: nothing passes the clutch; the engine carries its auxiliaries and inertia.
        EXPECT_EQ(s(k, hes::kClutchState), hes::kClutchOpen);
        EXPECT_EQ(s(k, hes::kPowerFirst + hes::kClutchLoss), 0.0);
        EXPECT_EQ(s(k, hes::kPowerFirst + hes::kGearboxLoss), 0.0);
        EXPECT_NEAR(s(k, hes::kEnginePower), (aux + 0) * 1e-3 + s(k, hes::kPowerFirst + hes::kEngineInertia), 1e-9);
        EXPECT_LE(s(k, hes::kPowerFirst + hes::kBrake), 1e-6);
        EXPECT_LT(s(k, hes::kAcceleration_), 0.0);  // it rolls: the road loads decelerate it
        // The idle controller (notes 4.7) by hand: target (P0 - P_drag) max(1 - 0.75 t, 0) + P_drag;
        // above the aux power the speed holds, else it runs down along the drag curve (-100 Nm).
        const double t = i + 1.0, p_drag = -100.0 * w_prev;
        const double target = (p0 - p_drag) * std::max(1 - 0.75 * t, 0.0) + p_drag;
        double w = w_prev;
        if (target - aux <= 0) {
            w = std::max(600 * kRpm, w_prev + (target - aux) / w_prev / inertia * 1.0);
            const double w_drag_sq = w_prev * w_prev + 2 * 1.0 * (p_drag - aux) / inertia;
            if (w * w < w_drag_sq) w = std::sqrt(w_drag_sq);
        }
        EXPECT_NEAR(s(k, hes::kEngineSpeed) * kRpm, w, 1e-9) << "interruption step " << i;
        w_prev = w;
    }
    // The second second runs the engine down (t = 2 s: the target is the drag power).
    EXPECT_LT(s(k_up + 1, hes::kEngineSpeed), s(k_up, hes::kEngineSpeed));
    EXPECT_NEAR(r.total.ledger_residual_kwh(), 0.0, 1e-9);
}

// Emergency upshift (no time limit): with the up line far out of reach, gear 3 is left at the
// first step whose end speed would turn it at 1.2 n_rated - 0.2 n_idle or more. Full load
// 1500 Nm to 2000 rpm, falling to 0 at 3000 rpm: n_rated = 2000, the limit 2280 rpm.
TEST(VectoShift, EmergencyUpshiftAboveTheSpeedLimit) {
    json j = hes_test::simple_vehicle(6);
    auto& fl = j["engine"]["full_load_curve"];
    fl["speed_rpm"] = {500.0, 2000.0, 3000.0};
    fl["full_load_torque_nm"] = {1500.0, 1500.0, 0.0};
    fl["drag_torque_nm"] = {-100.0, -100.0, -100.0};
    auto& fm = j["engine"]["fuel_map"];  // the map extended to the curve's last speed
    for (double n : {2750.0, 3000.0})
        for (double t : {-100.0, 0.0, 1600.0}) {
            fm["speed_rpm"].push_back(n);
            fm["torque_nm"].push_back(t);
            fm["fuel_g_per_h"].push_back(t < 0 ? 0.0 : hes_test::map_fuel_g_per_h(n, t));
        }
    j["gearbox"]["early_upshift"] = false;
    for (auto& g : j["gearbox"]["gears"]) g["shift_polygon"] = speed_only_polygon(700, 4000);
    const hes::Vehicle v = hes::load_vehicle_json(j.dump());
    EXPECT_NEAR(v.engine.rated_speed / kRpm, 2000, 1e-6);
    const hes::Result r = hes::simulate(*hes::prepare(v, vecto_shift_options()), ramp(20, 60, 0.5), true);
    const auto& s = r.steps;
    ASSERT_EQ(s(0, hes::kGear), 3);
    int k_up = 0;
    while (input_rpm(20 + 0.5 * (k_up + 1), 2.2) < 2280) ++k_up;
    for (int k = 0; k < k_up; ++k) ASSERT_EQ(s(k, hes::kGear), 3) << "step " << k;
    EXPECT_EQ(s(k_up, hes::kGear), 0);  // 1 s interruption (AMT)
    EXPECT_EQ(s(k_up + 1, hes::kGear), 4);
    for (Eigen::Index k = 0; k < s.rows(); ++k) EXPECT_LT(s(k, hes::kEngineSpeed), 2280.0) << k;
}

// Minimum engaged time: between engaging a gear and the next shift at least TI + 2 s, on a
// smooth cycle (20..80 km/h, hills) that needs no emergency shift.
TEST(VectoShift, MinimumEngagedTimeIsInterruptionPlusTwoSeconds) {
    for (const char* type : {"amt", "mt"}) {
        json j = hes_test::simple_vehicle(12);
        j["gearbox"]["type"] = type;
        const hes::Vehicle v = hes::load_vehicle_json(j.dump());
        hes::CycleColumns c;
        for (int t = 0; t <= 900; ++t) {
            c.time_s.push_back(t);
            c.speed_kmh.push_back(50 + 30 * std::sin(2 * M_PI * t / 120.0));
            c.grade_percent.push_back(3 * std::sin(2 * M_PI * t / 300.0));
        }
        const hes::Result r = hes::simulate(*hes::prepare(v, vecto_shift_options()), hes::build_cycle(c), true);
        const auto& s = r.steps;
        const double ti = v.gearbox.traction_interruption_s;
        double engaged_at = 0;
        int shifts = 0;
        for (Eigen::Index k = 1; k < s.rows(); ++k) {
            const int a = static_cast<int>(s(k - 1, hes::kGear)), b = static_cast<int>(s(k, hes::kGear));
            const double t0 = s(k, hes::kTime) - s(k, hes::kStepDuration);
            if (a == 0 && b != 0) engaged_at = t0;
            if (a != 0 && b == 0) {
                ++shifts;
                EXPECT_GE(t0 - engaged_at, ti + 2.0 - 1e-9) << type << " shift at " << t0;
            }
            if (a != 0 && b != 0) EXPECT_EQ(a, b) << type << ": a shift without interruption at " << t0;
        }
        EXPECT_GE(shifts, 8) << type;
        EXPECT_EQ(shifts, r.total.gear_shifts) << type;
        EXPECT_NEAR(r.total.ledger_residual_kwh(), 0.0, 1e-9) << type;
    }
}

// The full-load fallback: a long 5 % climb wished at 80 km/h with an engine that cannot carry it
// (flat 500 Nm to 2500 rpm). Both strategies, a 6- and a 12-speed box: the vehicle settles in one
// gear (no shift in the last 300 s), never stalls, and holds a steady speed; the HES rules' fallback
// (the carrying gear, then the speed in it) reaches the best steady speed any gear allows, computed
// here from the road load and the engine's power (within 3 %); VECTO's strategy rides full load in
// the gear its polygons give (at least 70 % of it).
TEST(FullLoadFallback, LongClimbSettlesInOneGearWithoutHuntingOrStall) {
    for (int gears : {6, 12}) {
        for (const char* strategy : {"hes", "vecto"}) {
            const hes::Vehicle v = hes::load_vehicle_json(hes_test::simple_vehicle(gears, 500.0).dump());
            const hes::Options o = vecto_shift_options(strategy);
            const hes::Result r = hes::simulate(*hes::prepare(v, o), hes_test::constant_cycle(900, 80.0, 5.0), true);
            const auto& s = r.steps;
            const Eigen::Index n = s.rows();
            const int last_gear = static_cast<int>(s(n - 1, hes::kGear));
            double v_min = 1e9, v_max = 0;
            for (Eigen::Index k = n - 300; k < n; ++k) {
                EXPECT_EQ(s(k, hes::kGear), last_gear) << gears << " gears, " << strategy << ", step " << k;
                v_min = std::min(v_min, s(k, hes::kSpeed)), v_max = std::max(v_max, s(k, hes::kSpeed));
            }
            for (Eigen::Index k = 0; k < n; ++k) ASSERT_GT(s(k, hes::kSpeed), 5.0) << gears << " " << strategy << " stalled at " << k;
            EXPECT_LT(v_max - v_min, 0.5) << gears << " " << strategy;
            EXPECT_LE(r.total.gear_shifts, gears) << gears << " " << strategy;  // down the box once at most
            // The best steady speed: max over gears and speeds of v where the engine's full-load
            // power through the driveline carries the road load (m g (sin + f cos) + air) and aux.
            const double m = v.mass_kg, theta = std::atan(0.05);
            double best = 0;
            for (std::size_t g = 0; g < v.gearbox.gears.size(); ++g) {
                const double ratio = v.gearbox.gears[g].ratio(), eta = (ratio == 1.0 ? 0.99 : 0.97) * 0.96;
                for (double vv = 1.0; vv < 30; vv += 0.001) {
                    const double w = vv / 0.5 * 4.0 * ratio;
                    if (w < 600 * kRpm || w > 2500 * kRpm) continue;
                    const double road = m * 9.81 * (std::sin(theta) + 0.007 * std::cos(theta)) + 0.5 * 1.188 * 6.0 * vv * vv;
                    if ((500.0 * w - 2000.0) * eta >= road * vv) best = std::max(best, vv);
                }
            }
            const double settled = s(n - 1, hes::kSpeed) / 3.6;
            if (std::string(strategy) == "hes") EXPECT_GT(settled, 0.97 * best) << gears << " gears";
            else EXPECT_GT(settled, 0.7 * best) << gears << " gears";
            EXPECT_LE(settled, best * 1.001) << gears << " " << strategy;
            EXPECT_NEAR(r.total.ledger_residual_kwh(), 0.0, 1e-9);
        }
    }
}

namespace {

// The hand-check truck with an engine whose full load falls to 0 at its maximum speed, as real
// engines' do (800 Nm flat 1000-1800 rpm, 0 at 2500 rpm; most power at 1800 rpm), and a manual
// box (traction interruption 2 s with VECTO's strategy; the HES rules shift at once).
json falling_full_load_manual_truck(int gears = 6) {
    json j = hes_test::simple_vehicle(gears);
    const std::vector<double> n{500, 1000, 1200, 1800, 2000, 2200, 2400, 2500}, t{500, 800, 800, 800, 700, 550, 250, 0};
    json fl;
    for (std::size_t i = 0; i < n.size(); ++i) {
        fl["speed_rpm"].push_back(n[i]);
        fl["full_load_torque_nm"].push_back(t[i]);
        fl["drag_torque_nm"].push_back(-60 - 0.02 * (n[i] - 500));
    }
    j["engine"]["full_load_curve"] = fl;
    j["gearbox"]["type"] = "mt";
    return j;
}

// The best full-load acceleration of that truck at v (m/s) on a grade, by hand: over the gears
// whose engine speed lies between idle and maximum, the full-load power less aux through the gear
// and axle efficiencies, less the road load (grade, rolling, air), over the mass with the wheels'
// and the engine's inertia reflected to the wheel.
const std::vector<double> kRatios6{6.0, 3.6, 2.2, 1.5, 1.0, 0.8};
const std::vector<double> kRatios12{14.9, 11.6, 9.0, 7.0, 5.6, 4.4, 3.4, 2.65, 2.05, 1.6, 1.28, 1.0};

double best_acceleration(double v, double grade, const std::vector<double>& ratios = kRatios6) {
    const double m = 12000, r = 0.5, rpm = kRpm, theta = std::atan(grade);
    const std::vector<double> n{500, 1000, 1200, 1800, 2000, 2200, 2400, 2500}, t{500, 800, 800, 800, 700, 550, 250, 0};
    auto full_load = [&](double w_rpm) {
        for (std::size_t i = 0; i + 1 < n.size(); ++i)
            if (w_rpm <= n[i + 1]) return t[i] + (t[i + 1] - t[i]) * (w_rpm - n[i]) / (n[i + 1] - n[i]);
        return 0.0;
    };
    const double road = m * 9.81 * (std::sin(theta) + 0.007 * std::cos(theta)) + 0.5 * 1.188 * 6.0 * v * v;
    double best = -1e9;
    for (double i : ratios) {
        const double w = v / r * 4.0 * i;
        if (w < 600 * rpm || w > 2500 * rpm) continue;
        const double eta = (i == 1.0 ? 0.99 : 0.97) * 0.96;
        const double p = (full_load(w / rpm) * w - 2000.0) * eta;
        best = std::max(best, (p / v - road) / (m + 40.0 / (r * r) + 3.0 * std::pow(i * 4.0 / r, 2)));
    }
    return best;
}

// The least time from v_a to v_b (km/h) at the best full-load acceleration (trapezoids in v).
double least_time_s(double v_a_kmh, double v_b_kmh, double grade) {
    const int steps = 2000;
    const double a = v_a_kmh / 3.6, b = v_b_kmh / 3.6, h = (b - a) / steps;
    double t = 0;
    for (int k = 0; k < steps; ++k) t += 0.5 * h * (1 / best_acceleration(a + k * h, grade) + 1 / best_acceleration(a + (k + 1) * h, grade));
    return t;
}

}  // namespace

// A climb or an acceleration at full load ends in a gear that carries it and the gear comes back
// up when the demand falls, for both strategies, with the engine's inertia in VECTO's end-of-step
// scheme (0.5 s steps): a sprint wished at 5 m/s2 to 90 km/h on the flat, 90 km/h to 120 s, a 5 %
// climb wished at 80 km/h for 10 min, then 80 km/h on the flat. Before the fix, the fallback's gear
// choice judged a gear "with its inertia left out" by subtracting the inertia torque from the
// solved engine torque; where the engine runs down fast (an upshift, or the braked end speeds the
// search tries) the solved point motors on the drag curve, drag minus a large negative inertia
// torque exceeded full load, so every gear but the lowest looked unable to carry: the HES rules'
// sprint ended braked down into 3rd at the engine's maximum speed and stayed there (a stall 40 km/h
// below the target). Physical facts asserted: the engine within its speed range; the times to
// reach 89 km/h from 20 km/h and, after the climb, 79.5 km/h within 10 % (plus 1 s and, with
// VECTO's strategy, the interruptions' time) of the least time the best full-load acceleration
// allows (computed above by hand); on the climb the best steady speed any gear allows (within 1 %);
// once back at 80 km/h, within 10 s the gear the strategy cruises in at 80 km/h, below its upshift
// line.
TEST(FullLoadFallback, SprintAndClimbOnAManualBoxRecoverTheGear) {
    const hes::Vehicle v = hes::load_vehicle_json(falling_full_load_manual_truck().dump());
    hes::CycleColumns c, cruise;
    for (double t = 0; t <= 900 + 1e-9; t += 0.5) {
        c.time_s.push_back(t);
        c.speed_kmh.push_back(t < 120 ? std::min(18.0 * t, 90.0) : 80.0);
        c.grade_percent.push_back(t >= 120 && t < 720 ? 5.0 : 0.0);
        cruise.time_s.push_back(t), cruise.speed_kmh.push_back(80.0);
    }
    const hes::Cycle cycle = hes::build_cycle(c);
    double best_climb = 0;  // the best steady speed on the climb
    for (double vv = 5; vv < 30; vv += 0.001)
        if (best_acceleration(vv, 0.05) >= 0) best_climb = vv;
    for (const char* strategy : {"hes", "vecto"}) {
        const auto p = hes::prepare(v, vecto_shift_options(strategy));
        const hes::Result r = hes::simulate(*p, cycle, true);
        const auto& s = r.steps;
        const Eigen::Index n = s.rows();
        const double ti = std::string(strategy) == "vecto" ? v.gearbox.traction_interruption_s : 0.0;
        auto first_time = [&](double from_s, double kmh) {
            for (Eigen::Index k = 0; k < n; ++k)
                if (s(k, hes::kTime) > from_s && s(k, hes::kSpeed) >= kmh) return s(k, hes::kTime);
            return 1e9;
        };
        auto interruptions = [&](double from_s, double to_s) {
            int count = 0;
            for (Eigen::Index k = 1; k < n; ++k)
                if (s(k, hes::kTime) > from_s && s(k, hes::kTime) <= to_s && s(k, hes::kGear) == 0 && s(k - 1, hes::kGear) != 0) ++count;
            return count;
        };
        for (Eigen::Index k = 0; k < n; ++k) {
            ASSERT_LE(s(k, hes::kEngineSpeed), 2500.0 + 1e-6) << strategy << " step " << k;
            if (s(k, hes::kTime) > 5) ASSERT_GT(s(k, hes::kSpeed), 20.0) << strategy << " stalled at step " << k;
        }
        // The sprint.
        const double t20 = first_time(0, 20), t89 = first_time(0, 89);
        const double least = least_time_s(20, 89, 0);
        EXPECT_LE(t89 - t20, 1.1 * least + 1 + ti * interruptions(t20, t89)) << strategy << ": reached 89 km/h at " << t89 << " s";
        // The climb: settled at the best steady speed.
        const Eigen::Index k_end = 719 * 2;  // the step ending at 719.5 s
        ASSERT_NEAR(s(k_end, hes::kTime), 719.5, 1e-9);
        const double v_climb = s(k_end, hes::kSpeed);
        EXPECT_NEAR(v_climb / 3.6, best_climb, 0.01 * best_climb) << strategy;
        // Back up after the climb.
        const double t_back = first_time(720, 79.5);
        EXPECT_LE(t_back - 720, 1.1 * least_time_s(v_climb, 79.5, 0) + 1 + ti * interruptions(720, t_back)) << strategy;
        const hes::Result rc = hes::simulate(*p, hes::build_cycle(cruise), true);
        const int cruise_gear = static_cast<int>(rc.steps(rc.steps.rows() - 1, hes::kGear));
        const Eigen::Index k_back = static_cast<Eigen::Index>(std::round((t_back + 10) * 2)) - 1;
        ASSERT_LT(k_back, n);
        for (Eigen::Index k = k_back; k < n; ++k) ASSERT_EQ(s(k, hes::kGear), cruise_gear) << strategy << " at " << s(k, hes::kTime) << " s";
        const int g = cruise_gear;
        const double w = s(n - 1, hes::kEngineSpeed) * kRpm;
        if (std::string(strategy) == "hes") {
            if (g < 6) EXPECT_LT(w / v.engine.rated_speed, v.gearbox.shift[g - 1].upshift_threshold);
        } else {
            const double t_in = s(n - 1, hes::kEngineTorque) - 2000.0 / w;
            if (g < 6) EXPECT_FALSE(p->shift_polygons[g - 1].above_up(w, t_in));
        }
        EXPECT_NEAR(s(n - 1, hes::kSpeed), 80.0, 1e-6) << strategy;
        EXPECT_NEAR(r.total.ledger_residual_kwh(), 0.0, 1e-9) << strategy;
    }
}


namespace {

// VECTO's driver on a distance cycle: `vdri` (the .vdri text) with the HES rules or VECTO's
// strategy, VECTO's step scheme.
hes::Result run_distance(const hes::Vehicle& v, const std::string& strategy, const std::string& vdri) {
    hes::Options o = vecto_shift_options(strategy);
    o.model.driver = hes::DriverModel::Vecto;
    return hes::simulate(*hes::prepare(v, o), hes::distance_cycle(hes::parse_vdri_csv(vdri, "test.vdri")), true);
}

// The highest speed (m/s) at which some gear of `ratios` holds the grade at full load, by hand.
double best_steady_speed(double grade, const std::vector<double>& ratios) {
    double best = 0;
    for (double vv = 5; vv < 30; vv += 0.001)
        if (best_acceleration(vv, grade, ratios) >= 0) best = vv;
    return best;
}

}  // namespace

// A long 5 % climb near full load ends in the gear with the best steady speed any gear allows,
// for both strategies and both drivers: the falling-full-load truck with a 6- or 12-speed box,
// wished at 80 km/h, 2 km (or 90 s) flat, then 12 km (or 900 s) at 5 %; the time-based trace
// follower (0.5 s steps) and VECTO's driver (distance steps). Asserted, by hand: the speed at the
// climb's end within 1 % of the highest speed at which some gear holds 5 % at full load
// (best_steady_speed, from the road load and the full-load curve through the driveline); over the
// last 300 s one gear, at a steady speed (0.5 km/h); no stall; on the climb no shift back (every
// shift a downshift: no hunt) and so at most one shift per gear. Before the fix the HES rules on
// VECTO's driver hunted 4-5-4 on the 6-speed (36 shifts: in 4th above rated speed the fallback
// ranked 5th by one step's end speed, which the engine's run-down to 5th's speed lifts by about
// 58 kW for that step only), and later settled the 12-speed in 11th at 54.0 km/h where 10th holds
// 60.6 km/h (a lower gear judged by one step loses by the downshift's engine run-up, about 40 kW,
// every time; and the HES rules' retry took the higher gear back on the run-down).
TEST(FullLoadFallback, ClimbEndsInTheGearWithTheBestSteadySpeed) {
    const std::string climb = "<s>,<v>,<grad>,<stop>\n0,80,0,0\n2000,80,5,0\n14000,80,5,0\n";
    hes::CycleColumns c;
    for (double t = 0; t <= 990 + 1e-9; t += 0.5) {
        c.time_s.push_back(t);
        c.speed_kmh.push_back(80.0);
        c.grade_percent.push_back(t >= 90 ? 5.0 : 0.0);
    }
    const hes::Cycle timed = hes::build_cycle(c);
    for (int gears : {6, 12}) {
        const std::vector<double>& ratios = gears == 6 ? kRatios6 : kRatios12;
        const double best = best_steady_speed(0.05, ratios);
        const hes::Vehicle v = hes::load_vehicle_json(falling_full_load_manual_truck(gears).dump());
        for (const char* strategy : {"hes", "vecto"}) {
            for (bool by_distance : {false, true}) {
                const std::string what = std::to_string(gears) + " gears, " + strategy + (by_distance ? ", VECTO's driver" : ", trace follower");
                const hes::Result r = by_distance ? run_distance(v, strategy, climb) : hes::simulate(*hes::prepare(v, vecto_shift_options(strategy)), timed, true);
                const auto& s = r.steps;
                const Eigen::Index n = s.rows();
                const double t_end = s(n - 1, hes::kTime);
                if (by_distance) ASSERT_NEAR(s(n - 1, hes::kDistance), 14000.0, 1e-6) << what;
                else ASSERT_NEAR(t_end, 990.0, 1e-9) << what;
                const int last_gear = static_cast<int>(s(n - 1, hes::kGear));
                ASSERT_GT(last_gear, 0) << what;
                int climb_shifts = 0, previous = 0;
                double v_min = 1e9, v_max = 0;
                for (Eigen::Index k = 0; k < n; ++k) {
                    const double t0 = s(k, hes::kTime) - s(k, hes::kStepDuration);
                    const bool on_climb = by_distance ? s(k, hes::kDistance) > 2000 : t0 >= 90;
                    if (on_climb) ASSERT_GT(s(k, hes::kSpeed), 20.0) << what << ": stalled at " << t0 << " s";
                    const int g = static_cast<int>(s(k, hes::kGear));
                    if (g != 0) {  // a manual box's interruption (neutral) is part of its shift
                        if (on_climb && previous != 0 && g != previous) {
                            ++climb_shifts;
                            EXPECT_LT(g, previous) << what << ": shifted back " << previous << "-" << g << " at " << t0 << " s";
                        }
                        previous = g;
                    }
                    if (t0 >= t_end - 300) {
                        EXPECT_EQ(g, last_gear) << what << " at " << t0 << " s";
                        v_min = std::min(v_min, s(k, hes::kSpeed)), v_max = std::max(v_max, s(k, hes::kSpeed));
                    }
                }
                EXPECT_LE(climb_shifts, gears - 1) << what;
                EXPECT_LT(v_max - v_min, 0.5) << what;
                const double settled = s(n - 1, hes::kSpeed) / 3.6;
                EXPECT_LE(settled, best * 1.001) << what;
                const double own = best_steady_speed(0.05, {ratios[static_cast<std::size_t>(last_gear - 1)]});
                EXPECT_NEAR(settled, own, 0.01 * own) << what << ", settled in gear " << last_gear;
                if (std::string(strategy) == "hes") {
                    EXPECT_NEAR(settled, best, 0.01 * best) << what << ", settled in gear " << last_gear;
                } else {
                    // VECTO's strategy shifts down only below its down line (notes 5.3, no
                    // full-load rule): where the settled point lies above it, the gear is VECTO's.
                    // On the 6-speed that is the best gear; the 12-speed stays in 11th (54.0 km/h;
                    // 10th would hold 60.6 km/h) as VECTO 3.0.1 would.
                    const auto p = hes::prepare(v, vecto_shift_options(strategy));
                    const double w = s(n - 1, hes::kEngineSpeed) * kRpm;
                    EXPECT_FALSE(p->shift_polygons[static_cast<std::size_t>(last_gear - 1)].below_down(w, s(n - 1, hes::kEngineTorque) - 2000.0 / w)) << what;
                    if (gears == 6) EXPECT_NEAR(settled, best, 0.01 * best) << what;
                }
                EXPECT_NEAR(r.total.ledger_residual_kwh(), 0.0, 1e-9) << what;
            }
        }
    }
}

// With VECTO's driver, a flat full-load sprint to 90 km/h shifts up the box without a shift back
// (no hunt on full-load accelerations), HES rules.
TEST(FullLoadFallback, HesRulesOnVectoDriverSprintShiftsUpWithoutHunting) {
    const std::string sprint = "<s>,<v>,<grad>,<stop>\n0,0,0,2\n1,90,0,0\n3000,90,0,0\n";
    for (int gears : {6, 12}) {
        const hes::Vehicle v = hes::load_vehicle_json(falling_full_load_manual_truck(gears).dump());
        const hes::Result rs = run_distance(v, "hes", sprint);
        int previous = 0, shifts = 0;
        for (Eigen::Index k = 0; k < rs.steps.rows(); ++k) {
            const int g = static_cast<int>(rs.steps(k, hes::kGear));
            if (g == 0) continue;
            if (previous != 0 && g != previous) {
                ++shifts;
                EXPECT_GT(g, previous) << gears << " gears: shifted back at " << rs.steps(k, hes::kTime) << " s";
            }
            previous = g;
        }
        EXPECT_LE(shifts, gears - 1) << gears << " gears";
        EXPECT_EQ(previous, gears) << gears << " gears: the sprint ends in the top gear";
    }
}
