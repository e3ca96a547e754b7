// The lookups' cursor paths (the fast path on the cursor's cells, the walk from the cursor to new
// cells) against a plain reference written here from the definition: a bracket found by scanning,
// the interpolation expression written out. Bit for bit, for any order of queries, on and between
// grid points, beyond the ends, at infinity, and with one cursor handed from map to map.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "../../cpp/src/powertrain/step.hpp"
#include "hes/lookup.hpp"
#include "hes/run.hpp"

namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// The bracket of x on a[0..n-1]: the last i <= n-2 with a[i] <= x, or 0 (by scanning).
std::size_t scan_bracket(const double* a, std::size_t n, double x) {
    std::size_t i = 0;
    while (i + 2 < n && a[i + 1] <= x) ++i;
    return i;
}

struct Rows {
    std::vector<double> s, x, z;  // flat triplets, as RowMap takes them
    std::vector<double> row_s;
    std::vector<std::vector<double>> xs, zs;
    void add_row(double sv, const std::vector<double>& xr, const std::vector<double>& zr) {
        row_s.push_back(sv), xs.push_back(xr), zs.push_back(zr);
        for (std::size_t i = 0; i < xr.size(); ++i) s.push_back(sv), x.push_back(xr[i]), z.push_back(zr[i]);
    }
};

// RowMap's definition: linear in x within each row (end values held or extrapolated), linear in
// s between the two rows around s, the edge row beyond them.
double reference(const Rows& m, bool extrapolate, double s, double x) {
    auto row = [&](std::size_t r) {
        const std::vector<double>& xr = m.xs[r];
        const std::vector<double>& zr = m.zs[r];
        const std::size_t n = xr.size();
        if (!extrapolate && x <= xr[0]) return zr[0];
        if (!extrapolate && x >= xr[n - 1]) return zr[n - 1];
        const std::size_t i = std::isnan(x) ? n - 2 : scan_bracket(xr.data(), n, x);
        return zr[i] + (x - xr[i]) / (xr[i + 1] - xr[i]) * (zr[i + 1] - zr[i]);
    };
    const std::size_t nr = m.row_s.size();
    if (s <= m.row_s[0]) return row(0);
    if (s >= m.row_s[nr - 1]) return row(nr - 1);
    const std::size_t r = scan_bracket(m.row_s.data(), nr, s);
    const double z0 = row(r), z1 = row(r + 1);
    return z0 + (s - m.row_s[r]) / (m.row_s[r + 1] - m.row_s[r]) * (z1 - z0);
}

// Rows of 2 to 6 points with their own x, signed zeros among the values.
Rows irregular_rows() {
    Rows m;
    m.add_row(0.0, {-400, 0, 400, 1600}, {12, -0.0, 20, 55});
    m.add_row(20.0, {-300, 500}, {-0.0, 31});
    m.add_row(45.0, {-500, -100, 0, 100, 700, 1500}, {18, 9, 5, -0.0, 24, 60});
    m.add_row(50.0, {-450, 0, 900}, {15, 4, 40});
    m.add_row(90.0, {-200, 300, 600, 2000}, {9, 14, -0.0, 80});
    return m;
}

