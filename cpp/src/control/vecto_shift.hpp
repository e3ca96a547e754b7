// VECTO's gear-shift strategy (vecto-model-notes section 5), beside the HES shift rules: shift
// polygons (computed from the full-load curve, or given per gear) tested at the gearbox input
// speed and torque of the step being decided; emergency shifts; a minimum engaged time of
// traction interruption + 2 s; up/down loops with skip gears; the early upshift (automated boxes
// by default); a clutch guard; the start gear; re-engaging after stops; declutching below 10 km/h;
// and the traction interruption (MT 2 s, AMT 1 s by default): no torque through the gearbox, the
// vehicle rolls under its road loads and the engine follows the idle controller (engine.hpp) --
// it holds its speed, then runs down on the drag curve -- so part of the engine's speed-drop
// energy at an upshift is lost instead of reaching the wheels.
//
// Works with any driver: on a time-based cycle the trace follower's target is the wished end
// speed; a step in an interruption ends at the rolling speed instead (counted as speed deficit).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>
#include <utility>

#include "driver.hpp"
#include "step_input.hpp"

namespace hes {

class VectoShiftStrategy {
public:
    explicit VectoShiftStrategy(const PreparedVehicle& p)
        : e_(p.vehicle->engine), gb_(p.vehicle->gearbox), poly_(p.shift_polygons), end_of_step_(p.engine.end_of_step) {
        if (poly_.size() != p.gears.size()) throw InputError("model.shift_strategy", "vehicle prepared without shift polygons");
        ti_ = gb_.traction_interruption_s;
        emergency_up_ = 1.2 * e_.rated_speed - 0.2 * e_.idle_speed;
        aux_w_ = prev_power_ = p.engine.aux_power_w;
    }

    // Polygons and timing (tests and reports).
    static constexpr double kMinEngagedExtraS = 2.0;   // engaged time beyond the interruption before a normal shift
    static constexpr double kDeclutchSpeedMps = 10.0 / 3.6;
    static constexpr double kReserve = 0.2;            // early upshift power reserve
    static constexpr double kClutchGuardNorm = 0.03;   // the clutch slips below this normalised speed

    // At rest the last-engagement clock follows the time (3.0.1's Gearbox does the same), so the
    // minimum engaged time after a drive-off counts from the last standstill step (at_rest_at).
    void at_rest() { at_rest(std::numeric_limits<double>::quiet_NaN()); }
    void at_rest(double t0) {
        if (t0 == t0) rest_at_ = t0;
        if (gear_ != 0) last_gear_ = gear_;
        if (next_gear_ != 0) last_gear_ = next_gear_;
        prev_power_ = aux_w_, prev_dt_ = 0.5;
        gear_ = next_gear_ = 0;
    }
    int full_load_exceeded_steps() const { return 0; }
    // Last engaged gear's engagement time and the interruption's end (tests).
    double engaged_at_s() const { return engaged_at_; }
    bool interrupting() const { return next_gear_ != 0; }

