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
#include <cmath>
#include <limits>
#include <vector>

#include "../powertrain/step.hpp"
#include "boundary.hpp"
#include "step_input.hpp"

namespace hes {

// Whether `gear` carries the step from v0 to v1 with the engine's own inertia left out: the
// point solved without the inertia torque (into q) is within full load and maximum speed, the
// clutch closed or slipping. Leaving the inertia out of the solve (not subtracting it from a
// solved point's torque) matters where the engine runs down fast: with the inertia the point
// motors on the drag curve, and "drag torque minus inertia torque" is no demand of the wheels.
inline bool carries_without_inertia(Powertrain& pt, const StepInput& in, double v1, int gear, OperatingPoint& q) {
    pt.solve_into(q, in.v0, v1, in.dt, *in.grade, gear, /*engine_inertia=*/false);
    return q.clutch != kClutchOpen && q.feasible;
}

// The end speed of this step the vehicle reaches rolling with no traction (the road loads at
// the start speed, the vehicle's mass alone: a little lower than it rolls to, so every gear
// whose engine speed range covers it needs no traction there). 0 when it would stop.
inline double rolling_floor(Powertrain& pt, const StepInput& in) {
    OperatingPoint r;
    pt.solve_into(r, in.v0, in.v0, in.dt, *in.grade, 0);
    const double resisting_n = -(r.p[kTractionShortfall] + r.p[kBrake]) / in.v0;  // > 0 uphill
    if (resisting_n <= 0) return in.v0;
    return std::max(0.0, in.v0 - resisting_n / pt.prepared().road.mass_kg * in.dt);
}

// The gear for a step the engine cannot deliver: the gear that reaches the highest end speed (up
// to the wished v1) with the engine's own inertia left out -- the speed change a shift brings is a
// one-step transient, not what the gear can sustain over the next seconds. A gear's reach is
// sought between a speed it is known to carry and v1: the present speed (or the wished one, if
// lower), else the speed the vehicle rolls to with no traction; a gear that carries neither (its
// engine would over-speed there, or fall below idle with the clutch open) would need the brakes to
// fit and is taken only when no gear qualifies (then from rest upwards, as before). Ties go to
// `current`, then to the higher gear. Returns 0 when no gear turns at all.
inline int carrying_gear(Powertrain& pt, const StepInput& in, double v1, int current, OperatingPoint& q) {
    constexpr int kIterations = 30;
    const int n = pt.gears();
    double v_floor = -1;  // rolling_floor(), computed when a gear needs it
    auto reach_from = [&](int g, double lo, double hi) {
        for (int it = 0; it < kIterations; ++it) {
            const double mid = 0.5 * (lo + hi);
            if (carries_without_inertia(pt, in, mid, g, q)) lo = mid;
            else hi = mid;
        }
        return lo;
    };
    // The gear's reach from a speed it carries; -1 where it carries neither v1, the present speed
    // nor the rolling floor.
    auto reach = [&](int g) {
        if (carries_without_inertia(pt, in, v1, g, q)) return v1;
        if (!(in.v0 > 0)) return -1.0;
        if (v1 > in.v0 && carries_without_inertia(pt, in, in.v0, g, q)) return reach_from(g, in.v0, v1);
        const double v_hold = std::min(in.v0, v1);
        if (v_floor < 0) v_floor = rolling_floor(pt, in);
        if (v_floor < v_hold && (v_floor <= 0 || carries_without_inertia(pt, in, v_floor, g, q)))
            return reach_from(g, v_floor, v_hold);
        return -1.0;
    };
    auto choose = [&](auto&& reach_of) {
        int best = 0;
        double best_reach = -1;
        auto consider = [&](int g) {
            const double r = reach_of(g);
            if (r >= 0 && r > best_reach + 1e-9) best = g, best_reach = r;
        };
        if (current >= 1 && current <= n) consider(current);
        for (int g = n; g >= 1; --g)
            if (g != current) consider(g);
        return best;
    };
    const int g = choose(reach);
    if (g != 0) return g;
    // No gear carries a speed it can reach without braking (or the vehicle drives off from rest):
    // the reach from rest, lo = 0 taken as reachable.
    return choose([&](int h) { return reach_from(h, 0.0, v1); });
}

// The margin of a point to the engine's limits for the full-load searches: engine torque above
// full load (N m), negative exactly where the point is feasible (a point over the speed limit
// counts as just beyond).
inline double full_load_margin(const OperatingPoint& q) {
    const double m = q.engine_torque - q.full_load * (1 + 1e-12);
    return q.feasible ? std::min(m, -1e-12) : std::max(m, 1e-12);
}

// What a full-load ride's search ended on: the wished end speed was deliverable as it is, a lower
// one was found, or not even the lowest end speed is.
enum class FullLoadRide { AtWish, Reduced, Undeliverable };

// The search of both drivers' reduce_speed_in_gear: the highest end speed in [lo, v1] at which the
// point solve(x, q) ends up within full load. `op_at_v1`: op already holds the (infeasible) point
// at v1, else it is solved first (and kept when feasible). `first_point`: where the search starts
// (NaN: just below v1). v1 and op get the answer unless Undeliverable.
template <class Solve>
FullLoadRide highest_deliverable_speed(Solve&& solve, double lo, double& v1, OperatingPoint& op, bool op_at_v1,
                                       double first_point) {
    OperatingPoint q, at_lo;
    if (!op_at_v1) {
        solve(v1, q);
        if (q.feasible) {
            op = q;
            return FullLoadRide::AtWish;
        }
    }
    const double f_hi = full_load_margin(op_at_v1 ? op : q);
    BoundarySearch s;
    s.margin_tol = 1e-4;
    s.first_point = first_point;
    // The point at rest at the step's end (the most feasible: least torque, least speed) is solved
    // only where the search needs it or finds nothing feasible above it.
    bool found = false;
    const double v = find_boundary(
        [&](double x) {
            solve(x, q);
            const double f = full_load_margin(q);
            if (f < 0) at_lo = q, found = true;
            return f;
        },
        lo, std::numeric_limits<double>::quiet_NaN(), v1, f_hi, s);
    if (!found) {
        solve(lo, q);
        if (!q.feasible) return FullLoadRide::Undeliverable;
        v1 = lo, op = q;
        return FullLoadRide::Reduced;
    }
    v1 = v, op = at_lo;
    return FullLoadRide::Reduced;
}

// The highest end speed in [0, v1] that `gear` delivers this step (engine inertia as it will be);
// false (v1 and op untouched) when not even the lowest (0) does. `op_at_v1`: op already holds the
// point at v1 in `gear` (the caller solved it), else it is solved here. The search (boundary.hpp)
// ends on a feasible point within 1e-4 N m of full load or 1e-9 m/s of the limit: 1e-4 N m is
// 5e-8 of a truck engine's full load and, at the 600-15,000 N m per m/s a step's end speed costs
// at the engine, under 2e-7 m/s; 1e-9 m/s of end speed is half a nanometre over a 0.5 s step. The
// 40-step bisection it replaces went to 2e-11 m/s of the speed in 41 solves; this takes about four.
// `a_guess`: an acceleration the answer is likely near (the previous full-load step's in the same
// gear, on a climb), where the search starts instead of just below v1; NaN for none.
inline bool reduce_speed_in_gear(Powertrain& pt, const StepInput& in, int gear, double& v1, OperatingPoint& op,
                                 bool op_at_v1 = false, double a_guess = std::numeric_limits<double>::quiet_NaN()) {
    const auto solve = [&](double x, OperatingPoint& q) { pt.solve_into(q, in.v0, x, in.dt, *in.grade, gear); };
    const double first_point = a_guess == a_guess ? in.v0 + a_guess * in.dt : std::numeric_limits<double>::quiet_NaN();
    return highest_deliverable_speed(solve, 0.0, v1, op, op_at_v1, first_point) != FullLoadRide::Undeliverable;
}

// Follows the cycle's speed trace; when no gear can deliver the step: the carrying gear, then the
// highest end speed in it; failing that, the highest end speed any gear reaches, or rest.
class TraceFollower {
public:
    explicit TraceFollower(const Cycle& c, bool by_distance = false) : c_(c), by_distance_(by_distance) {
        if (!by_distance_) return;
        const std::size_t n = c_.samples();
        x_trace_.assign(n, 0.0);
        next_rest_.assign(n, n);
        for (std::size_t k = 0; k + 1 < n; ++k)
            x_trace_[k + 1] = x_trace_[k] + 0.5 * (c_.speed_mps[k] + c_.speed_mps[k + 1]) * (c_.time_s[k + 1] - c_.time_s[k]);
        for (std::size_t k = n; k-- > 0;) next_rest_[k] = c_.speed_mps[k] <= 0 ? k : (k + 1 < n ? next_rest_[k + 1] : n);
    }