void expect_map_matches_reference(const Rows& m, bool extrapolate) {
    const hes::RowMap map(m.s, m.x, m.z, "m", extrapolate);
    const double inf = std::numeric_limits<double>::infinity();
    hes::RowMapCursor cursor;
    int checked = 0;
    auto check = [&](double s, double x) {
        const double expected = reference(m, extrapolate, s, x);
        const double got = map(s, x, cursor);
        if (std::isnan(expected)) EXPECT_TRUE(std::isnan(got)) << s << ", " << x;
        else EXPECT_TRUE(same_bits(got, expected)) << s << ", " << x << ": " << got << " vs " << expected;
        ++checked;
    };
    for (int i = 0; i <= 4000; ++i) {  // smooth, as from step to step, beyond every end
        const double t = i / 4000.0;
        check(-10 + 110 * t, -700 + 2900 * (0.5 + 0.5 * std::sin(37 * t)));
    }
    for (int i = 0; i < 4000; ++i)  // jumping about
        check(-10 + 110 * std::fmod(i * 0.618034, 1.0), -700 + 2900 * std::fmod(i * 0.414214, 1.0));
    for (std::size_t r = 0; r < m.row_s.size(); ++r)  // on every grid point, and between rows
        for (double xv : m.xs[r]) {
            check(m.row_s[r], xv);
            check(m.row_s[r] + 1.0, xv);
            check(m.row_s[r], std::nextafter(xv, inf));
            check(m.row_s[r] + 1.0, std::nextafter(xv, -inf));
        }
    for (double s : {-1.0, 0.0, 30.0, 47.5, 90.0, 120.0})  // infinite and NaN torque, NaN speed
        for (double x : {inf, -inf, std::nan(""), 250.0}) check(s, x), check(std::nan(""), x);
    EXPECT_GT(checked, 8000);
}

TEST(LookupPaths, RowMapExtrapolatingMatchesItsDefinition) { expect_map_matches_reference(irregular_rows(), true); }

TEST(LookupPaths, RowMapHoldingMatchesItsDefinition) { expect_map_matches_reference(irregular_rows(), false); }

// A cursor names the map it belongs to: handed to another map (other rows, other lengths) it is
// a fresh cursor there, and back on its own map it still finds that map's cells.
TEST(LookupPaths, RowMapCursorHandedBetweenMapsStaysCorrect) {
    const Rows a = irregular_rows();
    Rows b;
    b.add_row(0.0, {0, 10}, {1, 2});
    b.add_row(1.0, {0, 10}, {3, 5});
    const hes::RowMap ma(a.s, a.x, a.z, "a", true), mb(b.s, b.x, b.z, "b", true);
    hes::RowMapCursor c;
    for (int i = 0; i < 200; ++i) {
        const double s = 95.0 * std::fmod(i * 0.618034, 1.0), x = 1800 * std::fmod(i * 0.414214, 1.0) - 300;
        EXPECT_TRUE(same_bits(ma(s, x, c), reference(a, true, s, x)));
        const double sb = s / 95.0, xb = x / 180.0;
        EXPECT_TRUE(same_bits(mb(sb, xb, c), reference(b, true, sb, xb)));
    }
}

// Curve1D's definition: end values held, linear between.
double curve_reference(const std::vector<double>& x, const std::vector<double>& y, double q) {
    const std::size_t n = x.size();
    if (q <= x[0]) return y[0];
    if (q >= x[n - 1]) return y[n - 1];
    const std::size_t i = std::isnan(q) ? n - 2 : scan_bracket(x.data(), n, q);
    return y[i] + (q - x[i]) / (x[i + 1] - x[i]) * (y[i + 1] - y[i]);
}

TEST(LookupPaths, CurveAndPairMatchTheirDefinition) {
    const std::vector<double> x{60, 70, 85, 100, 140, 150, 230, 260};
    const std::vector<double> y{600, 746.7, -0.0, 900, 1100, 1100, 870, -0.0};
    const std::vector<double> d{-43.9, -46.6, -0.0, -52, -60, -70, -90, -99};
    const hes::Curve1D c(x, y, "c"), drag(x, d, "d");
    const double inf = std::numeric_limits<double>::infinity();
    std::size_t cursor = 0, pair_cursor = 0;
    auto check = [&](double q) {
        const double expected = curve_reference(x, y, q), expected_drag = curve_reference(x, d, q);
        double a = 0, b = 0;
        c.pair_at(drag, q, pair_cursor, a, b);
        if (std::isnan(q)) {
            EXPECT_TRUE(std::isnan(c(q, cursor)) && std::isnan(a) && std::isnan(b));
            return;
        }
        EXPECT_TRUE(same_bits(c(q, cursor), expected)) << q;
        EXPECT_TRUE(same_bits(a, expected)) << q;
        EXPECT_TRUE(same_bits(b, expected_drag)) << q;
    };
    for (int i = 0; i <= 3000; ++i) check(40 + 240 * (0.5 + 0.5 * std::sin(i * 0.01)));
    for (int i = 0; i < 3000; ++i) check(40 + 240 * std::fmod(i * 0.618034, 1.0));
    for (double q : x) check(q), check(std::nextafter(q, inf)), check(std::nextafter(q, -inf));
    for (double q : {inf, -inf, std::nan("")}) check(q);
    std::size_t wild = 12345;  // a cursor from elsewhere: beyond the segments
    EXPECT_TRUE(same_bits(c(95.0, wild), curve_reference(x, y, 95.0)));
}

