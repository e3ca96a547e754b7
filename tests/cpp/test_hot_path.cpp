// The simulation's hot path skips work whose result it already has (docs/benchmarks.md, issue 6).
// Each shortcut must give the same bits as the plain computation; these tests compare them.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "../../cpp/src/powertrain/step.hpp"
#include "hes/run.hpp"
#include "hes/simulator.hpp"

namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

::testing::AssertionResult same_point(const hes::OperatingPoint& a, const hes::OperatingPoint& b) {
    auto differ = [](const char* what, double x, double y) {
        return ::testing::AssertionFailure() << what << ": " << x << " vs " << y;
    };
    if (a.gear != b.gear || a.clutch != b.clutch || a.fuel_cut != b.fuel_cut || a.feasible != b.feasible)
        return ::testing::AssertionFailure() << "gear/clutch/fuel_cut/feasible differ";
    const double av[] = {a.engine_speed, a.engine_torque, a.full_load, a.drag, a.gearbox_input_speed, a.clutch_torque, a.p_engine};
    const double bv[] = {b.engine_speed, b.engine_torque, b.full_load, b.drag, b.gearbox_input_speed, b.clutch_torque, b.p_engine};
    for (int i = 0; i < 7; ++i)
        if (!same_bits(av[i], bv[i])) return differ("scalar field", av[i], bv[i]);
    for (int t = 0; t < hes::kEnergyTermCount; ++t)
        if (!same_bits(a.p[t], b.p[t])) return differ(hes::energy_term_name(t), a.p[t], b.p[t]);
    return ::testing::AssertionSuccess();
}

hes::OperatingPoint garbage() {
    hes::OperatingPoint op;
    const double nan = std::numeric_limits<double>::quiet_NaN();
    op.gear = op.clutch = 77;
    op.engine_speed = op.engine_torque = op.full_load = op.drag = op.gearbox_input_speed = op.clutch_torque = op.p_engine = nan;
    for (double& p : op.p) p = nan;
    op.fuel_cut = true;
    op.feasible = false;
    return op;
}

// solve_into() writes every field of the point it fills (it no longer clears the point first):
// into a point full of NaN it gives what a fresh point gets, in every gear including neutral,
// driving, coasting, braking and at rest, for both presets.
TEST(HotPath, SolveIntoWritesEveryFieldOfThePoint) {
    const hes::Vehicle v = hes::load_vehicle_json(hes::default_vehicle_json());
    for (const char* preset : {"paper", "vecto"}) {
        hes::Options o;
        // The default truck has no per-axle data: the vecto preset keeps the paper's rolling resistance.
        hes::set_model(o, preset, {{"rolling_resistance", "paper"}});
        const auto p = hes::prepare(v, o);
        hes::RunState fresh_state, reused_state;
        hes::Powertrain fresh(*p, fresh_state), reused(*p, reused_state);
        const hes::Slope flat(0.0), up(0.06), down(-0.05);
        const double speeds[][2] = {{0, 0}, {0, 0.8}, {0.8, 2.0}, {10, 10.5}, {20, 19.0}, {22, 15}, {5, 0}};
        hes::OperatingPoint into = garbage();
        for (const hes::Slope* grade : {&flat, &up, &down}) {
            for (const auto& s : speeds) {
                for (int gear = 0; gear <= fresh.gears(); ++gear) {
                    const hes::OperatingPoint expected = fresh.solve(s[0], s[1], 1.0, *grade, gear);
                    reused.solve_into(into, s[0], s[1], 1.0, *grade, gear);
                    EXPECT_TRUE(same_point(into, expected)) << preset << " gear " << gear << " v " << s[0] << " -> " << s[1];
                    into = garbage();
                    reused.solve_into(into, s[0], s[1], 1.0, *grade, gear);
                    EXPECT_TRUE(same_point(into, expected)) << preset << " gear " << gear << " (from NaN)";
                }
            }
        }
    }
}

// Full-load and drag torque from one bracket search where the curves share their speed points:
// the same bits as the two curves' own lookups, inside, at and beyond the ends, in any order.
TEST(HotPath, CurvePairOnASharedAxisGivesEachCurvesOwnBits) {
    const hes::Vehicle v = hes::load_vehicle_json(hes::default_vehicle_json());
    const hes::Curve1D& fl = v.engine.full_load_torque;
    const hes::Curve1D& drag = v.engine.drag_torque;
    ASSERT_TRUE(fl.same_axis(drag));
    EXPECT_TRUE(hes::prepare(v, {})->engine.limits_share_axis);
    const hes::Curve1D other({0.0, 100.0}, {1.0, 2.0}, "x");
    EXPECT_FALSE(fl.same_axis(other));
    std::size_t pair_cursor = 0, a_cursor = 0, b_cursor = 0;
    const double lo = fl.x().front() - 5, hi = fl.x().back() + 5;
    for (int i = 0; i <= 2000; ++i) {
        // Sweeps up, then jumps about (the cursor's hint wrong by many brackets).
        const double w = i <= 1000 ? lo + (hi - lo) * i / 1000.0 : lo + (hi - lo) * std::fmod(i * 0.6180339887, 1.0);
        double y = 0, y_other = 0;
        fl.pair_at(drag, w, pair_cursor, y, y_other);
        EXPECT_TRUE(same_bits(y, fl(w, a_cursor))) << w;
        EXPECT_TRUE(same_bits(y_other, drag(w, b_cursor))) << w;
    }
    for (double w : fl.x()) {
        double y = 0, y_other = 0;
        fl.pair_at(drag, w, pair_cursor, y, y_other);
        EXPECT_TRUE(same_bits(y, fl(w))) << w;
        EXPECT_TRUE(same_bits(y_other, drag(w))) << w;
    }
}

}  // namespace
