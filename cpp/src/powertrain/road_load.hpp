// Road loads (paper eq. 2-4): rolling resistance, air drag with the crosswind factor, grade and
// acceleration forces, and their powers at the driveline speed.
#pragma once

#include <cmath>

#include "hes/prepared.hpp"
#include "hes/units.hpp"
#include "operating_point.hpp"

namespace hes {

struct RoadForces {
    double roll = 0, air = 0, grade = 0, acc = 0;
    double sum() const { return acc + roll + air + grade; }
};

// VECTO extrapolates k(v) linearly beyond the table's last point; the paper holds it.
inline double extrapolated_crosswind(const Curve1D& cw, double v, double held) {
    const auto& x = cw.x();
    const auto& y = cw.y();
    const std::size_t n = x.size();
    if (v <= x[n - 1] || n < 2) return held;
    return y[n - 1] + (v - x[n - 1]) * (y[n - 1] - y[n - 2]) / (x[n - 1] - x[n - 2]);
}

inline RoadForces road_forces(const RoadLoadParams& r, const StepKinematics& s, const Slope& grade, std::size_t& cw_cursor) {
    RoadForces f;
    const double vm = s.vm, v0 = s.v0, v1 = s.v1;
    f.roll = r.rolling_force_n * grade.cos;  // c_rr m g cos
    double k = (*r.crosswind)(vm, cw_cursor);
    if (r.vecto_air_drag) k = extrapolated_crosswind(*r.crosswind, vm, k);
    f.air = r.air_drag_n_s2pm2 * k * vm * vm;  // rho / 2 CdA k v^2
    if (r.vecto_air_drag && std::abs(v1 - v0) > 1e-12)  // exact mean power for linear v(t)
        f.air = r.air_drag_n_s2pm2 * k * (v1 * v1 * v1 * v1 - v0 * v0 * v0 * v0) / (4 * s.a * s.dt) / vm;
    f.grade = r.weight_n * grade.sin;
    f.acc = r.mass_kg * s.a;
    return f;
}

inline void book_road_loads(const RoadForces& f, double v_drive, OperatingPoint& op) {
    op.p[kAirDrag] = f.air * v_drive;
    op.p[kRollingResistance] = f.roll * v_drive;
    op.p[kGrade] = f.grade * v_drive;
    op.p[kAcceleration] = f.acc * v_drive;
}

}  // namespace hes
