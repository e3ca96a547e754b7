#include "hes/lookup/row_map.hpp"

#include <cmath>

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
}

double RowMap::lookup(double s, double x, RowMapCursor& c) const {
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

}  // namespace hes
