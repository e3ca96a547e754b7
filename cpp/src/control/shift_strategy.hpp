// Shift strategies: the gear of each step. Two today, the HES shift rules (paper 2.2.2.4) and a
// cycle's imposed gear sequence; VECTO's shift polygons are the planned third. The simulation
// loop is a template over the strategy type, chosen once per run (no virtual call per step).
//
// A strategy provides:
//   void at_rest();                                  // the vehicle stands: no gear engaged
//   template <class Driver> bool step(Powertrain&, Driver&, const StepInput&, double& v1,
//                                     OperatingPoint& op);  // true when it shifted
//   int full_load_exceeded_steps() const;
#pragma once

#include <cstring>
#include <string>
#include <utility>

#include "hes/error.hpp"
#include "../powertrain/step.hpp"
#include "step_input.hpp"

namespace hes {

// The HES shift rules with the launch and emergency cases around them, and the retry in another
// gear (then the driver's speed reduction) when the engine cannot deliver.
class HesShiftRules {
public:
    explicit HesShiftRules(const PreparedVehicle& p) : v_(*p.vehicle), gb_(p.vehicle->gearbox), end_of_step_(p.engine.end_of_step) {}

    void at_rest() { gear_ = 0; }
    int full_load_exceeded_steps() const { return 0; }

    template <class Driver>
    bool step(Powertrain& s, Driver& driver, const StepInput& in, double& v1, OperatingPoint& op) {
        const double v0 = in.v0, dt = in.dt, t0 = in.t0;
        const Slope& grade = *in.grade;
        const bool launching = gear_ == 0;
        if (launching) {
            gear_ = v0 > 0 ? moving_gear(s, v0, v1, dt, grade) : launch_gear(s, grade);
            last_shift_s_ = t0;
        }
        s.solve_into(op, v0, v1, dt, grade, gear_);
        int chosen = decide(s, op, v0, v1, dt, grade, t0 - last_shift_s_);
        if (chosen != gear_) {
            // The rule that chose the gear has usually solved it at this step already.
            if (candidate_.gear == chosen) std::swap(op, candidate_);
            else s.solve_into(op, v0, v1, dt, grade, chosen);
        }
        if (!op.feasible) {
            // Retry: another gear where engine speed allows, else the highest reachable speed.
            chosen = other_feasible_gear(s, v0, v1, dt, grade, chosen, op);
            if (chosen == 0) {
                op = driver.reduce_speed(s, *this, in, gear_, v1);
                chosen = op.gear;
            }
        }
        bool shifted = false;
        if (chosen == 0) {
            gear_ = 0;  // came to rest
        } else if (chosen != gear_) {
            shifted = !launching;
            last_shift_s_ = t0;
            gear_ = chosen;
        }
        return shifted;
    }

    // The nearest gear (current first, then lower, then higher) where the engine can deliver.
    int feasible_gear(Powertrain& s, double v0, double v1, double dt, const Slope& grade, int preferred, OperatingPoint& out) {
        s.solve_into(out, v0, v1, dt, grade, preferred);
        return out.feasible ? preferred : other_feasible_gear(s, v0, v1, dt, grade, preferred, out);
    }

    // feasible_gear() when `out` already holds the infeasible point of `preferred` at this step.
    // A higher gear is taken only where it also carries the step with the engine's inertia left
    // out: shifting up, the engine runs down to the higher gear's speed and hands its kinetic
    // energy to the wheels for this one step, so the higher gear can deliver a wish here that its
    // torque cannot sustain. Taken on that relief, it rides full load down at the next step and
    // the driver's fallback shifts back (a hunt: 5-4-5 every step on the 12 t's Long Haul at
    // 854 s). A lower gear is judged as it will be driven, its engine run-up included.
    int other_feasible_gear(Powertrain& s, double v0, double v1, double dt, const Slope& grade, int preferred, OperatingPoint& out) {
        for (int h = preferred - 1; h >= 1; --h) {
            s.solve_into(out, v0, v1, dt, grade, h);
            if (out.feasible) return h;
        }
        for (int h = preferred + 1; h <= gears(); ++h) {
            s.solve_into(out, v0, v1, dt, grade, h);
            if (out.feasible && carries_without_inertia(s, out, v0, v1, dt, grade, h)) return h;
        }
        return 0;
    }

private:
    int gears() const { return static_cast<int>(gb_.gears.size()); }