    // The wished end speed of step k: the trace's at the step's end. Following by distance (a
    // trace recorded on a road, as VECTO's distance-based runs): where the vehicle has fallen
    // behind, the trace's speed dt after the time it was where the vehicle is, and 0 if the trace
    // came to rest within that dt; once the vehicle is at rest where the trace rested, the two are
    // back in step (it drives off when the trace does).
    double target(const StepInput& in) { return by_distance_ ? target_by_distance(in) : c_.speed_mps[in.k + 1]; }

    // The end speed the driver wishes for step k, for a shift strategy's decision. A trace step
    // that the vehicle rolls through with the clutch open (in neutral it needs neither traction
    // nor brakes: the trace's own traction interruption, as recorded from a vehicle that shifted
    // there) tells nothing about what the driver wanted: the wish is then the trace's acceleration
    // of the nearest step around it that is not such a roll, from the vehicle's own speed.
    // Elsewhere the wish is the trace itself.
    double wished_speed(Powertrain& pt, const StepInput& in, double v1) const {
        // The trace's stretch this step follows: [t0, t0 + dt], or by distance [tau, tau + dt].
        const double ta = by_distance_ ? tau_ : in.t0;
        const double va = by_distance_ ? speed_at(ta) : c_.speed_mps[in.k];
        const double vb = by_distance_ ? target_ : c_.speed_mps[in.k + 1];
        if (!rolls(pt, in, va, vb, in.dt)) return v1;
        // The nearest trace steps before and after that are not rolls; the larger acceleration.
        const std::size_t n = c_.steps();
        std::size_t i = by_distance_ ? step_at(ta) : in.k, j = i;
        while (i > 0 && step_rolls(pt, in, i)) --i;
        while (j + 1 < n && step_rolls(pt, in, j)) ++j;
        const double a = std::max(step_acceleration(i), step_acceleration(j));
        return std::max(0.0, in.v0 + a * in.dt);
    }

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
    double target_by_distance(const StepInput& in) {
        if (in.k > 0) x_ += 0.5 * (v_prev_ + in.v0) * (c_.time_s[in.k] - c_.time_s[in.k - 1]);
        v_prev_ = in.v0;
        const std::size_t k = in.k;
        double tau = trace_time(k);
        if (tau < in.t0 && in.v0 <= 0 && rests_within(tau, in.t0 + in.dt)) {
            offset_ = x_trace_[k] - x_;  // stopped where the trace stopped (a little short of it)
            tau = in.t0;
        }
        tau_ = tau;
        if (tau >= in.t0) return target_ = c_.speed_mps[k + 1];
        if (rests_within(tau, tau + in.dt)) return target_ = 0.0;
        return target_ = speed_at(tau + in.dt);
    }

