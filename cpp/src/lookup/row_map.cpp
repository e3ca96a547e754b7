#include "hes/lookup/row_map.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "hes/error.hpp"

namespace hes {

RowMap::RowMap(const std::vector<double>& s, const std::vector<double>& x, const std::vector<double>& z,
               const std::string& field, bool extrapolate_x)
    : extrapolate_x_(extrapolate_x) {
    if (s.size() != x.size() || s.size() != z.size())
        throw InputError(field, "columns differ in length (" + std::to_string(s.size()) + ", " +
                                    std::to_string(x.size()) + ", " + std::to_string(z.size()) + ")");
    for (std::size_t i = 0; i < s.size(); ++i) {
        const std::string where = ", point " + std::to_string(i);
        if (!std::isfinite(s[i]) || !std::isfinite(x[i]) || !std::isfinite(z[i]))
            throw InputError(field, "value is not finite" + where);
        if (i == 0 || s[i] != s[i - 1]) {
            if (i > 0 && s[i] < s[i - 1])
                throw InputError(field, "points must be grouped in rows of increasing speed" + where);
            if (i > 0 && i - row_begin_.back() < 2)
                throw InputError(field, "each speed row needs at least 2 points" + where);
            row_s_.push_back(s[i]);
            row_begin_.push_back(i);
        } else if (!(x[i] > x[i - 1])) {
            throw InputError(field, "values must increase strictly within a speed row" + where);
        }
    }
    if (row_s_.size() < 2) throw InputError(field, "needs at least 2 speed rows, has " + std::to_string(row_s_.size()));
    if (s.size() - row_begin_.back() < 2)
        throw InputError(field, "each speed row needs at least 2 points, point " + std::to_string(s.size() - 1));
    row_begin_.push_back(s.size());
    x_ = x;
    z_ = z;
    seg_.resize(x_.size());
    constexpr double inf = std::numeric_limits<double>::infinity();
    for (std::size_t r = 0; r < row_s_.size(); ++r)
        for (std::size_t i = row_begin_[r]; i < row_begin_[r + 1]; ++i) {
            const bool first = i == row_begin_[r], last = i + 2 >= row_begin_[r + 1];
            const std::size_t j = i + 1 < row_begin_[r + 1] ? i + 1 : i;
            seg_[i] = {first ? -inf : x_[i], last ? inf : x_[j], x_[i], z_[i], x_[j] - x_[i], z_[j] - z_[i]};
        }
    for (std::size_t r = 0; r + 1 < row_s_.size(); ++r) {
        const std::size_t b0 = row_begin_[r], b1 = row_begin_[r + 1], b2 = row_begin_[r + 2];
        span_.push_back({row_s_[r], row_s_[r + 1], row_s_[r + 1] - row_s_[r], b0, b1, b1 - b0 - 2, b2 - b1 - 2});
    }
}

// The map's value by bracket searches alone: a map that holds its end values, or x infinite or
// NaN (where the walks below would not stop at a row's end). For finite x on an extrapolating
// map the walks find the same brackets and compute the same expressions.
double RowMap::searched(double s, double x) const {
    const std::size_t nr = row_s_.size();
    auto row_at = [&](std::size_t r) {
        const std::size_t b = row_begin_[r], n = row_begin_[r + 1] - b;
        const double* xr = x_.data() + b;
        const double* zr = z_.data() + b;
        if (!extrapolate_x_) {
            if (x <= xr[0]) return zr[0];
            if (x >= xr[n - 1]) return zr[n - 1];
        }
        std::size_t hint = 0;
        const std::size_t i = find_bracket(xr, n, x, hint);
        return zr[i] + (x - xr[i]) / (xr[i + 1] - xr[i]) * (zr[i + 1] - zr[i]);
    };
    if (s <= row_s_[0]) return row_at(0);
    if (s >= row_s_[nr - 1]) return row_at(nr - 1);
    std::size_t hint = 0;
    const std::size_t r = find_bracket(row_s_.data(), nr, s, hint);
    const double z0 = row_at(r), z1 = row_at(r + 1);
    return z0 + (s - row_s_[r]) / (row_s_[r + 1] - row_s_[r]) * (z1 - z0);
}

double RowMap::lookup(double s, double x, RowMapCursor& c) const {
    if (!extrapolate_x_ || !(std::abs(x) <= std::numeric_limits<double>::max())) return searched(s, x);
    const RowSpan* sp = span_.data();
    const std::size_t last = span_.size() - 1;  // the last pair of rows
    std::size_t r = 0, lo = sp[0].b0, hi = sp[0].b1;
    if (c.map == this) r = c.row, lo = c.col_lo, hi = c.col_hi;
    const bool below = s <= sp[0].s0, above = s >= sp[last].s1;
    std::size_t to = r;
    if (below) {
        to = 0;
    } else if (above) {
        to = last;
    } else {  // the rows around s, as find_bracket() gives them, walked from the cursor's
        while (s < sp[to].s0) --to;
        while (s >= sp[to].s1) ++to;
    }
    if (to != r) {
        // Column hints follow the rows: a row that was the upper one is now the lower one, a new
        // row takes the segment at the same offset (within the row) as the row it replaces. A
        // hint only shortens the walk below; the segment found is the same.
        const RowSpan &a = sp[r], &b = sp[to];
        const std::size_t off_lo = lo - a.b0, off_hi = hi - a.b1;
        if (to == r + 1) lo = hi, hi = b.b1 + std::min(off_hi, b.m1);
        else if (to + 1 == r) hi = lo, lo = b.b0 + std::min(off_lo, b.m0);
        else lo = b.b0 + std::min(off_lo, b.m0), hi = b.b1 + std::min(off_hi, b.m1);
    }
    // The segment around x in each row evaluated, as find_bracket() gives it, walked from the
    // hint (a row's first and last segments reach to -inf and +inf: a walk ends within its row).
    const Segment* sg = seg_.data();
    if (!above) {
        while (x < sg[lo].lo) --lo;
        while (x >= sg[lo].hi) ++lo;
    }
    if (!below) {
        while (x < sg[hi].lo) --hi;
        while (x >= sg[hi].hi) ++hi;
    }
    c.map = this;
    c.row = to, c.col_lo = lo, c.col_hi = hi;
    c.span = sp + to, c.lo = sg + lo, c.hi = sg + hi;
    const Segment &p = sg[lo], &q = sg[hi];
    if (below) return p.z0 + (x - p.x0) / p.dx * p.dz;
    if (above) return q.z0 + (x - q.x0) / q.dx * q.dz;
    const double z0 = p.z0 + (x - p.x0) / p.dx * p.dz;
    const double z1 = q.z0 + (x - q.x0) / q.dx * q.dz;
    return z0 + (s - sp[to].s0) / sp[to].ds * (z1 - z0);
}

}  // namespace hes
