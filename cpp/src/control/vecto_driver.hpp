// VECTO's driver on a distance-based cycle (vecto-model-notes section 6), the second driver
// beside the time-based TraceFollower. It decides each step's length in distance (0.5 s of
// travel at the start speed, 1 m to drive off, cut to land on cycle rows and on the start of
// look-ahead actions) and the end speed it aims at: accelerate towards the target within the
// .vacc limits, coast (engine on its drag curve) or brake ahead of a lower target, coast up to
// target + 5 km/h downhill (overspeed), halt at stops for their duration. When the engine cannot
// deliver the wished speed, reduce_speed finds the full-load end speed over the same distance.
//
// The loop (cpp/src/simulate_distance.cpp) asks plan() for a step, lets the shift strategy solve
// it (the Shift concept of shift_strategy.hpp, unchanged: a strategy calls reduce_speed when no
// gear can deliver), then asks settle() whether the solved point calls for coasting instead.
// For a VECTO shift strategy: step_distance() is the step's fixed distance, so a step's dt
// follows from its end speed as dt = 2 ds / (v0 + v1); roll() is the end speed with the clutch
// open (gearbox output power 0) over that distance.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

#include "hes/distance_cycle.hpp"
#include "../powertrain/step.hpp"
#include "boundary.hpp"
#include "driver.hpp"
#include "step_input.hpp"

namespace hes {

enum class DriverAction : int { Halt = 0, Accelerate = 1, Coast = 2, Brake = 3, Roll = 4 };

struct DriverStep {
    DriverAction action = DriverAction::Accelerate;
    double ds = 0;         // step length (m); 0 for a halt
    double dt = 0;         // halt duration (s); else derived from ds and the end speed
    double v1 = 0;         // wished end speed
    double target = 0;     // the cycle's target speed at the step (for the step table)
    double v_max = 0;      // highest end speed allowed (target, or target + 5 km/h with overspeed)
    double grade = 0;      // rise over run over [s, s + ds]
    bool overspeed = false;
    bool done = false;     // the cycle is finished
};

class VectoDriver {
public:
    // Declaration parameters (notes 6): look-ahead coasting from 50 km/h at 0.5 m/s2, overspeed
    // +5 km/h downhill above 50 km/h, 0.5 s steps, 1 m drive-off.
    static constexpr double kLacMinSpeed = 50 / 3.6, kLacDeceleration = 0.5, kLookAheadFactor = 1.2;
    static constexpr double kOverspeed = 5 / 3.6, kOverspeedMinTarget = 50 / 3.6;
    static constexpr double kStepTime = 0.5, kDriveOffDistance = 1.0, kMinStep = 0.25, kBrakeMargin = 0.1;
    static constexpr double kCoastEndSpeed = 5 / 3.6;

    // kinematic: no powertrain (the time trace of a distance cycle): no coasting, no overspeed.
    VectoDriver(const DistanceCycle& c, const AccelerationLimits& a, bool kinematic = false)
        : c_(c), a_(a), kinematic_(kinematic) {
        halt_pending_ = c_.stop_s[0] > 0;
        // For the look-ahead: from each row, the first row at or after it where the target changes.
        const std::size_t n = c_.rows();
        next_change_.assign(n + 1, n);
        for (std::size_t j = n; j-- > 1;) next_change_[j] = c_.approach_mps[j] == c_.speed_mps[j - 1] ? next_change_[j + 1] : j;
    }

    double step_distance() const { return ds_; }

