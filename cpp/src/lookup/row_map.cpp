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

}  // namespace hes
