#include <gtest/gtest.h>

#include <cmath>

#include "hes/error.hpp"
#include "hes/lookup.hpp"

using hes::Curve1D;
using hes::RowMap;

TEST(Curve1D, InterpolatesLinearlyAndHoldsEnds) {
    Curve1D c({0.0, 10.0, 20.0}, {0.0, 100.0, 50.0}, "c");
    EXPECT_DOUBLE_EQ(c(5.0), 50.0);
    EXPECT_DOUBLE_EQ(c(15.0), 75.0);
    EXPECT_DOUBLE_EQ(c(-3.0), 0.0);
    EXPECT_DOUBLE_EQ(c(30.0), 50.0);
    EXPECT_DOUBLE_EQ(c(10.0), 100.0);
}

TEST(Curve1D, CursorGivesTheSameAnswerInAnyOrder) {
    std::vector<double> x, y;
    for (int i = 0; i < 50; ++i) x.push_back(i * 1.5), y.push_back(std::sin(i * 0.3));
    Curve1D c(x, y, "c");
    std::size_t cursor = 0;
    for (int k = 0; k < 500; ++k) {
        const double q = std::fmod(k * 7.31, 80.0) - 3.0;  // jumps back and forth
        EXPECT_DOUBLE_EQ(c(q, cursor), c(q)) << q;
    }
}

TEST(Curve1D, RejectsBadAxes) {
    EXPECT_THROW(Curve1D({0.0}, {1.0}, "c"), hes::InputError);
    EXPECT_THROW(Curve1D({0.0, 0.0}, {1.0, 2.0}, "c"), hes::InputError);
    EXPECT_THROW(Curve1D({0.0, NAN}, {1.0, 2.0}, "c"), hes::InputError);
    EXPECT_THROW(Curve1D({0.0, 1.0}, {1.0}, "c"), hes::InputError);
    try {
        Curve1D({1.0, 0.5}, {1.0, 2.0}, "engine.full_load_curve");
        FAIL();
    } catch (const hes::InputError& e) {
        EXPECT_EQ(e.field(), "engine.full_load_curve");
        EXPECT_NE(std::string(e.what()).find("increase"), std::string::npos);
    }
}

// z = 3 + 2 s + 0.5 x + 0.01 s x is bilinear, so the lookup must reproduce it exactly, even on
// rows whose x points differ.
TEST(RowMap, ReproducesABilinearFunctionOnIrregularRows) {
    auto f = [](double s, double x) { return 3 + 2 * s + 0.5 * x + 0.01 * s * x; };
    std::vector<double> s, x, z;
    const std::vector<std::vector<double>> rows{{-10, 0, 50, 100}, {-20, 30, 120}, {-5, 10, 20, 60, 110}};
    const std::vector<double> row_s{100, 150, 250};
    for (std::size_t r = 0; r < rows.size(); ++r)
        for (double xi : rows[r]) s.push_back(row_s[r]), x.push_back(xi), z.push_back(f(row_s[r], xi));
    RowMap m(s, x, z, "m", true);
    hes::RowMapCursor c;
    for (double sq : {100.0, 120.0, 149.0, 150.0, 200.0, 250.0})
        for (double xq : {-5.0, 0.0, 25.0, 60.0, 99.0})
            EXPECT_NEAR(m(sq, xq, c), f(sq, xq), 1e-9) << sq << " " << xq;
    // Beyond the speed rows the edge row is used.
    EXPECT_NEAR(m(50.0, 10.0), f(100.0, 10.0), 1e-9);
    EXPECT_NEAR(m(300.0, 10.0), f(250.0, 10.0), 1e-9);
}

TEST(RowMap, HoldsOrExtrapolatesBeyondARowAsAsked) {
    std::vector<double> s{0, 0, 1, 1}, x{0, 10, 0, 10}, z{0, 10, 0, 10};
    RowMap hold(s, x, z, "m", false), extend(s, x, z, "m", true);
    EXPECT_DOUBLE_EQ(hold(0.5, 20.0), 10.0);
    EXPECT_DOUBLE_EQ(extend(0.5, 20.0), 20.0);
}

TEST(RowMap, RejectsUnsortedOrThinRows) {
    EXPECT_THROW(RowMap({1, 0, 0, 1}, {0, 1, 0, 1}, {0, 0, 0, 0}, "m", true), hes::InputError);  // speeds go down
    EXPECT_THROW(RowMap({0, 0, 1, 1}, {0, 0, 0, 1}, {0, 0, 0, 0}, "m", true), hes::InputError);  // x repeats in a row
    EXPECT_THROW(RowMap({0, 1, 1}, {0, 0, 1}, {0, 0, 0}, "m", true), hes::InputError);           // 1-point row
    EXPECT_THROW(RowMap({0, 0}, {0, 1}, {0, 0}, "m", true), hes::InputError);                    // one row only
}