    // The trace time the vehicle's position belongs to: the step's start time when the vehicle is
    // on the trace or ahead (within a micrometre), else the time the trace was where the vehicle is.
    double trace_time(std::size_t k) {
        const double t0 = c_.time_s[k], x = x_ + offset_;
        if (x >= x_trace_[k] - 1e-6) return t0;
        const std::size_t n = c_.samples();
        while (cursor_ + 1 < n && x_trace_[cursor_ + 1] <= x) ++cursor_;
        const std::size_t i = cursor_;
        if (i + 1 >= n) return t0;
        const double dx = x - x_trace_[i];
        // Within the trace's step (constant acceleration): the time at which it covered dx.
        const double h = c_.time_s[i + 1] - c_.time_s[i], v0 = c_.speed_mps[i], a = (c_.speed_mps[i + 1] - v0) / h;
        double s;
        if (std::abs(a) * h < 1e-9 * std::max(1.0, v0)) s = v0 > 0 ? dx / v0 : 0.0;
        else s = 2 * dx / (v0 + std::sqrt(std::max(0.0, v0 * v0 + 2 * a * dx)));
        return std::min(t0, c_.time_s[i] + std::clamp(s, 0.0, h));
    }
    // Whether the trace is at rest at some sample in (t_from, t_to].
    bool rests_within(double t_from, double t_to) const {
        const std::size_t n = c_.samples();
        std::size_t j = std::min(cursor_, n - 1);
        while (j > 0 && c_.time_s[j] > t_from) --j;
        while (j < n && c_.time_s[j] <= t_from) ++j;
        if (j >= n) return false;
        const std::size_t r = next_rest_[j];
        return r < n && c_.time_s[r] <= t_to;
    }
    // The trace's speed at time t, linear within its steps.
    double speed_at(double t) const {
        const std::size_t n = c_.samples();
        const std::size_t j = sample_at(t, n);
        if (j + 1 >= n) return c_.speed_mps[n - 1];
        const double f = (t - c_.time_s[j]) / (c_.time_s[j + 1] - c_.time_s[j]);
        return c_.speed_mps[j] + f * (c_.speed_mps[j + 1] - c_.speed_mps[j]);
    }

