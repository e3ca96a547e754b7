// The simulation's hot path skips work whose result it already has (docs/benchmarks.md, issue 6).
// Each shortcut must give the same bits as the plain computation; these tests compare them.
#include <gtest/gtest.h>

#include <algorithm>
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

// A row-map lookup whose cursor already brackets the point (the fast path) gives the bits of the
// general lookup with a fresh cursor: the default truck's fuel map and a gear's inverse loss
// map, swept smoothly and jumping about, on and between grid points, inside and outside the
// map, and a map with signed zeros (where a zero-weight interpolation would turn -0 into +0).
TEST(HotPath, RowMapFastPathGivesTheGeneralLookupsBits) {
    const hes::Vehicle v = hes::load_vehicle_json(hes::default_vehicle_json());
    const hes::RowMap zeros({1, 1, 1, 2, 2, 2, 3, 3}, {0, 1, 2, 0, 1.5, 2, 0, 2}, {-0.0, -0.0, 5, -0.0, 1, -0.0, 2, -0.0}, "z", false);
    const hes::RowMap* maps[] = {&v.engine.fuel_map, &v.gearbox.gears[2].loss_map(), &zeros};
    for (const hes::RowMap* m : maps) {
        const double s_lo = m->row_s(0), s_hi = m->row_s(m->rows() - 1);
        double x_lo = m->x()[0], x_hi = m->x()[0];
        for (double x : m->x()) x_lo = std::min(x_lo, x), x_hi = std::max(x_hi, x);
        const double ds = s_hi - s_lo, dx = x_hi - x_lo;
        hes::RowMapCursor cursor;
        int checked = 0;
        auto check = [&](double s, double x) {
            const double fresh = (*m)(s, x);
            EXPECT_TRUE(same_bits((*m)(s, x, cursor), fresh)) << s << ", " << x;
            EXPECT_TRUE(same_bits((*m)(s, x, cursor), fresh)) << s << ", " << x << " (again)";
            ++checked;
        };
        for (int i = 0; i <= 3000; ++i) {  // smooth, as from step to step
            const double t = i / 3000.0;
            check(s_lo - 0.05 * ds + 1.1 * ds * t, x_lo - 0.1 * dx + 1.2 * dx * (0.5 + 0.5 * std::sin(40 * t)));
        }
        for (int i = 0; i < 3000; ++i)  // jumping about
            check(s_lo - 0.05 * ds + 1.1 * ds * std::fmod(i * 0.618034, 1.0), x_lo - 0.1 * dx + 1.2 * dx * std::fmod(i * 0.414214, 1.0));
        for (std::size_t r = 0; r < m->rows(); ++r)  // on the grid points, and halfway to the next row
            for (std::size_t k = m->row_begin(r); k < m->row_begin(r) + m->row_size(r); ++k) {
                check(m->row_s(r), m->x()[k]);
                if (r + 1 < m->rows()) check(0.5 * (m->row_s(r) + m->row_s(r + 1)), m->x()[k]);
            }
        EXPECT_GT(checked, 6000);
    }
}

}  // namespace
