#include "hes/lookup/curve.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "hes/error.hpp"

namespace hes {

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
    for (std::size_t i = 0; i + 1 < x_.size(); ++i) seg_.push_back({x_[i], x_[i + 1], y_[i], x_[i + 1] - x_[i], y_[i + 1] - y_[i]});
    segments_ = seg_.size();
}

// The segment around x (x_[0] < x < x_[n-1], or NaN): walked from the cursor's segment, a few
// segments at most (the engine speed moves a few points of a full-load curve a step), else
// searched. Both end on the one segment with x0 <= x < x1, the bracket find_bracket() gives.
std::size_t Curve1D::segment_of(double x, std::size_t& cursor) const {
    const Segment* s = seg_.data();
    std::size_t i = cursor < segments_ ? cursor : segments_ - 1;
    for (int walked = 0; walked < 8; ++walked) {
        if (x < s[i].x0) --i;
        else if (x >= s[i].x1) ++i;
        else return cursor = i;
    }
    return find_bracket(x_.data(), x_.size(), x, cursor);
}

double Curve1D::lookup(double x, std::size_t& cursor) const {
    const std::size_t n = x_.size();
    if (x <= x_[0]) return y_[0];
    if (x >= x_[n - 1]) return y_[n - 1];
    const Segment& s = seg_[segment_of(x, cursor)];
    return s.y0 + (x - s.x0) / s.dx * s.dy;
}

void Curve1D::pair_lookup(const Curve1D& other, double x, std::size_t& cursor, double& y, double& y_other) const {
    const std::size_t n = x_.size();
    if (x <= x_[0]) {
        y = y_[0], y_other = other.y_[0];
        return;
    }
    if (x >= x_[n - 1]) {
        y = y_[n - 1], y_other = other.y_[n - 1];
        return;
    }
    const std::size_t i = segment_of(x, cursor);
    const Segment& s = seg_[i];
    const Segment& o = other.seg_[i];
    const double w = (x - s.x0) / s.dx;
    y = s.y0 + w * s.dy;
    y_other = o.y0 + w * o.dy;
}

bool Curve1D::same_axis(const Curve1D& other) const {
    return x_.size() == other.x_.size() && std::memcmp(x_.data(), other.x_.data(), x_.size() * sizeof(double)) == 0;
}

}  // namespace hes