    // The next step from position s at speed v.
    DriverStep plan(double s, double v) {
        DriverStep st;
        const std::size_t n = c_.rows();
        while (row_ + 1 < n && s >= c_.distance_m[row_ + 1] - kEps) {
            ++row_;
            halt_pending_ = c_.stop_s[row_] > 0;
            halt_phase_ = 0;
            if (mode_row_ == row_) mode_row_ = kNone;
        }
        // Halt: a stop longer than 1.5 s runs as 0.5 s + (stop - 1 s) + 0.5 s (notes 6.4).
        if (halt_pending_ && v <= 0) {
            const double stop = c_.stop_s[row_];
            st.action = DriverAction::Halt;
            st.v1 = 0, st.target = 0, st.v_max = 0;
            st.grade = segment_grade(s, 1.0);
            if (stop > 1.5) {
                st.dt = halt_phase_ == 1 ? stop - 1.0 : 0.5;
                if (++halt_phase_ == 3) halt_pending_ = false;
            } else {
                st.dt = stop;
                halt_pending_ = false;
            }
            ds_ = 0;
            return st;
        }
        if (row_ + 1 >= n || s >= c_.length_m() - kEps) {
            st.done = true;
            return st;
        }
        const double target = c_.speed_mps[row_];
        // The next row where the target changes or the vehicle stops (a row that changes only
        // the gradient does not end a step: the step's gradient comes from the altitude).
        if (event_ <= row_) {
            event_ = row_ + 1;
            while (event_ + 1 < n && c_.stop_s[event_] == 0 && c_.speed_mps[event_] == target && c_.approach_mps[event_] == target)
                ++event_;
        }
        const double s_next = c_.distance_m[event_];
        double ds = v > 0 ? std::max(kStepTime * v, 2 * kMinStep) : kDriveOffDistance;
        // Land on the next row; a small leftover is taken into this step.
        if (s + ds > s_next - 2 * kMinStep) ds = s_next - s;
        st.target = target;

        // A stretch with a 0 km/h target that ends at a stop (Municipal Utility's stops that follow
        // stops): the cycle gives it no speed, and holding 0 would never reach the stop. Drive it at
        // the .vacc acceleration as long as the .vacc deceleration can still stop at the row, then
        // brake onto it (the look-ahead skips rows whose target does not change, so it would not).
        if (mode_row_ == kNone && target <= 0 && approach(event_) <= 0 && s_next - s > kEps) {
            const double to_go = s_next - s;
            if (to_go <= ds + 2 * kMinStep && v > 0) {
                ds = to_go;
                st.v1 = 0;
            } else {
                st.v1 = creep_towards_stop(v, to_go, ds);
            }
            st.action = st.v1 < v ? DriverAction::Brake : DriverAction::Accelerate;
            st.v_max = std::max(st.v1, target);
            st.ds = ds;
            st.grade = segment_grade(s, ds);
            ds_ = ds;
            return st;
        }

        // Look-ahead: the nearest start of a coasting or braking action towards a lower target.
        if (mode_row_ == kNone && v > 0) {
            const double window = std::max(kLookAheadFactor * v * v / (2 * kLacDeceleration), ds);
            double best = 1e300;
            std::size_t best_row = kNone;
            bool best_coast = false;
            // Rows where the target does not change are skipped (distances only grow, so a skipped
            // row beyond the window means every later one is beyond it too).
            for (std::size_t j = next_change_[row_ + 1]; j < n && c_.distance_m[j] - s <= window; j = next_change_[j + 1]) {
                const double vn = approach(j);
                if (vn >= v) continue;
                const bool coast = !kinematic_ && v >= kLacMinSpeed;
                const double start = coast ? c_.distance_m[j] - (v * v - vn * vn) / (2 * kLacDeceleration)
                                           : brake_start(j, v);
                if (start < best) best = start, best_row = j, best_coast = coast;
            }
            if (best_row != kNone) {
                if (best <= s + kMinStep) {
                    mode_row_ = best_row, mode_coast_ = best_coast;
                } else if (s + ds > best - kMinStep) {
                    ds = best - s;  // land on the action's start
                }
            }
        }

        if (mode_row_ != kNone) {
            const std::size_t j = mode_row_;
            const double vn = approach(j), sj = c_.distance_m[j];
            const double to_go = sj - s;
            if (v <= vn + 1e-9) {
                // Slowed down in time: hold the lower target until its row.
                st.action = DriverAction::Accelerate;
                if (v <= 0 && vn <= 0 && to_go > kEps) {
                    // At rest short of the stop (a steep climb took the speed in a traction
                    // interruption): drive on; the brake phase then lands on the row. Holding 0
                    // there would never reach the stop.
                    st.v1 = creep_towards_stop(v, to_go, ds);
                } else {
                    st.v1 = accelerate(v, vn, ds);
                }
            } else if (mode_coast_ && v >= kCoastEndSpeed && s < brake_start(j, v) - kMinStep) {
                // Coast phase, until braking with the .vacc deceleration must begin.
                const double b = brake_start(j, v);
                if (s + ds > b - kMinStep) ds = b - s;
                st.action = DriverAction::Coast;
                st.v1 = std::sqrt(std::max(0.0, v * v - 2 * kLacDeceleration * ds));  // refined by settle()
            } else {
                // Brake phase: the deceleration that reaches vn exactly at the row, at most the
                // limit (the stronger of dec(v) and dec(v_end), notes 6.1 Brake). Started where the
                // .vacc braking distance says, this follows the limit curve down to vn.
                if (to_go <= ds + 2 * kMinStep || to_go <= 2 * kMinStep) {
                    ds = to_go;
                    st.v1 = vn;
                } else {
                    const double need = (vn * vn - v * v) / (2 * to_go);
                    const double v_end = std::sqrt(std::max(0.0, v * v + 2 * a_.dec(v) * ds));
                    const double a = std::max(need, std::min(a_.dec(v), a_.dec(v_end)));
                    st.v1 = std::sqrt(std::max(0.0, v * v + 2 * a * ds));
                }
                st.action = DriverAction::Brake;
            }
            st.v_max = std::max(st.v1, target);
        } else {
            st.action = DriverAction::Accelerate;
            st.v1 = accelerate(v, target, ds);
        }
        st.ds = ds;
        st.grade = segment_grade(s, ds);
        st.overspeed = !kinematic_ && st.action == DriverAction::Accelerate && st.grade < 0 && target > kOverspeedMinTarget;
        if (st.action == DriverAction::Accelerate) st.v_max = st.overspeed ? target + kOverspeed : std::max(st.v1, target);
        ds_ = ds;
        return st;
    }

