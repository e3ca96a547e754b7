#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "hes/error.hpp"
#include "hes/lookup/triangulated_map.hpp"

using hes::TriangulatedMap;

namespace {

struct Cloud {
    std::vector<double> x, y, z;
    void add(double px, double py) {
        x.push_back(px);
        y.push_back(py);
        z.push_back(plane(px, py));
    }
    static double plane(double px, double py) { return 120.5 + 0.031 * px - 0.7 * py; }
};

// Independent strict convex hull (counter-clockwise), for deciding which probes are inside.
std::vector<std::pair<double, double>> strict_hull(const Cloud& c) {
    std::vector<std::pair<double, double>> p;
    for (std::size_t i = 0; i < c.x.size(); ++i) p.emplace_back(c.x[i], c.y[i]);
    std::sort(p.begin(), p.end());
    auto cross = [](auto o, auto a, auto b) {
        return (a.first - o.first) * (b.second - o.second) - (a.second - o.second) * (b.first - o.first);
    };
    std::vector<std::pair<double, double>> h(2 * p.size());
    std::size_t k = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
        while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
        h[k++] = p[i];
    }
    for (std::size_t i = p.size() - 1, lower = k + 1; i-- > 0;) {
        while (k >= lower && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
        h[k++] = p[i];
    }
    h.resize(k - 1);
    return h;
}

// Signed distance from (x, y) to the hull boundary, positive inside.
double inside_distance(const std::vector<std::pair<double, double>>& h, double x, double y) {
    double d = INFINITY;
    for (std::size_t i = 0; i < h.size(); ++i) {
        const auto a = h[i], b = h[(i + 1) % h.size()];
        const double ex = b.first - a.first, ey = b.second - a.second;
        d = std::min(d, (ex * (y - a.second) - ey * (x - a.first)) / std::hypot(ex, ey));
    }
    return d;
}

double extent(const Cloud& c) {
    const auto [xl, xh] = std::minmax_element(c.x.begin(), c.x.end());
    const auto [yl, yh] = std::minmax_element(c.y.begin(), c.y.end());
    return std::max(*xh - *xl, *yh - *yl);
}

Cloud random_cloud(std::size_t n, unsigned seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> ux(500.0, 2500.0), uy(-300.0, 2000.0);
    Cloud c;
    for (std::size_t i = 0; i < n; ++i) c.add(ux(rng), uy(rng));
    return c;
}

// 12 speeds x 10 torques, as a rectangular engine map grid.
Cloud grid_cloud() {
    Cloud c;
    for (int i = 0; i < 12; ++i)
        for (int j = 0; j < 10; ++j) c.add(600.0 + 200.0 * i, -200.0 + 300.0 * j);
    return c;
}

// VECTO-style fuel map: at each speed, torques from the drag curve to the full-load curve, so the
// torque "rows" of equal fraction lie exactly on curves. With a small `bend` the top boundary is a
// nearly straight chain of hull points.
Cloud curved_rows_cloud(double bend = 2e-5) {
    Cloud c;
    for (int i = 0; i < 12; ++i) {
        const double n = 560.0 + 140.0 * i;
        const double full_load = 2400.0 - bend * (n - 1300.0) * (n - 1300.0);
        const double drag = -60.0 - 0.05 * n;
        for (int j = 0; j < 10; ++j) c.add(n, drag + (full_load - drag) * j / 9.0);
    }
    return c;
}

TriangulatedMap make(const Cloud& c) { return TriangulatedMap(c.x, c.y, c.z, "map"); }

// Probes the bounding box (grown by 10 %) on a dense lattice that includes the data lines: inside
// the hull every probe must reproduce the plane, well outside it must be NaN.
void expect_plane_inside_nan_outside(const Cloud& c, int steps) {
    const TriangulatedMap m = make(c);
    const auto hull = strict_hull(c);
    const double e = extent(c);
    const auto [xl, xh] = std::minmax_element(c.x.begin(), c.x.end());
    const auto [yl, yh] = std::minmax_element(c.y.begin(), c.y.end());
    const double x0 = *xl - 0.1 * (*xh - *xl), y0 = *yl - 0.1 * (*yh - *yl);
    const double dx = 1.2 * (*xh - *xl) / steps, dy = 1.2 * (*yh - *yl) / steps;
    int inside = 0, outside = 0;
    std::size_t cursor = 0;
    for (int i = 0; i <= steps; ++i)
        for (int j = 0; j <= steps; ++j) {
            const double x = x0 + i * dx, y = y0 + j * dy;
            const double d = inside_distance(hull, x, y);
            const double v = m(x, y, cursor);
            if (d >= -1e-12 * e) {
                ++inside;
                ASSERT_NEAR(v, Cloud::plane(x, y), 1e-9) << x << ", " << y;
                if (j % 7 == 0) {
                    EXPECT_TRUE(m.contains(x, y));
                }
            } else if (d < -1e-4 * e) {
                ++outside;
                ASSERT_TRUE(std::isnan(v)) << x << ", " << y << " -> " << v;
                if (j % 7 == 0) {
                    EXPECT_FALSE(m.contains(x, y));
                }
            }
        }
    EXPECT_GT(inside, steps * steps / 4);
    EXPECT_GT(outside, steps);
    for (std::size_t k = 0; k < c.x.size(); ++k) EXPECT_NEAR(m(c.x[k], c.y[k]), c.z[k], 1e-9);
}

}  // namespace

