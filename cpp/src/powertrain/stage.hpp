// A driveline stage (a gear or the final drive) both ways: backward, the input torque that yields
// a required output torque; forward, the output torque of a given input torque. The loss model
// (efficiency, row map, or VECTO's triangulated inverse map) was chosen when the stage was
// prepared (Stage::loss).
#pragma once

#include <algorithm>
#include <cmath>

#include "hes/prepared.hpp"
#include "operating_point.hpp"

namespace hes {

inline double stage_input(const Stage& s, double w_in, double t_out, StageCursor& c) {
    if (s.loss != StageLoss::Triangulated) return s.gear->input_torque(w_in, t_out, c.row);
    const double t_in = (*s.inverse)(w_in, t_out, c.tri);
    const double lossless = t_out / s.gear->ratio();
    return std::isfinite(t_in) ? std::max(t_in, lossless) : lossless;  // 3.0.1: no loss outside the map
}

// Forward through a stage: the inverse of stage_input (secant iteration for the triangulated
// lookup, which VECTO only defines backwards).
inline double stage_output(const Stage& s, double w_in, double t_in, StageCursor& c) {
    const GearStage& g = *s.gear;
    double t_out = g.output_torque(w_in, t_in, c.row_forward);
    if (s.loss != StageLoss::Triangulated) return t_out;
    double x0 = t_out, f0 = stage_input(s, w_in, x0, c) - t_in;
    double x1 = x0 - f0 * g.ratio(), f1 = stage_input(s, w_in, x1, c) - t_in;
    for (int it = 0; it < 20 && std::abs(f1) > 1e-9 * (1 + std::abs(t_in)) && f1 != f0; ++it) {
        const double x2 = x1 - f1 * (x1 - x0) / (f1 - f0);
        x0 = x1, f0 = f1, x1 = x2, f1 = stage_input(s, w_in, x1, c) - t_in;
    }
    return x1;
}

}  // namespace hes