    // After the shift strategy solved the wished point in its gear: coasting where the action is
    // Coast, or where the engine would motor and the brakes hold the target while overspeed is
    // allowed (coast up to target + 5 km/h, then brake to hold it). May change v1 and op.
    void settle(Powertrain& pt, const DriverStep& st, const StepInput& in, double& v1, OperatingPoint& op) {
        if (op.gear <= 0 || op.clutch == kClutchOpen) return;
        const bool underload = op.fuel_cut && op.p[kBrake] > 0;
        if (st.action == DriverAction::Coast) {
            // Engine on drag; deceleration at most the LAC 0.5 m/s2, acceleration at most acc(v).
            const double lo = std::sqrt(std::max(0.0, in.v0 * in.v0 - 2 * kLacDeceleration * st.ds));
            const double hi = std::min(accelerate(in.v0, 1e3, st.ds), std::max(st.v_max, lo));
            // The strategy solved the planned end speed, which is lo, in this gear over this
            // distance: that point is the lower bound (no second solve of it).
            const bool solved_lo = v1 == lo && v1 == st.v1;
            coast(pt, in, op.gear, lo, hi, v1, op, solved_lo ? &op : nullptr);
        } else if (st.action == DriverAction::Accelerate && st.overspeed && underload) {
            // The solved point (brakes holding v1) is the lower bound: no solve for it.
            coast(pt, in, op.gear, v1, std::max(v1, std::min(st.v_max, accelerate(in.v0, 1e3, st.ds))), v1, op, &op);
        }
    }

