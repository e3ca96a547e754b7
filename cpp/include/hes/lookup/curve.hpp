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
    // This curve and `other`, which has the same x points (same_axis), at one x: one bracket
    // search and one interpolation weight for both, the same bits as two separate lookups.
    void pair_at(const Curve1D& other, double x, std::size_t& cursor, double& y, double& y_other) const {
        const std::size_t n = x_.size();
        const double* yo = other.y_.data();
        if (x <= x_[0]) {
            y = y_[0], y_other = yo[0];
            return;
        }
        if (x >= x_[n - 1]) {
            y = y_[n - 1], y_other = yo[n - 1];
            return;
        }
        const std::size_t i = find_bracket(x_.data(), n, x, cursor);
        const double w = (x - x_[i]) / (x_[i + 1] - x_[i]);
        y = y_[i] + w * (y_[i + 1] - y_[i]);
        y_other = yo[i] + w * (yo[i + 1] - yo[i]);
    }
    // Whether both curves have bit for bit the same x points.
    bool same_axis(const Curve1D& other) const;
    const std::vector<double>& x() const { return x_; }
    const std::vector<double>& y() const { return y_; }
    bool empty() const { return x_.empty(); }

private:
    std::vector<double> x_, y_;
};

}  // namespace hes