    template <class Driver>
    bool step(Powertrain& s, Driver& driver, const StepInput& in, double& v1, OperatingPoint& op) {
        const bool shifted = decide_and_solve(s, driver, in, v1, op);
        prev_power_ = op.p_engine, prev_dt_ = in.dt;  // the PT1 full load of the next step
        return shifted;
    }

private:
    template <class Driver>
    bool decide_and_solve(Powertrain& s, Driver& driver, const StepInput& in, double& v1, OperatingPoint& op) {
        const double t0 = in.t0, v0 = in.v0, dt = in.dt;
        if (next_gear_ != 0) {  // in a traction interruption
            if (t0 + 0.5 * dt < engage_at_ - 1e-9) {
                roll(s, driver, in, v1, op);
                return false;
            }
            gear_ = engage(s, in, v1, next_gear_);
            next_gear_ = 0;
            engaged_at_ = t0;
        }
        if (gear_ == 0) {
            if (v0 > 0) {
                // Declutched (or a cycle starting in motion): stay in neutral while no traction
                // is wished below the declutch speed, else engage.
                if (started_ && v1 < kDeclutchSpeedMps) {
                    s.solve_into(op, v0, v1, dt, *in.grade, 0);
                    if (op.p[kTractionShortfall] >= 0) return false;
                }
                gear_ = started_ ? engage(s, in, v1, std::max(1, std::min(last_gear_, start_gear(s, *in.grade))))
                                 : moving_gear(s, in, v1);
            } else {
                // Drive-off: the start rule at the first start; after a stop the last gear, not
                // above what the start rule allows on this grade.
                const int sg = start_gear(s, *in.grade);
                gear_ = started_ && last_gear_ > 0 ? std::min(last_gear_, sg) : sg;
            }
            started_ = true;
            engaged_at_ = v0 > 0 || rest_at_ != rest_at_ ? t0 : rest_at_;
        }
        started_ = true;
        s.solve_into(op, v0, v1, dt, *in.grade, gear_);
        // Declutch while braking or coasting below 10 km/h with the gearbox input below idle.
        if (v1 < kDeclutchSpeedMps && v1 <= v0 && op.gearbox_input_speed < e_.idle_speed && (op.fuel_cut || op.clutch_torque <= 0)) {
            last_gear_ = gear_;
            gear_ = 0;
            s.solve_into(op, v0, v1, dt, *in.grade, 0);
            return false;
        }
        // The point the step will really be driven at: the wished end speed where the gear
        // delivers it, else VECTO's full-load ride in the gear (notes 6.5); the polygons judge
        // that point, so a climb shifts down as the speed falls.
        bool reduced = false;
        if (!op.feasible) reduced = full_load_ride(s, driver, in, v1, op, true, dt);
        int g;
        const double v_wish = wished_speed(driver, s, in, v1);
        if (v_wish != v1) {
            double v_dec = v_wish;
            OperatingPoint dec;
            s.solve_into(dec, v0, v_dec, dt, *in.grade, gear_);
            if (!dec.feasible) full_load_ride(s, driver, in, v_dec, dec, false, dt);
            g = choose(s, over_step(driver, in, v_dec), v_dec, dec);
        } else {
            g = choose(s, over_step(driver, in, v1), v1, op);
        }
        bool shifted = false;
        if (g != gear_) {
            if (ti_ <= 0) {  // no interruption: shift at once
                shifted = true;
                gear_ = g;
                engaged_at_ = t0;
                const double dt_v1 = over_step(driver, in, v1).dt;
                s.solve_into(op, v0, v1, dt_v1, *in.grade, gear_);
                if (!op.feasible) reduced = full_load_ride(s, driver, in, v1, op, true, dt_v1);
            } else {
                last_gear_ = gear_;
                gear_ = 0;
                next_gear_ = g;
                engage_at_ = t0 + ti_;
                roll(s, driver, in, v1, op);
                return true;
            }
        }
        if (!op.feasible && !reduced) {
            // The gear cannot turn at all (over-speed, say): the driver's fallback chooses another.
            op = driver.reduce_speed(s, *this, in, gear_, v1);
            if (op.gear != gear_) {
                shifted = op.gear != 0 && gear_ != 0;
                if (op.gear == 0) last_gear_ = gear_;
                gear_ = op.gear;
                engaged_at_ = t0;
            }
        }
        return shifted;
    }

public:
    // The nearest gear (current first, then lower, then higher) where the engine can deliver.
    int feasible_gear(Powertrain& s, double v0, double v1, double dt, const Slope& grade, int preferred, OperatingPoint& out) {
        const int n = s.gears();
        if (preferred < 1 || preferred > n) preferred = n;
        s.solve_into(out, v0, v1, dt, grade, preferred);
        if (out.feasible) return preferred;
        for (int h = preferred - 1; h >= 1; --h) {
            s.solve_into(out, v0, v1, dt, grade, h);
            if (out.feasible) return h;
        }
        for (int h = preferred + 1; h <= n; ++h) {
            s.solve_into(out, v0, v1, dt, grade, h);
            if (out.feasible) return h;
        }
        return 0;
    }

private:
    // The driver's wished end speed for the decision, where it offers one (the trace follower);
    // else the step's own end speed.
    template <class D, class = void>
    struct offers_wish : std::false_type {};
    template <class D>
    struct offers_wish<D, std::void_t<decltype(std::declval<const D&>().wished_speed(std::declval<Powertrain&>(),
                                                                                      std::declval<const StepInput&>(), 0.0))>>
        : std::true_type {};
    // Whether the driver steps by distance (VectoDriver: a step's dt follows from its end speed).
    template <class D, class = void>
    struct steps_by_distance : std::false_type {};
    template <class D>
    struct steps_by_distance<D, std::void_t<decltype(std::declval<const D&>().step_distance())>> : std::true_type {};