    // Full-load acceleration: the highest end speed over this step's distance that some gear can
    // deliver (Shift concept: called by the strategy when no gear can deliver the wished v1). In
    // one gear the excess torque over full load is a smooth function of the end speed: regula
    // falsi on it, gear by gear from the preferred one down (and up) while the reachable speed
    // grows; where no gear brackets a solution, a bisection over the speed with the strategy's
    // nearest feasible gear.
    template <class Shift>
    OperatingPoint reduce_speed(Powertrain& pt, Shift& shift, const StepInput& in, int preferred_gear, double& v1) {
        const double v0 = in.v0, ds = ds_, wished = v1;
        const Slope& grade = *in.grade;
        auto dt_of = [&](double v_end) { return 2 * ds / std::max(v0 + v_end, 1e-6); };
        OperatingPoint q, best;
        double best_v = -1;
        if (preferred_gear > 0) {
            // From the preferred gear towards the engine's rated speed (most power), while the
            // reachable end speed grows.
            const Engine& eng = pt.prepared().vehicle->engine;
            const double rated = eng.rated_speed;
            best_v = full_load_speed(pt, in, preferred_gear, wished, best);
            int g = preferred_gear;
            // A lower gear is tried only where its engine speed (from the ratios) offers more
            // full-load power than the found point has.
            std::size_t cursor = 0;
            auto more_power = [&](int h) {
                if (best_v < 0) return true;
                const double w = best.engine_speed * pt.prepared().gears[h - 1].ratio / pt.prepared().gears[best.gear - 1].ratio;
                return w <= eng.max_speed && eng.full_load_torque(w, cursor) * w > best.full_load * best.engine_speed;
            };
            if (best_v >= 0 && best.engine_speed < rated && v0 > 0 && !holds(pt, in, preferred_gear, v0)) {
                // Below rated speed in a gear that cannot even hold the present speed at full load
                // (a climb it slows on): a lower gear is judged by what it sustains, its reach
                // with the engine's inertia left out, and taken while that grows; then the ride in
                // it this step, the run-up included. Judged by the one step, the lower gear loses
                // by the downshift's engine run-up (about a quarter of its power for that step)
                // every time, and the vehicle stays in the higher gear at its lower steady speed
                // (the 12-speed test box climbing 5 % in 11th at 54 km/h where 10th holds 60.6).
                // Where the gear still gains speed at full load (an acceleration) it is kept: the
                // shift rules put it there. The HES rules do not take the higher gear back on the
                // engine's run-down (HesShiftRules: the retry's and the upshift's checks).
                int g_best = preferred_gear;
                double r_best = sustained_reach(pt, in, preferred_gear, wished);
                for (int h = g - 1; h >= 1 && more_power(h); --h) {
                    const double r = sustained_reach(pt, in, h, wished);
                    if (!(r > r_best)) break;
                    g_best = h, r_best = r;
                }
                if (g_best != preferred_gear) {
                    const double v = full_load_speed(pt, in, g_best, wished, q);
                    if (v >= 0) best_v = v, best = q;
                }
            } else if (best_v < 0 || best.engine_speed < rated) {
                for (int h = g - 1; h >= 1 && more_power(h); --h) {
                    const double v = full_load_speed(pt, in, h, wished, q);
                    if (v <= best_v && best_v >= 0) break;
                    if (v > best_v) best_v = v, best = q;
                    if (v >= 0 && q.engine_speed >= rated) break;
                }
            }
            if (best_v >= 0 && best.gear == preferred_gear && best.engine_speed > rated) {
                for (int h = g + 1; h <= pt.gears(); ++h) {
                    double v = full_load_speed(pt, in, h, wished, q);
                    if (v < 0) {
                        // -1 also where h delivers the wish this step (the HES rules' retry and
                        // upshift leave that to this fallback where h delivers it only on the
                        // engine's run-down): then the wish, if h holds it.
                        solve_over_step(pt, in, wished, h, q);
                        if (q.feasible && q.clutch != kClutchOpen) v = wished;
                    }
                    if (v <= best_v) break;
                    // A higher gear reaches more this one step partly on the power its engine
                    // gives back running down to the new gear's speed, which lasts that step only.
                    // Taken only where it can also hold the speed it reaches; one that cannot
                    // would ride full load down to its downshift speed and shift back (a hunt).
                    if (v0 > 0 && !holds(pt, in, h, v)) break;
                    best_v = v, best = q;
                    if (q.engine_speed <= rated) break;
                }
            }
        }
        if (best_v >= 0) {
            v1 = best_v;
            pt.set_step_dt(dt_of(v1));
            return best;
        }
        double lo = v0 > 0 ? 0.0 : 0.05, hi = wished;  // the lowest: stopping within the step, or a crawl
        pt.set_step_dt(dt_of(lo));
        OperatingPoint at_lo;
        int g_lo = shift.feasible_gear(pt, v0, lo, dt_of(lo), grade, std::max(preferred_gear, 1), q);
        at_lo = q;
        for (int it = 0; it < 40 && g_lo != 0 && hi - lo > 1e-7; ++it) {
            const double mid = 0.5 * (lo + hi);
            pt.set_step_dt(dt_of(mid));
            const int gm = shift.feasible_gear(pt, v0, mid, dt_of(mid), grade, g_lo, q);
            if (gm != 0) lo = mid, g_lo = gm, at_lo = q;
            else hi = mid;
        }
        v1 = g_lo == 0 ? 0.0 : lo;
        pt.set_step_dt(dt_of(v1));
        return g_lo == 0 ? pt.standstill() : at_lo;
    }

