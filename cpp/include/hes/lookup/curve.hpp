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

    // Always inline: g++ otherwise calls it from the solve (the crosswind factor), 8 instructions
    // a step more.
    [[gnu::always_inline]] double operator()(double x, std::size_t& cursor) const {
        // Fast path: x strictly inside the cursor's segment (the usual case from one step to the
        // next), where the general lookup would find that segment and compute the same
        // expression; the spans (x1 - x0, y1 - y0) were computed when the curve was built.
        const std::size_t i = cursor;
        if (i < segments_) {
            const Segment& s = seg_[i];
            if (s.x0 < x && x < s.x1) return s.y0 + (x - s.x0) / s.dx * s.dy;
        }
        return lookup(x, cursor);
    }
    double operator()(double x) const {
        std::size_t c = 0;
        return (*this)(x, c);
    }
    // This curve and `other`, which has the same x points (same_axis), at one x: one bracket
    // search and one interpolation weight for both, the same bits as two separate lookups.
    void pair_at(const Curve1D& other, double x, std::size_t& cursor, double& y, double& y_other) const {
        const std::size_t i = cursor;
        if (i < segments_ && seg_[i].x0 < x && x < seg_[i].x1) {
            const Segment& s = seg_[i];
            const Segment& o = other.seg_[i];
            const double w = (x - s.x0) / s.dx;
            y = s.y0 + w * s.dy;
            y_other = o.y0 + w * o.dy;
            return;
        }
        pair_lookup(other, x, cursor, y, y_other);
    }
    // Whether both curves have bit for bit the same x points.
    bool same_axis(const Curve1D& other) const;
    const std::vector<double>& x() const { return x_; }
    const std::vector<double>& y() const { return y_; }
    bool empty() const { return x_.empty(); }

private:
    // From point i to the next.
    struct Segment {
        double x0, x1, y0, dx, dy;
    };
    // The general lookups (out of line; the fast paths above are the common case): the end values
    // held, else the bracket found from the cursor's hint.
    double lookup(double x, std::size_t& cursor) const;
    std::size_t segment_of(double x, std::size_t& cursor) const;
    void pair_lookup(const Curve1D& other, double x, std::size_t& cursor, double& y, double& y_other) const;

    std::vector<double> x_, y_;
    std::vector<Segment> seg_;
    std::size_t segments_ = 0;  // seg_.size()
};

}  // namespace hes