    // Whether the trace from va to vb over dt is a roll: in neutral the wheels need neither
    // traction nor brakes beyond kRollToleranceMps2 times mass and mean speed.
    static bool rolls(Powertrain& pt, const StepInput& in, double va, double vb, double dt) {
        if (!(vb < va) || vb <= 0 || dt <= 0) return false;
        OperatingPoint q;
        pt.solve_into(q, va, vb, dt, *in.grade, 0);
        const double tol = kRollToleranceMps2 * pt.prepared().road.mass_kg * 0.5 * (va + vb);
        return std::abs(q.p[kBrake]) + std::abs(q.p[kTractionShortfall]) <= tol;
    }
    bool step_rolls(Powertrain& pt, const StepInput& in, std::size_t j) const {
        return rolls(pt, in, c_.speed_mps[j], c_.speed_mps[j + 1], c_.time_s[j + 1] - c_.time_s[j]);
    }
    double step_acceleration(std::size_t j) const {
        return (c_.speed_mps[j + 1] - c_.speed_mps[j]) / (c_.time_s[j + 1] - c_.time_s[j]);
    }
    // The trace step containing time t.
    std::size_t step_at(double t) const { return sample_at(t, c_.steps()); }
    // The last of the first n samples at or before time t (the first if none), walked from the cursor.
    std::size_t sample_at(double t, std::size_t n) const {
        std::size_t j = std::min(cursor_, n - 1);
        while (j > 0 && c_.time_s[j] > t) --j;
        while (j + 1 < n && c_.time_s[j + 1] <= t) ++j;
        return j;
    }
    static constexpr double kRollToleranceMps2 = 0.005;

    const Cycle& c_;
    bool by_distance_ = false;
    std::vector<double> x_trace_;  // the trace's distance at each sample
    std::vector<std::size_t> next_rest_;  // the first sample at or after each where the trace is at rest
    double x_ = 0, offset_ = 0, v_prev_ = 0, tau_ = 0, target_ = 0;
    std::size_t cursor_ = 0;
};

}  // namespace hes