    template <class Driver>
    static double wished_speed(const Driver& d, Powertrain& s, const StepInput& in, double v1) {
        if constexpr (offers_wish<Driver>::value) return d.wished_speed(s, in, v1);
        else return v1;
    }

    int gears() const { return static_cast<int>(poly_.size()); }
    static double input_torque(const OperatingPoint& q) { return q.clutch_torque; }
    double norm(double w) const { return (w - e_.idle_speed) / (e_.rated_speed - e_.idle_speed); }

    // The gear decided for this step from the point `now` in the current gear (notes 5.3).
    int choose(Powertrain& s, const StepInput& in, double v1, const OperatingPoint& now) {
        const int n = gears();
        int g = gear_;
        OperatingPoint q;
        // 1. Emergency shifts, at any time.
        if (now.gearbox_input_speed >= emergency_up_ && g < n) {
            do {
                ++g;
                s.solve_into(q, in.v0, v1, in.dt, *in.grade, g);
            } while (g < n && q.gearbox_input_speed >= emergency_up_);
            return g;
        }
        // Below idle: only where the vehicle is not driving off through the slipping clutch.
        if (now.gearbox_input_speed < e_.idle_speed && g > 1 && (v1 >= kDeclutchSpeedMps || v1 < in.v0)) {
            do {
                --g;
                s.solve_into(q, in.v0, v1, in.dt, *in.grade, g);
            } while (g > 1 && q.gearbox_input_speed < e_.idle_speed);
            return g;
        }
        // 2. Minimum engaged time.
        if (in.t0 < engaged_at_ + ti_ + kMinEngagedExtraS - 1e-9) return g;
        if (now.clutch != kClutchEngaged) return g;
        q = now;
        // 3. Down loop (skip gears: re-evaluated in the new gear).
        bool down = false;
        while (g > 1 && poly_[g - 1].below_down(q.gearbox_input_speed, input_torque(q))) {
            --g;
            down = true;
            s.solve_into(q, in.v0, v1, in.dt, *in.grade, g);
            if (!gb_.skip_gears) break;
        }
        if (!down) {
            // 4. Up loop; a gear that could not even hold the present speed is not taken (3.0.1
            // takes it, and a climb at full load then hunts between the two gears: see the
            // full-load fallback in docs/model.md).
            while (g < n && poly_[g - 1].above_up(q.gearbox_input_speed, input_torque(q))) {
                OperatingPoint r;
                if (!carries(s, in, v1, g + 1, r)) break;
                ++g;
                s.solve_into(q, in.v0, v1, in.dt, *in.grade, g);
                if (!gb_.skip_gears) break;
            }
            // 5. Early upshift: one more gear if it stays above its down line with the reserve
            // of the dynamic (PT1) full load, as VECTO takes it; stationary without a PT1 curve.
            if (gb_.early_upshift && g < n) {
                OperatingPoint r;
                s.solve_into(r, in.v0, v1, in.dt, *in.grade, g + 1);
                const double p_fld = dynamic_full_load_power(r.full_load * r.engine_speed, r.engine_speed);
                if (r.clutch == kClutchEngaged && r.gearbox_input_speed >= e_.idle_speed && p_fld > 0 &&
                    !poly_[g].below_down(r.gearbox_input_speed, input_torque(r)) && 1 - r.p_engine / p_fld >= kReserve) {
                    ++g;
                    q = r;
                }
            }
        }
        // 6. Clutch guard.
        if (g != gear_ && g > 1 && norm(q.gearbox_input_speed) < kClutchGuardNorm) --g;
        return g;
    }

    // VECTO's PT1 full load (notes 4.7): the stationary power approached from the previous step's
    // power with the time constant at this speed over the previous step's length, at least the
    // full-load power at idle.
    double dynamic_full_load_power(double p_stat, double w) const {
        if (e_.pt1_s.x().empty() || prev_power_ >= p_stat) return p_stat;
        const double tau = e_.pt1_s(w);
        const double p_idle = e_.full_load_torque(e_.idle_speed) * e_.idle_speed;
        return std::max(p_idle, p_stat - (p_stat - prev_power_) * std::exp(-prev_dt_ / tau));
    }

