// Row maps z(s, x) (fuel map, gear-stage loss maps): rows of constant s, each with its own x
// points. Immutable; the caller owns the RowMapCursor.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "hes/lookup/bracket.hpp"

namespace hes {

class RowMap;

namespace detail {
// From point i of a row map to the next in its row (the last point of a row starts no segment):
// where it applies, (lo, hi) = (x0, x1) but -inf for a row's first segment and +inf for its last.
struct RowSegment {
    double lo, hi, x0, z0, dx, dz;
};
// Row r of a row map and the next: their speeds, and where their segments lie (the first point
// index, and the offset of the last segment from it, of each row).
struct RowSpan {
    double s0, s1, ds;
    std::size_t b0, b1, m0, m1;
};
}  // namespace detail

// The cells of a map's last lookup: the pair of rows (row, row + 1) around s and, in each, the
// segment around x, as point indices into the map and as pointers to them (for the fast path).
// Valid only for the map it names (a fresh cursor, or one of another map, takes the general
// lookup once). One cursor per map.
struct RowMapCursor {
    const RowMap* map = nullptr;
    const detail::RowSpan* span = nullptr;
    const detail::RowSegment* lo = nullptr;
    const detail::RowSegment* hi = nullptr;
    std::size_t row = 0;
    std::size_t col_lo = 0;  // in row `row`
    std::size_t col_hi = 0;  // in row `row + 1`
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
        // Fast path: (s, x) inside the cells the cursor holds (the usual case from one step to the
        // next), strictly, so that the general lookup below would find the same brackets and
        // compute the same expression: the same bits. A row's first and last segments reach to
        // -inf and +inf (an extrapolating map extends them; a map that holds its end values keeps
        // no cursor). The spans (x1 - x0, z1 - z0, s1 - s0) were computed when the map was
        // built, as the expression would compute them.
        if (c.map == this) {
            const detail::RowSpan& r = *c.span;
            if (r.s0 < s && s < r.s1) {
                const detail::RowSegment& p = *c.lo;
                const detail::RowSegment& q = *c.hi;
                if (p.lo < x && x < p.hi && q.lo < x && x < q.hi) {
                    const double a = p.z0 + (x - p.x0) / p.dx * p.dz;
                    const double b = q.z0 + (x - q.x0) / q.dx * q.dz;
                    return a + (s - r.s0) / r.ds * (b - a);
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

private:
    using Segment = detail::RowSegment;
    using RowSpan = detail::RowSpan;
    double searched(double s, double x) const;

    std::vector<double> row_s_;
    std::vector<std::size_t> row_begin_;  // rows() + 1 offsets into x_ and z_
    std::vector<double> x_, z_;
    std::vector<Segment> seg_;  // per point
    std::vector<RowSpan> span_;  // per row but the last
    bool extrapolate_x_ = false;
};

}  // namespace hes
