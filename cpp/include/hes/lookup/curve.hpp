// 1-D curves y(x) (full-load and drag torque, retarder loss, crosswind factor). Immutable; the
// caller owns the cursor, so one table serves any number of threads at once.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "hes/lookup/bracket.hpp"

namespace hes {

// Piecewise-linear y(x) on strictly increasing x; outside the range the end values are held.
class Curve1D {
public:
    Curve1D() = default;
    // Checks the axis (finite, strictly increasing, >= 2 points); errors name `field`.
    Curve1D(std::vector<double> x, std::vector<double> y, const std::string& field);

    double operator()(double x, std::size_t& cursor) const {
        const std::size_t n = x_.size();
        if (x <= x_[0]) return y_[0];
        if (x >= x_[n - 1]) return y_[n - 1];
        const std::size_t i = find_bracket(x_.data(), n, x, cursor);
        return y_[i] + (x - x_[i]) / (x_[i + 1] - x_[i]) * (y_[i + 1] - y_[i]);
    }
    double operator()(double x) const {
        std::size_t c = 0;
        return (*this)(x, c);
    }
    const std::vector<double>& x() const { return x_; }
    const std::vector<double>& y() const { return y_; }
    bool empty() const { return x_.empty(); }

private:
    std::vector<double> x_, y_;
};

}  // namespace hes