    // Whether gear g carries the demand of holding the present speed (or of the wished lower one),
    // its engine inertia left out (as carrying_gear judges it).
    bool carries(Powertrain& s, const StepInput& in, double v1, int g, OperatingPoint& q) {
        const double v_eval = in.v0 > 0.5 ? std::min(v1, in.v0) : v1;
        return carries_without_inertia(s, in, v_eval, g, q);
    }

    // The step as solved at the end speed v: its time, or over its distance where the driver steps
    // by distance (dt = 2 ds / (v0 + v)), so a point at a reduced end speed is the step's own.
    template <class Driver>
    static StepInput over_step(const Driver& driver, const StepInput& in, double v) {
        StepInput at = in;
        if constexpr (steps_by_distance<Driver>::value) at.dt = 2 * driver.step_distance() / std::max(in.v0 + v, 1e-6);
        return at;
    }

    // The full-load ride in the engaged gear (notes 6.5), op already solved at v1: the highest end
    // speed up to v1 the gear delivers; over the step's distance where the driver steps by distance
    // (dt = 2 ds / (v0 + v1), as the loop records the step), else over the step's time, the search
    // (driver.hpp) started from the previous step's full-load acceleration where that step rode
    // full load in the same gear (`remember`: this ride is the step's, not a trial's).
    // `op_dt`: the step length op was solved with (the driver reuses op where that is the step's
    // own over its distance at v1).
    template <class Driver>
    bool full_load_ride(Powertrain& s, Driver& driver, const StepInput& in, double& v1, OperatingPoint& op,
                        bool remember, double op_dt) {
        if constexpr (steps_by_distance<Driver>::value) {
            return driver.reduce_speed_in_gear(s, in, gear_, v1, op, op_dt == over_step(driver, in, v1).dt);
        } else {
            if (!remember) return reduce_speed_in_gear(s, in, gear_, v1, op, true);
            const bool warm = reduced_gear_ == gear_ && reduced_k_ + 1 == in.k;
            const bool ok = reduce_speed_in_gear(s, in, gear_, v1, op, true, warm ? reduced_a_ : std::numeric_limits<double>::quiet_NaN());
            if (ok) reduced_gear_ = gear_, reduced_k_ = in.k, reduced_a_ = (v1 - in.v0) / in.dt;
            return ok;
        }
    }

    // A step of traction interruption: gear 0, the wished end speed if the road loads decelerate
    // the vehicle at least that much (the brakes take the rest), else the speed it rolls to; over
    // the step's distance where the driver steps by distance (VectoDriver::roll), else its time.
    template <class Driver>
    void roll(Powertrain& s, Driver& driver, const StepInput& in, double& v1, OperatingPoint& op) {
        if constexpr (steps_by_distance<Driver>::value) {  // over the step's distance, as the driver solves
            op = driver.roll(s, in, v1, v1);
            return;
        }
        s.solve_into(op, in.v0, v1, in.dt, *in.grade, 0);
        if (op.p[kTractionShortfall] >= 0) return;
        // The end speed where the road loads alone decelerate the vehicle (boundary.hpp): the
        // margin is the power short of it (W), negative where the vehicle rolls at least that fast;
        // within 1e-9 m/s (the power is booked at the end speed in VECTO's scheme, so it says
        // nothing near rest: no margin tolerance). No road decelerates 10 m/s2.
        const double lo = std::max(0.0, in.v0 - 10.0 * in.dt);
        auto margin = [](const OperatingPoint& q) {
            return q.p[kTractionShortfall] >= 0 ? std::min(-q.p[kBrake], -1e-12) : std::max(-q.p[kTractionShortfall], 1e-12);
        };
        OperatingPoint q, at_lo;
        bool have_lo = false;
        BoundarySearch search;
        const double v = find_boundary(
            [&](double x) {
                s.solve_into(q, in.v0, x, in.dt, *in.grade, 0);
                const double f = margin(q);
                if (f < 0) at_lo = q, have_lo = true;
                return f;
            },
            lo, std::numeric_limits<double>::quiet_NaN(), v1, margin(op), search);
        if (have_lo) {
            v1 = v, op = at_lo;
        } else {
            v1 = lo;
            s.solve_into(op, in.v0, lo, in.dt, *in.grade, 0);
        }
    }

