// Drivers: the end speed the vehicle aims at each step, and what it settles for when the
// powertrain cannot deliver it. Here the time-based trace follower with speed reduction; VECTO's
// distance-based driver with look-ahead is the second (vecto_driver.hpp, its own loop in
// simulate_distance.cpp). The simulation loops are templates over the strategy (no virtual
// call per step).
//
// A driver provides:
//   double target(const StepInput&) const;          // the wished end speed (m/s)
//   template <class Shift> OperatingPoint reduce_speed(Powertrain&, Shift&, const StepInput&,
//                                                      int preferred_gear, double& v1);
#pragma once

#include "../powertrain/step.hpp"
#include "step_input.hpp"

namespace hes {

// Follows the cycle's speed trace; when no gear can deliver the step, the highest end speed some
// gear can (bisection), or rest.
class TraceFollower {
public:
    explicit TraceFollower(const Cycle& c) : c_(c) {}

    double target(const StepInput& in) const { return c_.speed_mps[in.k + 1]; }

    template <class Shift>
    OperatingPoint reduce_speed(Powertrain& pt, Shift& shift, const StepInput& in, int preferred_gear, double& v1) {
        constexpr int kSpeedSearchIterations = 40;
        const double v0 = in.v0, dt = in.dt;
        const Slope& grade = *in.grade;
        double lo = 0, hi = v1;
        OperatingPoint q;
        int g_lo = shift.feasible_gear(pt, v0, lo, dt, grade, preferred_gear, q);
        OperatingPoint at_lo = q;
        for (int it = 0; it < kSpeedSearchIterations && g_lo != 0; ++it) {
            const double mid = 0.5 * (lo + hi);
            const int gm = shift.feasible_gear(pt, v0, mid, dt, grade, g_lo, q);
            if (gm != 0) lo = mid, g_lo = gm, at_lo = q;
            else hi = mid;
        }
        v1 = lo;
        if (g_lo == 0) v1 = 0;  // stuck at rest
        return g_lo == 0 ? pt.standstill() : at_lo;
    }

private:
    const Cycle& c_;
};

}  // namespace hes