    // Rolling with the clutch open: the end speed over this step's distance at which the gearbox
    // output power is 0 (the brakes take any surplus above v_max).
    OperatingPoint roll(Powertrain& pt, const StepInput& in, double v_max, double& v1) {
        const double v0 = in.v0;
        auto solve = [&](double v_end, OperatingPoint& op) { solve_over_step(pt, in, v_end, 0, op); };
        // In neutral the surplus goes to the brakes, a deficit to traction_shortfall: roll where both vanish.
        double lo = 0, hi = std::max(v_max, v0) + 5;
        OperatingPoint op;
        for (int it = 0; it < 50 && hi - lo > 1e-7; ++it) {
            const double mid = 0.5 * (lo + hi);
            solve(mid, op);
            if (op.p[kBrake] > 0) lo = mid;  // could roll faster
            else hi = mid;
        }
        v1 = std::min(lo, v_max);
        solve(v1, op);
        return op;
    }

    // The highest end speed up to v1 that `gear` delivers over this step's distance (engine
    // inertia included): the full-load ride of a shift strategy that keeps its gear (VECTO's,
    // notes 6.5), solved as every other point of this driver is, with dt = 2 ds / (v0 + v1). A
    // strategy that searched the end speed with the step's time fixed would drive a point whose
    // acceleration is not the step's (the recorded step is longer when it ends slower). false
    // (v1 and op untouched) when not even the lowest end speed is deliverable. `op_at_v1`: op
    // holds the (infeasible) point at v1 in `gear` over this step's distance, else it is solved.
    // One bracketed search (boundary.hpp) over [0, v1] from rest (or a crawl when starting from
    // rest), started at the previous full-load step's acceleration in the same gear; it ends on a
    // feasible point within 1e-4 N m of full load or 1e-9 m/s of the limit (the search both drivers
    // share: driver.hpp's highest_deliverable_speed).
    bool reduce_speed_in_gear(Powertrain& pt, const StepInput& in, int gear, double& v1, OperatingPoint& op, bool op_at_v1 = false) {
        const double v0 = in.v0;
        const auto solve = [&](double x, OperatingPoint& q) { solve_over_step(pt, in, x, gear, q); };
        const double first_point = ride_gear_ == gear && ride_k_ + 1 == in.k
                                       ? std::sqrt(std::max(0.0, v0 * v0 + 2 * ride_a_ * ds_))
                                       : std::numeric_limits<double>::quiet_NaN();
        const FullLoadRide ride = highest_deliverable_speed(solve, v0 > 0 ? 0.0 : 0.05, v1, op, op_at_v1, first_point);
        if (ride == FullLoadRide::AtWish) return true;
        if (ride == FullLoadRide::Reduced) ride_gear_ = gear, ride_k_ = in.k, ride_a_ = (v1 * v1 - v0 * v0) / (2 * ds_);
        pt.set_step_dt(2 * ds_ / std::max(v0 + v1, 1e-6));
        return ride == FullLoadRide::Reduced;
    }