TEST(Triangulation, ReproducesAPlaneInsideTheHullOfRandomPoints) {
    expect_plane_inside_nan_outside(random_cloud(300, 7), 300);
    // Random points inside the hull by construction (convex combinations of three data points).
    const Cloud c = random_cloud(200, 11);
    const TriangulatedMap m = make(c);
    std::mt19937_64 rng(3);
    std::uniform_int_distribution<std::size_t> pick(0, c.x.size() - 1);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int k = 0; k < 5000; ++k) {
        const std::size_t a = pick(rng), b = pick(rng), d = pick(rng);
        double wa = u(rng), wb = u(rng), wd = u(rng);
        const double s = wa + wb + wd;
        wa /= s, wb /= s, wd /= s;
        const double x = wa * c.x[a] + wb * c.x[b] + wd * c.x[d], y = wa * c.y[a] + wb * c.y[b] + wd * c.y[d];
        ASSERT_NEAR(m(x, y), Cloud::plane(x, y), 1e-9) << x << ", " << y;
    }
}

TEST(Triangulation, CoversARegularGridIncludingItsEdges) {
    const Cloud c = grid_cloud();
    expect_plane_inside_nan_outside(c, 400);
    // 2n - 2 - h with all 40 boundary points on the hull: exactly the 2 x 11 x 9 grid triangles.
    EXPECT_EQ(make(c).triangle_count(), 198u);
}

TEST(Triangulation, CoversMapsWhoseRowsLieOnCurves) {
    for (double bend : {2e-5, 1e-6, 1e-9}) {
        SCOPED_TRACE(bend);
        const Cloud c = curved_rows_cloud(bend);
        expect_plane_inside_nan_outside(c, 400);
        // Operating points exactly on the full-load and drag curves, between map points (VECTO's
        // 40t map lies exactly on both curves): on or within rounding of a hull edge.
        const TriangulatedMap m = make(c);
        for (int i = 0; i + 1 < 12; ++i)
            for (int j : {0, 9}) {
                const std::size_t a = static_cast<std::size_t>(10 * i + j), b = a + 10;
                for (double f : {0.25, 0.5, 0.9}) {
                    const double x = c.x[a] + f * (c.x[b] - c.x[a]), y = c.y[a] + f * (c.y[b] - c.y[a]);
                    EXPECT_NEAR(m(x, y), Cloud::plane(x, y), 1e-9) << x << ", " << y;
                }
            }
    }
}

TEST(Triangulation, HandlesManyCocircularPointsAndInexactGridCoordinates) {
    Cloud ring;  // 24 points on one circle plus its centre: every in-circle test is a near tie
    for (int k = 0; k < 24; ++k)
        ring.add(1000.0 + 500.0 * std::cos(k * M_PI / 12), 800.0 + 500.0 * std::sin(k * M_PI / 12));
    ring.add(1000.0, 800.0);
    expect_plane_inside_nan_outside(ring, 200);
    EXPECT_EQ(make(ring).triangle_count(), 2u * 25 - 2 - 24);

    Cloud rad;  // a grid in rad/s: cocircular cell corners whose coordinates are not round numbers
    for (int i = 0; i < 15; ++i)
        for (int j = 0; j < 20; ++j) rad.add((600.0 + 150.0 * i) * M_PI / 30.0, -1000.0 + 37.3 * j);
    expect_plane_inside_nan_outside(rad, 300);
    EXPECT_EQ(make(rad).triangle_count(), 2u * 14 * 19);
}