    // Engaging `g` after an interruption or a declutched roll: lowered while the input speed is
    // below idle, raised while it over-speeds (notes 5.3, 7), judged at the present speed (the
    // wished one may lie out of reach after the roll).
    int engage(Powertrain& s, const StepInput& in, double v1, int g) {
        const int n = gears();
        g = std::max(1, std::min(n, g));
        if (in.v0 > 0.5) v1 = std::min(v1, in.v0);
        OperatingPoint q;
        s.solve_into(q, in.v0, v1, in.dt, *in.grade, g);
        while (g > 1 && q.gearbox_input_speed < e_.idle_speed) s.solve_into(q, in.v0, v1, in.dt, *in.grade, --g);
        while (g < n && q.gearbox_input_speed >= emergency_up_) s.solve_into(q, in.v0, v1, in.dt, *in.grade, ++g);
        return g;
    }

    // Start gear (notes 5.4): a reference drive-off at 2 m/s and 0.6 m/s2 on the grade; from the
    // top down to gear 2 the first gear whose input speed lies between idle and rated, not below
    // its down line, with the start reserve of the stationary full load; else gear 1. The input
    // speed must also pass the clutch guard (normalised speed >= 0.03): a gear whose reference
    // point still slips the clutch is not a start gear (without it the 40 t would start in 5th at
    // 569 rpm, 9 rpm above idle; the notes' hand calculation and its vmods give 4th).
    int start_gear(Powertrain& s, const Slope& grade) {
        if (gb_.start_gear > 0) return gb_.start_gear;
        constexpr double v_ref = 2.0, a_ref = 0.6, dt = 1.0;
        // The point at the reference speed in either step scheme.
        const double v0 = end_of_step_ ? v_ref - a_ref * dt : v_ref - 0.5 * a_ref * dt;
        const double v1 = v0 + a_ref * dt;
        OperatingPoint q;
        for (int g = gears(); g > 1; --g) {
            s.solve_into(q, v0, v1, dt, grade, g);
            const double w = q.gearbox_input_speed;
            if (w > e_.rated_speed || w <= e_.idle_speed || norm(w) < kClutchGuardNorm) continue;
            const double p_fld = e_.full_load_torque(w) * w;
            const double p_req = q.clutch_torque * w + q.p[kAuxiliaries];
            if (!poly_[g - 1].below_down(w, input_torque(q)) && p_fld > 0 && 1 - p_req / p_fld >= gb_.start_torque_reserve) return g;
        }
        return 1;
    }

    // At speed with no gear (a cycle starting in motion): from the top down, the first gear inside
    // both polygons with the reserve; else the gear that carries the demand (driver.hpp).
    int moving_gear(Powertrain& s, const StepInput& in, double v1) {
        if (gb_.start_gear > 0) return gb_.start_gear;
        OperatingPoint q;
        for (int g = gears(); g > 1; --g) {
            s.solve_into(q, in.v0, v1, in.dt, *in.grade, g);
            const double w = q.gearbox_input_speed, t = input_torque(q);
            const double p_fld = q.full_load * q.engine_speed;
            if (q.clutch == kClutchEngaged && !poly_[g - 1].below_down(w, t) && !poly_[g - 1].above_up(w, t) && p_fld > 0 &&
                1 - (q.p_engine - q.p[kEngineInertia]) / p_fld >= kReserve)
                return g;
        }
        const int carrying = carrying_gear(s, in, v1, gears(), q);
        return carrying > 0 ? carrying : 1;
    }

    const Engine& e_;
    const Gearbox& gb_;
    const std::vector<ShiftPolygon>& poly_;
    bool end_of_step_ = false;
    double ti_ = 0, emergency_up_ = 0;
    int gear_ = 0;       // engaged gear; 0: none (rest, declutched or interrupting)
    int next_gear_ = 0;  // the gear an interruption in progress will engage
    int last_gear_ = 0;  // the last engaged gear (re-engaging after stops)
    bool started_ = false;
    double engage_at_ = 0, engaged_at_ = -std::numeric_limits<double>::infinity();
    double rest_at_ = std::numeric_limits<double>::quiet_NaN();  // start of the last standstill step
    double aux_w_ = 0, prev_power_ = 0, prev_dt_ = 0.5;           // the previous step's engine power and length
    int reduced_gear_ = 0;           // the last full-load ride's gear, step and acceleration
    std::size_t reduced_k_ = static_cast<std::size_t>(-2);
    double reduced_a_ = 0;
};

}  // namespace hes