    // Gear engaged when the vehicle drives off: the highest gear that, at a reference launch
    // (2 m/s, 0.6 m/s2, actual grade), turns the engine above idle and above the gear's
    // downshift threshold with the start torque reserve (after VECTO's start-gear rule).
    int launch_gear(Powertrain& s, const Slope& grade) {
        if (gb_.start_gear > 0) return gb_.start_gear;
        // The reference launch depends on the grade alone (and, with the VECTO step scheme, on
        // the engine speed before it): the same inputs as last time give the same gear.
        const LaunchKey key{grade.sin, grade.cos, end_of_step_ ? s.history_speed() : 0.0};
        if (launch_cached_ && std::memcmp(&key, &launch_key_, sizeof key) == 0) return launch_gear_;
        int chosen = 1;
        for (int g = gears(); g > 1; --g) {
            s.solve_into(scratch_, 1.7, 2.3, 1.0, grade, g);
            const OperatingPoint& q = scratch_;
            if (q.clutch == kClutchEngaged && q.feasible && q.engine_torque <= (1 - gb_.start_torque_reserve) * q.full_load &&
                q.gearbox_input_speed >= gb_.shift[g - 1].downshift_threshold * v_.engine.rated_speed) {
                chosen = g;
                break;
            }
        }
        launch_cached_ = true, launch_key_ = key, launch_gear_ = chosen;
        return chosen;
    }

    // First gear when the cycle begins in motion: the highest gear that runs the engine above its
    // downshift threshold with the torque reserve (VECTO initialises a moving vehicle alike).
    int moving_gear(Powertrain& s, double v0, double v1, double dt, const Slope& grade) {
        if (gb_.start_gear > 0) return gb_.start_gear;
        for (int g = gears(); g > 1; --g) {
            const OperatingPoint q = s.solve(v0, v1, dt, grade, g);
            if (q.clutch == kClutchEngaged && q.feasible &&
                q.gearbox_input_speed >= gb_.shift[g - 1].downshift_threshold * v_.engine.rated_speed &&
                q.engine_torque <= (1 - gb_.shift[g - 1].torque_reserve) * q.full_load)
                return g;
        }
        return 1;
    }

    // Gear for this step given the point in the current gear; may return `current` unchanged.
    // Every gear it solves at this step's speeds goes to candidate_ (the last one solved is
    // the gear returned, when that gear was solved), so step() need not solve it again.
    int decide(Powertrain& s, const OperatingPoint& now, double v0, double v1, double dt, const Slope& grade, double since_shift) {
        candidate_.gear = -1;
        const int g = now.gear;
        if (g < 1) return g;  // the point came to rest (a speed of ~1e-310 m/s); no gear's rule applies (fuzz finding)
        const Engine& e = v_.engine;
        if (now.gearbox_input_speed > e.max_speed) {  // emergency upshift, no delay
            for (int h = g + 1; h <= gears(); ++h) {
                s.solve_into(candidate_, v0, v1, dt, grade, h);
                if (candidate_.gearbox_input_speed <= e.max_speed) return h;
            }
            return gears();
        }
        if (now.clutch == kClutchSlipping && g > 1 && v0 > 0) {
            // Pulling away from a crawl in a gear above the launch gear: the highest gear down to
            // the launch gear that turns the engine at idle or more; slipping in the launch gear
            // itself is a normal drive-off.
            const int lg = launch_gear(s, grade);
            if (g > lg) {
                for (int h = g - 1; h > lg; --h) {
                    s.solve_into(candidate_, v0, v1, dt, grade, h);
                    if (candidate_.gearbox_input_speed >= e.idle_speed) return h;
                }
                return lg;
            }
        }
        const GearShiftParameters& rule = gb_.shift[g - 1];
        if (since_shift < rule.shift_delay_s - 1e-9 || now.clutch != kClutchEngaged) return g;
        const double n_norm = now.gearbox_input_speed / e.rated_speed;
        if (g > 1 && n_norm < rule.downshift_threshold) {
            s.solve_into(candidate_, v0, v1, dt, grade, g - 1);
            if (candidate_.gearbox_input_speed <= e.max_speed) return g - 1;
            return g;
        }
        if (g < gears() && n_norm > rule.upshift_threshold) {
            if (gb_.skip_gears && gears() > 7 && g + 2 <= gears() && upshift_ok(s, v0, v1, dt, grade, g + 2, rule.skip_gear_torque_reserve))
                return g + 2;
            if (upshift_ok(s, v0, v1, dt, grade, g + 1, rule.torque_reserve)) return g + 1;
        }
        return g;
    }