TEST(Triangulation, FillsHullSliversThatTheSuperTriangleSwallows) {
    // A point 0.5 inside a 1000 long hull edge: the circle through it and the edge's ends is so
    // large that it holds a super-triangle vertex, so plain Bowyer–Watson never creates that
    // sliver and the strip between the edge and the point would have no value.
    Cloud c;
    for (auto [x, y] : std::vector<std::pair<double, double>>{
             {0, 0}, {1000, 0}, {500, 0.5}, {0, 1000}, {1000, 1000}, {300, 400}, {700, 600}, {500, 999.5}})
        c.add(x, y);
    const TriangulatedMap m = make(c);
    EXPECT_EQ(m.triangle_count(), 2u * 8 - 2 - 4);
    for (int k = 1; k < 1000; ++k)
        for (double y : {0.0, 1e-3, 0.2}) {
            const double x = k, top = 1000.0 - y;
            EXPECT_NEAR(m(x, y), Cloud::plane(x, y), 1e-9) << x << ", " << y;
            EXPECT_NEAR(m(x, top), Cloud::plane(x, top), 1e-9) << x << ", " << top;
        }
    expect_plane_inside_nan_outside(c, 300);
}

TEST(Triangulation, KeepsFullAccuracyInHullSlivers) {
    // A gear loss map as VECTO reads it (§4.3): x = input speed [rad/s], y = output torque
    // (T_in - loss) * ratio. Each input-torque row is a straight line only up to rounding, so its
    // points are nearly collinear hull points, and the hull triangles over them are slivers
    // 1e-13 thick. Operating points exactly on those rows must still interpolate correctly.
    for (double ratio : {1.0, 3.2, 11.64}) {
        SCOPED_TRACE(ratio);
        auto out_torque = [&](double n, double t_in) {
            return (t_in - (6.5 + 0.00506 * n + 0.018 * std::fabs(t_in))) * ratio;
        };
        Cloud c;
        for (int i = 0; i < 15; ++i)
            for (int j = 0; j < 17; ++j) c.add(150.0 * i * M_PI / 30.0, out_torque(150.0 * i, -1000.0 + 250.0 * j));
        const TriangulatedMap m = make(c);
        for (int k = 0; k <= 1400; ++k)
            for (double t_in : {-1000.0, 3000.0}) {
                const double n = 1.5 * k, x = n * M_PI / 30.0, y = out_torque(n, t_in);
                ASSERT_NEAR(m(x, y), Cloud::plane(x, y), 1e-9) << n << " rpm, " << t_in << " Nm";
            }
        expect_plane_inside_nan_outside(c, 300);
    }
}

TEST(Triangulation, TriangleCountIs2nMinus2MinusHullSizeInGeneralPosition) {
    for (unsigned seed : {1u, 2u, 3u}) {
        const Cloud c = random_cloud(100 * seed, seed);
        const std::size_t n = c.x.size(), h = strict_hull(c).size();
        EXPECT_EQ(make(c).triangle_count(), 2 * n - 2 - h) << "seed " << seed;
    }
}