    std::size_t row() const { return row_; }

private:
    static constexpr std::size_t kNone = static_cast<std::size_t>(-1);
    static constexpr double kEps = 1e-7;

    // The speed the vehicle must have slowed to on reaching row j: 0 at a stop; a downhill row
    // with a target above 50 km/h may be passed 5 km/h faster (overspeed).
    double approach(std::size_t j) const {
        double vn = c_.approach_mps[j];
        if (!kinematic_ && vn > kOverspeedMinTarget && j + 1 < c_.rows() && c_.altitude_m[j + 1] < c_.altitude_m[j]) vn += kOverspeed;
        return vn;
    }

    // The point in `gear` that ends this step's fixed distance at v_end (dt = 2 ds / (v0 + v_end)).
    void solve_over_step(Powertrain& pt, const StepInput& in, double v_end, int gear, OperatingPoint& op,
                         bool engine_inertia = true) const {
        const double dt = 2 * ds_ / std::max(in.v0 + v_end, 1e-6);
        pt.set_step_dt(dt);
        pt.solve_into(op, in.v0, v_end, dt, *in.grade, gear, engine_inertia);
    }

    double brake_start(std::size_t j, double v) const {
        return c_.distance_m[j] - a_.braking_distance(v, approach(j)) - kBrakeMargin;
    }

    // Towards a stop `to_go` ahead with no target speed on the way: the end speed of a step of
    // (from rest, at most half the way) ds at the .vacc acceleration, up to the speed from which
    // the .vacc deceleration still stops in what is left.
    double creep_towards_stop(double v, double to_go, double& ds) const {
        if (v <= 0) ds = std::min(ds, 0.5 * to_go);
        return accelerate(v, std::sqrt(2 * std::abs(a_.dec(0.0)) * (to_go - ds)), ds);
    }

    // Towards `target` over ds within [dec(v), acc(v)] (notes 6.1 Accelerate).
    double accelerate(double v, double target, double ds) const {
        double a = (target * target - v * v) / (2 * ds);
        a = std::min(std::max(a, a_.dec(v)), a_.acc(v));
        return std::sqrt(std::max(0.0, v * v + 2 * a * ds));
    }

    double segment_grade(double s, double ds) {
        // A step starts where the last one ended: its altitude is known.
        const double h0 = s == end_s_ ? end_h_ : c_.altitude_at(s, hint_);
        const double h1 = c_.altitude_at(s + ds, hint_);
        end_s_ = s + ds, end_h_ = h1;
        if (ds > 0) return (h1 - h0) / ds;
        // At rest: the gradient of the row's segment.
        const std::size_t i = std::min(row_, c_.rows() - 2);
        return (c_.altitude_m[i + 1] - c_.altitude_m[i]) / (c_.distance_m[i + 1] - c_.distance_m[i]);
    }

    // Whether gear g, engaged, can hold speed v on this step's grade: the point at constant speed
    // v (over the step's distance) within full load and the engine's speed range, the clutch not
    // open. At a held speed the engine does not change speed, so its inertia plays no part: this
    // is what the gear sustains, not the one step of a shift into it.
    bool holds(Powertrain& pt, const StepInput& in, int g, double v) {
        OperatingPoint q;
        const StepInput at_v{in.k, in.t0, v, ds_ / v, in.grade};
        pt.set_step_dt(at_v.dt);
        return carries_without_inertia(pt, at_v, v, g, q);
    }