// A long irregular curve: the general lookups walk from the cursor a few segments, or search
// when the point is farther (jumps across the whole curve); both give the definition's bits.
TEST(LookupPaths, CurveWalksAndSearchesLikeItsDefinition) {
    std::vector<double> x, y, d;
    for (int i = 0; i < 40; ++i) {
        x.push_back(600 + 50 * i + 17 * std::sin(i * 1.7));
        y.push_back(800 + 400 * std::sin(i * 0.3));
        d.push_back(-40 - 2.5 * i);
    }
    const hes::Curve1D c(x, y, "c"), drag(x, d, "d");
    std::size_t cursor = 0, pair_cursor = 0;
    auto check = [&](double q) {
        double a = 0, b = 0;
        c.pair_at(drag, q, pair_cursor, a, b);
        EXPECT_TRUE(same_bits(c(q, cursor), curve_reference(x, y, q))) << q;
        EXPECT_TRUE(same_bits(a, curve_reference(x, y, q))) << q;
        EXPECT_TRUE(same_bits(b, curve_reference(x, d, q))) << q;
    };
    for (int i = 0; i < 2000; ++i) check(560 + 2080 * (0.5 + 0.5 * std::sin(i * 0.3)));  // 0-7 segments a step
    for (int i = 0; i < 2000; ++i) check(560 + 2080 * std::fmod(i * 0.618034, 1.0));      // anywhere
    for (double q : x) check(q), check(std::nextafter(q, 1e9)), check(std::nextafter(q, -1e9));
}

// The standstill point is solved once per run (per engine speed before and step length with the
// VECTO step scheme): the same bits as solving it afresh each time, and its fuel rate as a
// lookup of that point, counted outside a triangulated map per step as the lookup counts it.
TEST(LookupPaths, StandstillPointAndFuelAsSolvedAfresh) {
    const hes::Vehicle v = hes::load_vehicle_json(hes::default_vehicle_json());
    for (const char* preset : {"paper", "vecto"}) {
        hes::Options o;
        hes::set_model(o, preset, {{"rolling_resistance", "paper"}});
        const auto p = hes::prepare(v, o);
        hes::RunState cached_state, fresh_state;
        hes::Powertrain cached(*p, cached_state), fresh(*p, fresh_state);
        hes::EngineHistory h;
        const double speeds[] = {62.8, 62.8, 150.0, 62.8, 90.0, 90.0, 62.8};
        const double dts[] = {1.0, 1.0, 0.5, 1.0, 2.0, 2.0, 1.0};
        for (int i = 0; i < 7; ++i) {
            h.speed = speeds[i];
            cached.begin_step(dts[i], h);
            fresh.begin_step(dts[i], h);
            const hes::OperatingPoint a = cached.standstill();
            const hes::OperatingPoint b = hes::standstill(p->engine, fresh_state);
            EXPECT_TRUE(same_bits(a.engine_torque, b.engine_torque) && same_bits(a.p[hes::kEngineInertia], b.p[hes::kEngineInertia]) &&
                        same_bits(a.p_engine, b.p_engine) && same_bits(a.full_load, b.full_load) && a.feasible == b.feasible)
                << preset << " step " << i;
            EXPECT_TRUE(same_bits(cached.fuel_rate_at_rest(), fresh.fuel_rate(b))) << preset << " step " << i;
            EXPECT_EQ(cached_state.fuel_map_outside_steps, fresh_state.fuel_map_outside_steps);
        }
    }
}

}  // namespace