TEST(Triangulation, ToleratesPointsOnAndJustOutsideHullEdges) {
    Cloud c;
    for (int i = 0; i <= 10; ++i)
        for (int j = 0; j <= 10; ++j) c.add(i, j);
    const TriangulatedMap m = make(c);
    for (auto [x, y] : std::vector<std::pair<double, double>>{
             {5.5, 0.0}, {5.5, -1e-9}, {10.0 + 1e-9, 3.3}, {3.3, 10.0 + 1e-9}, {-1e-9, 7.1}, {0.0, 0.0}, {-1e-9, -1e-9},
             {10.0 + 5e-7, 10.0 + 5e-7}}) {
        EXPECT_TRUE(m.contains(x, y)) << x << ", " << y;
        EXPECT_NEAR(m(x, y), Cloud::plane(x, y), 1e-9) << x << ", " << y;
    }
    // Beyond the 1e-6 barycentric slack (cells are 1 wide): no value, no extrapolation.
    for (auto [x, y] : std::vector<std::pair<double, double>>{
             {5.5, -1e-5}, {5.5, -1e-3}, {10.1, 3.0}, {-3e-6, -3e-6}, {1e6, 5.0}, {5.0, -1e12}}) {
        EXPECT_FALSE(m.contains(x, y)) << x << ", " << y;
        EXPECT_TRUE(std::isnan(m(x, y))) << x << ", " << y;
    }
    EXPECT_TRUE(std::isnan(m(NAN, 1.0)));
    EXPECT_TRUE(std::isnan(m(1.0, INFINITY)));
}

TEST(Triangulation, InsertionOrderDecidesTheDiagonalOfCocircularPoints) {
    // z = x*y on a unit square: the centre value tells which diagonal was used. As in VECTO, a
    // point on a circumcircle does not break up that triangle, so the first three points stay.
    auto centre = [](std::vector<double> x, std::vector<double> y) {
        std::vector<double> z;
        for (std::size_t i = 0; i < x.size(); ++i) z.push_back(x[i] * y[i]);
        const TriangulatedMap m(x, y, z, "square");
        EXPECT_EQ(m.triangle_count(), 2u);
        return m(0.5, 0.5);
    };
    EXPECT_DOUBLE_EQ(centre({0, 1, 1, 0}, {0, 0, 1, 1}), 0.5);  // diagonal (0,0)-(1,1)
    EXPECT_DOUBLE_EQ(centre({1, 1, 0, 0}, {0, 1, 1, 0}), 0.0);  // diagonal (1,0)-(0,1)
}

TEST(Triangulation, CursorGivesTheSameResultsAsFreshLookups) {
    const Cloud c = curved_rows_cloud();
    const TriangulatedMap m = make(c);
    std::mt19937_64 rng(5);
    std::normal_distribution<double> step(0.0, 15.0);
    std::uniform_real_distribution<double> ux(400.0, 2300.0), uy(-300.0, 2600.0), u(0.0, 1.0);
    double x = 1300.0, y = 500.0;
    std::size_t cursor = 0;
    int finite = 0, nan = 0;
    for (int k = 0; k < 20000; ++k) {
        if (u(rng) < 0.01) {
            x = ux(rng), y = uy(rng);  // an occasional jump, sometimes outside the map
        } else {
            x += step(rng), y += 10.0 * step(rng);
        }
        const double with_cursor = m(x, y, cursor), fresh = m(x, y);
        ASSERT_LT(cursor, m.triangle_count());
        if (std::isnan(fresh)) {
            ++nan;
            ASSERT_TRUE(std::isnan(with_cursor)) << x << ", " << y;
        } else {
            ++finite;
            ASSERT_EQ(with_cursor, fresh) << x << ", " << y;
        }
    }
    EXPECT_GT(finite, 5000);
    EXPECT_GT(nan, 100);
    std::size_t stale = 1u << 30;  // an out-of-range cursor is reset, not trusted
    EXPECT_NEAR(m(1300.0, 500.0, stale), Cloud::plane(1300.0, 500.0), 1e-9);
}

