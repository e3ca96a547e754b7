// Row maps z(s, x) (fuel map, gear-stage loss maps): rows of constant s, each with its own x
// points. Immutable; the caller owns the RowMapCursor.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "hes/lookup/bracket.hpp"

namespace hes {

struct RowMapCursor {
    std::size_t row = 0;
    std::size_t col_lo = 0;
    std::size_t col_hi = 0;
};

// z(s, x) on rows of constant s (e.g. engine speed); each row has its own strictly increasing x
// points (e.g. torque). Lookup: linear in x within the two rows that bracket s, then linear in s
// (bilinear on a regular grid). Outside the s range the edge row is used. Within a row, x beyond
// its ends is extrapolated linearly when `extrapolate_x`, else the end value is held.
class RowMap {
public:
    RowMap() = default;
    // Builds from flat triplets grouped by s (non-decreasing s, strictly increasing x within a
    // row, at least 2 rows of at least 2 points). Errors name `field`.
    RowMap(const std::vector<double>& s, const std::vector<double>& x, const std::vector<double>& z,
           const std::string& field, bool extrapolate_x);

    double operator()(double s, double x, RowMapCursor& c) const {
        const std::size_t nr = row_s_.size();
        if (s <= row_s_[0]) return row_value(0, x, c.col_lo);
        if (s >= row_s_[nr - 1]) return row_value(nr - 1, x, c.col_hi);
        const std::size_t prev = c.row;
        const std::size_t r = find_bracket(row_s_.data(), nr, s, c.row);
        // Column hints follow the rows: a row that was the upper one is now the lower one (a
        // hint only speeds the search up; the bracket found is the same).
        if (r == prev + 1) c.col_lo = c.col_hi;
        else if (r + 1 == prev) c.col_hi = c.col_lo;
        const double z0 = row_value(r, x, c.col_lo);
        const double z1 = row_value(r + 1, x, c.col_hi);
        return z0 + (s - row_s_[r]) / (row_s_[r + 1] - row_s_[r]) * (z1 - z0);
    }
    double operator()(double s, double x) const {
        RowMapCursor c;
        return (*this)(s, x, c);
    }

    std::size_t rows() const { return row_s_.size(); }
    double row_s(std::size_t r) const { return row_s_[r]; }
    std::size_t row_begin(std::size_t r) const { return row_begin_[r]; }
    std::size_t row_size(std::size_t r) const { return row_begin_[r + 1] - row_begin_[r]; }
    const std::vector<double>& x() const { return x_; }
    const std::vector<double>& z() const { return z_; }
    bool empty() const { return row_s_.empty(); }
    // Linear interpolation within row r at x.
    double row_value(std::size_t r, double xq, std::size_t& col) const {
        const std::size_t b = row_begin_[r];
        const std::size_t n = row_begin_[r + 1] - b;
        const double* xr = x_.data() + b;
        const double* zr = z_.data() + b;
        if (!extrapolate_x_) {
            if (xq <= xr[0]) return zr[0];
            if (xq >= xr[n - 1]) return zr[n - 1];
        }
        const std::size_t i = find_bracket(xr, n, xq, col);
        return zr[i] + (xq - xr[i]) / (xr[i + 1] - xr[i]) * (zr[i + 1] - zr[i]);
    }

private:
    std::vector<double> row_s_;
    std::vector<std::size_t> row_begin_;  // rows() + 1 offsets into x_ and z_
    std::vector<double> x_, z_;
    bool extrapolate_x_ = false;
};

}  // namespace hes