    // The end speed over this step at which gear g runs the engine exactly at full load (the
    // point in `out`), or -1 when g cannot deliver even braking at the limit, or can deliver
    // `wished` (then no full-load point lies below it).
    double full_load_speed(Powertrain& pt, const StepInput& in, int g, double wished, OperatingPoint& out,
                           bool engine_inertia = true) {
        const double v0 = in.v0, ds = ds_;
        auto excess = [&](double v_end, OperatingPoint& op) {
            solve_over_step(pt, in, v_end, g, op, engine_inertia);
            if (op.feasible) return std::min(op.engine_torque - op.full_load, -1e-9);
            return std::max(op.engine_torque - op.full_load, 1e-9);
        };
        const double lo_bound = std::sqrt(std::max(0.0, v0 * v0 + 2 * a_.dec(v0) * ds)), hi_bound = wished;
        if (!(hi_bound > lo_bound)) return -1;
        // Start where the last full-load step's acceleration would end, then secant steps (the
        // excess torque is nearly linear in the end speed) until the root is bracketed, then
        // regula falsi (Illinois) inside the bracket.
        const double guess = std::sqrt(std::max(0.0, v0 * v0 + 2 * last_full_load_a_ * ds));
        double xa = std::min(std::max(guess, lo_bound), hi_bound);
        OperatingPoint q;
        double fa = excess(xa, q);
        if (q.clutch == kClutchOpen) return -1;
        double best = -1;
        if (fa < 0) best = xa, out = q;
        double xb = fa < 0 ? std::min(xa + 0.01, hi_bound) : std::max(xa - 0.01, lo_bound);
        if (xb == xa) xb = fa < 0 ? xa - 0.01 : xa + 0.01;
        double fb = excess(xb, q);
        if (fb < 0 && xb > best) best = xb, out = q;
        double lo = 0, hi = 0, f_lo = 0, f_hi = 0;
        bool bracketed = false;
        for (int it = 0; it < 12 && !bracketed; ++it) {
            if ((fa < 0) != (fb < 0)) {
                bracketed = true;
                if (fa < 0) lo = xa, f_lo = fa, hi = xb, f_hi = fb;
                else lo = xb, f_lo = fb, hi = xa, f_hi = fa;
                break;
            }
            if (fb == fa) return best;
            double xc = xb - fb * (xb - xa) / (fb - fa);
            xc = std::min(std::max(xc, lo_bound), hi_bound);
            if (xc == xb) {
                // Pinned at a bound: the root lies beyond it.
                if (fb < 0 && xb == hi_bound) return -1;  // the wished speed is deliverable in g
                return best;
            }
            xa = xb, fa = fb, xb = xc;
            fb = excess(xb, q);
            if (fb < 0 && xb > best) best = xb, out = q;
        }
        if (!bracketed) return best;
        int side = 0;
        for (int it = 0; it < 30 && hi - lo > 1e-7 && f_lo < -1e-3; ++it) {
            const double x = hi - f_hi * (hi - lo) / (f_hi - f_lo);
            const double fx = excess(x, q);
            if (fx < 0 && x > best) best = x, out = q;
            illinois_step(x, fx, lo, f_lo, hi, f_hi, side);
        }
        if (best >= 0) last_full_load_a_ = (best * best - v0 * v0) / (2 * ds);
        return best;
    }

    // The end speed over this step that gear g reaches at full load with the engine's own inertia
    // left out (`wished` where it carries that, -1 where it cannot turn or not even brake to the
    // limit): what the gear sustains from the present speed, without the one-step cost of a
    // downshift's engine run-up. The next full-load search's start is left as it was.
    double sustained_reach(Powertrain& pt, const StepInput& in, int g, double wished) {
        OperatingPoint q;
        solve_over_step(pt, in, wished, g, q, /*engine_inertia=*/false);
        if (q.clutch != kClutchOpen && q.feasible) return wished;
        const double a = last_full_load_a_;
        const double v = full_load_speed(pt, in, g, wished, q, /*engine_inertia=*/false);
        last_full_load_a_ = a;
        return v;
    }

