#include "hes/lookup.hpp"

#include <algorithm>
#include <cmath>

#include "hes/error.hpp"

namespace hes {

std::size_t find_bracket(const double* a, std::size_t n, double x, std::size_t& hint) {
    const std::size_t last = n - 2;
    std::size_t i = hint > last ? last : hint;
    if (a[i] <= x && x < a[i + 1]) return hint = i;
    if (i < last && a[i + 1] <= x && x < a[i + 2]) return hint = i + 1;
    if (i > 0 && a[i - 1] <= x && x < a[i]) return hint = i - 1;
    if (x < a[1]) return hint = 0;
    if (x >= a[last]) return hint = last;
    // a[1] <= x < a[last]: first element greater than x, minus one.
    const double* p = std::upper_bound(a + 1, a + last + 1, x);
    return hint = static_cast<std::size_t>(p - a) - 1;
}

static void check_axis(const std::vector<double>& x, const std::string& field) {
    if (x.size() < 2) throw InputError(field, "needs at least 2 points, has " + std::to_string(x.size()));
    for (std::size_t i = 0; i < x.size(); ++i) {
        if (!std::isfinite(x[i])) throw InputError(field, "value is not finite, point " + std::to_string(i));
        if (i > 0 && !(x[i] > x[i - 1]))
            throw InputError(field, "values must increase strictly, point " + std::to_string(i));
    }
}

Curve1D::Curve1D(std::vector<double> x, std::vector<double> y, const std::string& field)
    : x_(std::move(x)), y_(std::move(y)) {
    if (x_.size() != y_.size())
        throw InputError(field, "axis and values differ in length (" + std::to_string(x_.size()) + " vs " +
                                    std::to_string(y_.size()) + ")");
    check_axis(x_, field);
    for (std::size_t i = 0; i < y_.size(); ++i)
        if (!std::isfinite(y_[i])) throw InputError(field, "value is not finite, point " + std::to_string(i));
}

double Curve1D::operator()(double x, std::size_t& cursor) const {
    const std::size_t n = x_.size();
    if (x <= x_[0]) return y_[0];
    if (x >= x_[n - 1]) return y_[n - 1];
    const std::size_t i = find_bracket(x_.data(), n, x, cursor);
    const double f = (x - x_[i]) / (x_[i + 1] - x_[i]);
    return y_[i] + f * (y_[i + 1] - y_[i]);
}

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
}

double RowMap::row_value(std::size_t r, double xq, std::size_t& col) const {
    const std::size_t b = row_begin_[r];
    const std::size_t n = row_begin_[r + 1] - b;
    const double* xr = x_.data() + b;
    const double* zr = z_.data() + b;
    if (!extrapolate_x_) {
        if (xq <= xr[0]) return zr[0];
        if (xq >= xr[n - 1]) return zr[n - 1];
    }
    const std::size_t i = find_bracket(xr, n, xq, col);
    const double f = (xq - xr[i]) / (xr[i + 1] - xr[i]);
    return zr[i] + f * (zr[i + 1] - zr[i]);
}

double RowMap::operator()(double s, double xq, RowMapCursor& c) const {
    const std::size_t nr = row_s_.size();
    if (s <= row_s_[0]) return row_value(0, xq, c.col_lo);
    if (s >= row_s_[nr - 1]) return row_value(nr - 1, xq, c.col_hi);
    const std::size_t prev = c.row;
    const std::size_t r = find_bracket(row_s_.data(), nr, s, c.row);
    if (r != prev) c.col_lo = c.col_hi = 0;  // column hints belong to the old rows
    const double z0 = row_value(r, xq, c.col_lo);
    const double z1 = row_value(r + 1, xq, c.col_hi);
    const double f = (s - row_s_[r]) / (row_s_[r + 1] - row_s_[r]);
    return z0 + f * (z1 - z0);
}

}  // namespace hes
