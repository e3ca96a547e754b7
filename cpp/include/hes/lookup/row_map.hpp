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
        // Fast path: (s, x) strictly inside the cells the cursor points at (the usual case from
        // one step to the next). Strictly, so that the general lookup below would find the same
        // brackets and compute the same expression: the same bits.
        const std::size_t r = c.row;
        if (r + 1 < row_s_.size()) {
            const double s0 = row_s_[r], s1 = row_s_[r + 1];
            if (s0 < s && s < s1) {
                const std::size_t* rb = row_begin_.data() + r;
                const double* x0 = x_.data() + rb[0];
                const double* x1 = x_.data() + rb[1];
                const std::size_t i = c.col_lo, j = c.col_hi;
                if (i + 1 < rb[1] - rb[0] && j + 1 < rb[2] - rb[1] && x0[i] < x && x < x0[i + 1] && x1[j] < x && x < x1[j + 1]) {
                    const double* z0 = z_.data() + rb[0];
                    const double* z1 = z_.data() + rb[1];
                    const double a = z0[i] + (x - x0[i]) / (x0[i + 1] - x0[i]) * (z0[i + 1] - z0[i]);
                    const double b = z1[j] + (x - x1[j]) / (x1[j + 1] - x1[j]) * (z1[j + 1] - z1[j]);
                    return a + (s - s0) / (s1 - s0) * (b - a);
                }
            }
        }
        return lookup(s, x, c);
    }
    // The general lookup (any cursor; out of line, the fast path above is the common one).
    double lookup(double s, double x, RowMapCursor& c) const;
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