    // The upshift into g: engaged, within full load with the torque reserve, above g's downshift
    // threshold, and carrying the step with the engine's inertia left out (as the retry, above):
    // judged on the run-down's one-step relief alone, 6th on the 12 t at 85 km/h on 4.77 % took
    // 57 % of full load where it needs 107 % from the next step on, and the fallback shifted back
    // to 5th every 2.5 s (12 t Long Haul empty, 749-800 s).
    bool upshift_ok(Powertrain& s, double v0, double v1, double dt, const Slope& grade, int g, double reserve) {
        s.solve_into(candidate_, v0, v1, dt, grade, g);
        const OperatingPoint& q = candidate_;
        if (q.clutch != kClutchEngaged || !q.feasible) return false;
        if (q.gearbox_input_speed / v_.engine.rated_speed < gb_.shift[g - 1].downshift_threshold) return false;
        if (!(q.engine_torque <= 0 || q.engine_torque / q.full_load + reserve < 1.0)) return false;
        return carries_without_inertia(s, q, v0, v1, dt, grade, g);
    }

    // Whether gear g carries the step with the engine's own inertia left out (the point solved
    // without the inertia torque within full load and speed range, the clutch not open): what the
    // gear's torque sustains. An upshift's point has the engine running down to the new gear's
    // speed, which hands its kinetic energy to the wheels for that one step only. `q`: g's
    // feasible point at this step with the inertia. Engine speed, clutch and full load do not
    // depend on the inertia; q's torque less its inertia torque is the torque without it (where q
    // motors on the drag curve, a bound above it), so only a point near full load is solved again.
    bool carries_without_inertia(Powertrain& s, const OperatingPoint& q, double v0, double v1, double dt, const Slope& grade, int g) {
        if (q.clutch == kClutchOpen) return false;
        if (q.engine_speed > 0 && q.engine_torque - q.p[kEngineInertia] / q.engine_speed <= q.full_load * (1 - 1e-9)) return true;
        s.solve_into(scratch_, v0, v1, dt, grade, g, /*engine_inertia=*/false);
        return scratch_.clutch != kClutchOpen && scratch_.feasible;
    }

    struct LaunchKey {
        double sin, cos, engine_speed;
    };

    const Vehicle& v_;
    const Gearbox& gb_;
    bool end_of_step_;
    int gear_ = 0;  // 0: no gear engaged (at rest)
    double last_shift_s_ = 0;
    OperatingPoint candidate_;  // the last gear decide() solved at this step's speeds
    OperatingPoint scratch_;    // the reference launch's points; the points without engine inertia
    bool launch_cached_ = false;
    LaunchKey launch_key_{};
    int launch_gear_ = 1;
};

// The cycle's gear sequence replaces the shift strategy, and the speed trace is kept (steps the
// engine cannot deliver are counted, not changed).
class ImposedGears {
public:
    ImposedGears(const PreparedVehicle& p, const Cycle& c) : c_(c) {
        const std::size_t gears = p.gears.size();
        for (std::size_t k = 0; k < c.steps(); ++k)
            if (c.gear[k] > static_cast<int>(gears))
                throw InputError("cycle.gear", "gear " + std::to_string(c.gear[k]) + " exceeds the gearbox's " +
                                                   std::to_string(gears) + " gears, row " + std::to_string(k + 1));
    }

    void at_rest() { gear_ = 0; }
    int full_load_exceeded_steps() const { return exceeded_; }

    template <class Driver>
    bool step(Powertrain& s, Driver&, const StepInput& in, double& v1, OperatingPoint& op) {
        const int g = c_.gear[in.k];
        s.solve_into(op, in.v0, v1, in.dt, *in.grade, g);
        if (!op.feasible) exceeded_ += 1;
        const bool shifted = g != 0 && gear_ != 0 && g != gear_;
        if (g != 0) gear_ = g;
        return shifted;
    }

private:
    const Cycle& c_;
    int gear_ = 0;
    int exceeded_ = 0;
};

}  // namespace hes