TEST(Triangulation, RejectsBadInputNamingTheField) {
    auto error_of = [](std::vector<double> x, std::vector<double> y, std::vector<double> z) -> std::string {
        try {
            TriangulatedMap(x, y, z, "engine.fuel_map");
        } catch (const hes::InputError& e) {
            EXPECT_EQ(e.field(), "engine.fuel_map");
            return e.reason();
        }
        return "no error";
    };
    EXPECT_NE(error_of({0, 1}, {0, 1}, {0, 0}).find("at least 3"), std::string::npos);
    EXPECT_NE(error_of({0, 1, 2}, {0, 1}, {0, 0, 0}).find("differ in length"), std::string::npos);
    EXPECT_NE(error_of({0, 1, 0, 1}, {0, 0, 1, 1}, {0, NAN, 0, 0}).find("not finite, point 1"), std::string::npos);
    EXPECT_NE(error_of({0, 1, INFINITY}, {0, 0, 1}, {0, 0, 0}).find("not finite, point 2"), std::string::npos);
    const std::string dup = error_of({0, 1, 0, 1, 0.5}, {0, 0, 1, 0, 2}, {0, 0, 0, 5, 0});
    EXPECT_NE(dup.find("duplicate point 3"), std::string::npos) << dup;
    EXPECT_NE(dup.find("point 1"), std::string::npos) << dup;
    EXPECT_NE(error_of({0, 1, 2, 3}, {0, 0.5, 1, 1.5}, {0, 0, 0, 0}).find("collinear"), std::string::npos);
    EXPECT_NE(error_of({5, 5, 5}, {0, 1, 2}, {0, 0, 0}).find("collinear"), std::string::npos);
}

TEST(Triangulation, DefaultConstructedMapIsEmpty) {
    const TriangulatedMap m;
    EXPECT_TRUE(m.empty());
    EXPECT_EQ(m.triangle_count(), 0u);
    EXPECT_TRUE(std::isnan(m(0.0, 0.0)));
    EXPECT_FALSE(m.contains(0.0, 0.0));
}

// The bucket index is a short cut that must never change a result: from the same cursor, the
// indexed lookup and the plain walk give the same bits (NaN alike) and, wherever there is a value,
// leave the cursor on the same triangle. Probed with random jumps, points on the data lines
// (the ambiguous case: on a triangle edge either triangle accepts the point), the data points
// themselves and points around and far beyond the hull.
TEST(Triangulation, IndexedLookupEqualsTheWalkBitForBit) {
    const std::vector<Cloud> clouds = {random_cloud(300, 5), grid_cloud(), curved_rows_cloud(), curved_rows_cloud(2e-9)};
    for (std::size_t ci = 0; ci < clouds.size(); ++ci) {
        const Cloud& c = clouds[ci];
        const TriangulatedMap m = make(c);
        const auto [xl, xh] = std::minmax_element(c.x.begin(), c.x.end());
        const auto [yl, yh] = std::minmax_element(c.y.begin(), c.y.end());
        const double wx = *xh - *xl, wy = *yh - *yl;
        std::mt19937_64 rng(ci + 1);
        std::uniform_real_distribution<double> u(-0.3, 1.3), near(-0.02, 0.02);
        std::uniform_int_distribution<std::size_t> pick(0, c.x.size() - 1);
        std::size_t cursor = 0;
        int values = 0, nans = 0;
        double x = *xl, y = *yl;
        for (int k = 0; k < 20000; ++k) {
            switch (k % 5) {
                case 0: x = *xl + u(rng) * wx, y = *yl + u(rng) * wy; break;               // anywhere
                case 1: x += near(rng) * wx, y += near(rng) * wy; break;                  // a small move
                case 2: x = c.x[pick(rng)], y = *yl + u(rng) * wy; break;                 // on a speed line
                case 3: { const std::size_t a = pick(rng), b = pick(rng);                 // on a segment
                          const double s = std::uniform_real_distribution<double>(0, 1)(rng);
                          x = c.x[a] + s * (c.x[b] - c.x[a]), y = c.y[a] + s * (c.y[b] - c.y[a]); } break;
                default: { const std::size_t a = pick(rng); x = c.x[a], y = c.y[a]; } break;  // a data point
            }
            std::size_t indexed = cursor, walked = cursor;
            const double vi = m(x, y, indexed), vw = m.walk_lookup(x, y, walked);
            if (std::isnan(vw)) {
                ++nans;
                ASSERT_TRUE(std::isnan(vi)) << "cloud " << ci << " at " << x << ", " << y;
            } else {
                ++values;
                ASSERT_EQ(std::memcmp(&vi, &vw, sizeof vi), 0) << "cloud " << ci << " at " << x << ", " << y << ": " << vi << " vs " << vw;
                ASSERT_EQ(indexed, walked) << "cloud " << ci << " at " << x << ", " << y;
            }
            cursor = walked;
        }
        EXPECT_GT(values, 10000) << ci;
        EXPECT_GT(nans, 1000) << ci;
    }
}