    // The end speed in [lo, hi] at which the engine sits on its drag curve with no brake
    // (regula falsi on the engine's power above drag, minus the brake power); the bound when the
    // drag point lies outside.
    void coast(Powertrain& pt, const StepInput& in, int gear, double lo, double hi, double& v1, OperatingPoint& op,
               const OperatingPoint* at_lo = nullptr) {
        auto f = [&](double v_end, OperatingPoint& q) {
            solve_over_step(pt, in, v_end, gear, q);
            return q.fuel_cut ? -q.p[kBrake] - 1e-9 : (q.engine_torque - q.drag) * q.engine_speed;
        };
        OperatingPoint q;
        double f_lo;
        if (at_lo) {
            q = *at_lo;
            f_lo = q.fuel_cut ? -q.p[kBrake] - 1e-9 : (q.engine_torque - q.drag) * q.engine_speed;
        } else {
            f_lo = f(lo, q);
        }
        if (f_lo >= 0) {  // even the slowest allowed end speed needs power: take it
            v1 = lo, op = q;
            return;
        }
        // Warm start: a coast in the same gear in the step before ended at an acceleration this
        // one is likely near. Its point, then secant steps from it, usually bracket the drag point
        // tightly without the point at hi (solved only when the root may lie at or beyond it).
        double f_hi = 0;
        bool have_hi = false;
        if (coast_gear_ == gear && coast_k_ + 1 == in.k) {
            const double x0 = std::sqrt(std::max(0.0, in.v0 * in.v0 + 2 * coast_a_ * st_ds()));
            if (x0 > lo && x0 < hi) {
                double xa = lo, fa = f_lo, x = x0;
                for (int it = 0; it < 3; ++it) {
                    const double fx = f(x, q);
                    if (std::abs(fx) < 0.5) {  // within 0.5 W, as VECTO's search
                        v1 = x, op = q;
                        remember_coast(in, gear, x);
                        return;
                    }
                    if (fx > 0) {
                        hi = x, f_hi = fx, have_hi = true;
                        break;
                    }
                    lo = x, f_lo = fx;
                    const double xn = fx > fa ? x - fx * (x - xa) / (fx - fa) : hi;
                    xa = x, fa = fx;
                    if (!(xn > lo && xn < hi)) break;
                    x = xn;
                }
            }
        }
        if (!have_hi) {
            f_hi = f(hi, q);
            if (f_hi <= 0) {  // coasting would exceed hi: brake to hold it
                v1 = hi, op = q;
                return;
            }
        }
        int side = 0;
        double x = hi;
        for (int it = 0; it < 30; ++it) {
            x = hi - f_hi * (hi - lo) / (f_hi - f_lo);
            const double fx = f(x, q);
            if (std::abs(fx) < 0.5 || hi - lo < 1e-9) break;  // within 0.5 W, as VECTO's search
            illinois_step(x, fx, lo, f_lo, hi, f_hi, side);
        }
        remember_coast(in, gear, x);
        v1 = x, op = q;
    }

    double st_ds() const { return ds_; }
    void remember_coast(const StepInput& in, int gear, double v_end) {
        coast_gear_ = gear, coast_k_ = in.k, coast_a_ = (v_end * v_end - in.v0 * in.v0) / (2 * ds_);
    }

    const DistanceCycle& c_;
    const AccelerationLimits& a_;
    bool kinematic_;
    std::size_t row_ = 0, hint_ = 0, event_ = 0;
    bool halt_pending_ = false;
    int halt_phase_ = 0;
    std::size_t mode_row_ = kNone;  // the row a coasting/braking action aims at
    bool mode_coast_ = false;
    double ds_ = 0;
    double last_full_load_a_ = 0;  // the last full-load step's acceleration: the next search's start
    int ride_gear_ = 0;            // the last full-load ride's gear, step and acceleration over its distance
    std::size_t ride_k_ = static_cast<std::size_t>(-2);
    double ride_a_ = 0;
    double end_s_ = std::numeric_limits<double>::quiet_NaN(), end_h_ = 0;  // the last planned step's end and its altitude
    std::vector<std::size_t> next_change_;  // the first row at or after each where the target changes
    int coast_gear_ = 0;  // the last coast search's gear, step and acceleration over its distance
    std::size_t coast_k_ = static_cast<std::size_t>(-2);
    double coast_a_ = 0;
};

}  // namespace hes
