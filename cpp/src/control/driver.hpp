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
//
// The full-load fallback (any driver may call it): first the gear, then the speed in it.
//   carrying_gear()        the gear that can carry the step's demand over the next seconds
//                          (the highest end speed with the engine's inertia left out);
//   reduce_speed_in_gear() the highest end speed that gear delivers this step.
// Choosing the gear by the highest end speed reachable in one step instead made a climb near full
// load hunt between two gears: a downshift's engine speed rise costs a quarter of the lower gear's
// power as engine-inertia power within that one step, so the lower gear lost every comparison it
// would have won a step later (docs/model.md, "Full-load fallback").
#pragma once

#include <algorithm>

#include "../powertrain/step.hpp"
#include "step_input.hpp"

namespace hes {

// Whether the engine in this point is within its limits with its own inertia left out.
inline bool within_limits_without_inertia(const OperatingPoint& q, double w_max) {
    return q.clutch != kClutchOpen && q.engine_speed <= w_max * (1 + 1e-12) &&
           q.engine_torque - q.p[kEngineInertia] / q.engine_speed <= q.full_load * (1 + 1e-12);
}

// The gear for a step the engine cannot deliver: the gear that reaches the highest end speed (up
// to the wished v1) with the engine's own inertia left out -- the speed change a shift brings is a
// one-step transient, not what the gear can sustain over the next seconds. Ties go to `current`,
// then to the higher gear. Returns 0 when no gear turns at all.
inline int carrying_gear(Powertrain& pt, const StepInput& in, double v1, int current, OperatingPoint& q) {
    constexpr int kIterations = 30;
    const int n = pt.gears();
    const double w_max = pt.prepared().vehicle->engine.max_speed;
    int best = 0;
    double best_reach = -1;
    auto ok = [&](double v, int g) {
        pt.solve_into(q, in.v0, v, in.dt, *in.grade, g);
        return within_limits_without_inertia(q, w_max);
    };
    auto consider = [&](int g) {
        double reach;
        if (ok(v1, g)) {
            reach = v1;
        } else {  // lo = 0 taken as reachable (braking): what counts is how far up the gear goes
            double lo = 0, hi = v1;
            for (int it = 0; it < kIterations; ++it) {
                const double mid = 0.5 * (lo + hi);
                if (ok(mid, g)) lo = mid;
                else hi = mid;
            }
            reach = lo;
        }
        if (reach > best_reach + 1e-9) best = g, best_reach = reach;
    };
    if (current >= 1 && current <= n) consider(current);
    for (int g = n; g >= 1; --g)
        if (g != current) consider(g);
    return best;
}

// The highest end speed in [0, v1] that `gear` delivers this step (engine inertia as it will be),
// by bisection; false (v1 and op untouched) when not even the lowest does.
inline bool reduce_speed_in_gear(Powertrain& pt, const StepInput& in, int gear, double& v1, OperatingPoint& op) {
    constexpr int kSpeedSearchIterations = 40;
    OperatingPoint q;
    double lo = 0, hi = v1;
    pt.solve_into(q, in.v0, lo, in.dt, *in.grade, gear);
    if (!q.feasible) return false;
    OperatingPoint at_lo = q;
    for (int it = 0; it < kSpeedSearchIterations; ++it) {
        const double mid = 0.5 * (lo + hi);
        pt.solve_into(q, in.v0, mid, in.dt, *in.grade, gear);
        if (q.feasible) lo = mid, at_lo = q;
        else hi = mid;
    }
    v1 = lo;
    op = at_lo;
    return true;
}

// Follows the cycle's speed trace; when no gear can deliver the step: the carrying gear, then the
// highest end speed in it; failing that, the highest end speed any gear reaches, or rest.
class TraceFollower {
public:
    explicit TraceFollower(const Cycle& c) : c_(c) {}

    double target(const StepInput& in) const { return c_.speed_mps[in.k + 1]; }

    template <class Shift>
    OperatingPoint reduce_speed(Powertrain& pt, Shift& shift, const StepInput& in, int preferred_gear, double& v1) {
        OperatingPoint q;
        const int g = carrying_gear(pt, in, v1, preferred_gear, q);
        if (g != 0 && reduce_speed_in_gear(pt, in, g, v1, q)) return q;
        constexpr int kSpeedSearchIterations = 40;
        const double v0 = in.v0, dt = in.dt;
        const Slope& grade = *in.grade;
        double lo = 0, hi = v1;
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
