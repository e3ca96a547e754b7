// The distance-based simulation loop (VECTO's DistanceRun, vecto-model-notes 6-7): per step the
// VectoDriver's plan (a distance and a wished end speed, or a halt), the shift strategy's gear
// and point, the driver's coasting where it applies, then fuel, engine history, ledger and the
// step table exactly as the time-based loop books them (step_record.hpp). dt follows from the
// step's distance and its end speed: dt = 2 ds / (v0 + v1). A template over the shift strategy
// (no virtual call per step); the step table grows by doubling (no allocation per step).
#include "simulate_distance.hpp"

#include <cmath>
#include <string>

#include "control/shift_strategy.hpp"
#include "control/vecto_shift.hpp"
#include "control/vecto_driver.hpp"
#include "hes/error.hpp"
#include "powertrain/step.hpp"
#include "step_record.hpp"

namespace hes {

namespace {

// Far more steps than any real cycle needs: a run that gets here is stuck (never reaches the end).
std::size_t step_limit(const DistanceCycle& c) {
    double stops = 0;
    for (double s : c.stop_s) stops += s;
    return static_cast<std::size_t>(4 * c.length_m() + 10 * stops / 0.5) + 100000;
}

template <class Shift>
void run_distance_cycle(const PreparedVehicle& pv, const DistanceCycle& cycle, const AccelerationLimits& limits, Shift& shift,
                        bool record_steps, Result& res) {
    const Vehicle& vehicle = *pv.vehicle;
    const Options& options = pv.options;
    const double cf = whtc_factor(vehicle.engine, options, "");

    RunState state;
    Powertrain powertrain(pv, state);
    VectoDriver driver(cycle, limits);
    const Engine& eng = vehicle.engine;
    const bool co2_from_map = options.model.co2 == Co2Basis::Vecto301;
    const double co2_per_fuel = options.model.co2 == Co2Basis::Paper ? eng.co2_per_fuel : kCo2PerFuelVecto;
    EngineHistory history;
    history.speed = eng.idle_speed;

    // The step table: room for about one step per 10 m plus the stops, doubled when full.
    std::size_t capacity = 0;
    if (record_steps) {
        double stops = 0;
        for (double s : cycle.stop_s) stops += s > 1.5 ? 3 : 1;
        capacity = static_cast<std::size_t>(cycle.length_m() / 10 + stops) + 64;
        res.steps.resize(static_cast<Eigen::Index>(capacity), kStepColumnCount);
    }

    double s = 0, v = 0, t = 0;
    std::size_t k = 0, stuck = 0;
    const std::size_t limit = step_limit(cycle);
    Slope grade(0.0);
    double grade_value = 0;
    for (;; ++k) {
        const DriverStep plan = driver.plan(s, v);
        if (plan.done) break;
        if (k >= limit) throw InputError(cycle.source, "the vehicle does not reach the end of the cycle (stuck at s = " +
                                                           std::to_string(s) + " m)");
        if (plan.grade != grade_value) {
            grade = Slope(plan.grade);
            grade_value = plan.grade;
        }
        OperatingPoint op;
        bool shifted = false;
        double v1 = plan.v1, dt;
        if (plan.action == DriverAction::Halt) {
            dt = plan.dt;
            powertrain.begin_step(dt, history);
            op = powertrain.standstill();
            at_rest(shift, t);
            v1 = 0;
        } else {
            dt = 2 * plan.ds / std::max(v + v1, 1e-6);
            powertrain.begin_step(dt, history);
            const StepInput in{k, t, v, dt, &grade};
            shifted = shift.step(powertrain, driver, in, v1, op);
            driver.settle(powertrain, plan, in, v1, op);
            if (v1 <= 0 && v <= 0) {
                // Could not drive off: nothing moved. Give up after many tries (a wall).
                if (++stuck > 100)
                    throw InputError(cycle.source, "the vehicle cannot drive off at s = " + std::to_string(s) + " m");
                v1 = 0;
                dt = 1.0;
                powertrain.begin_step(dt, history);
                op = powertrain.standstill();
                at_rest(shift, t);
            } else {
                stuck = 0;
                dt = 2 * plan.ds / (v + v1);
            }
        }
        const double step_distance = (v + v1) > 0 ? plan.ds : 0.0;
        const auto [fuel_map_rate, fuel_rate, co2_rate] =
            close_step(powertrain.fuel_rate(op), cf, co2_from_map, co2_per_fuel, op, v + v1 > 0, dt, history);
        // Only a full-load step is "reduced": below the wished speed because the engine could not.
        const double deficit = plan.action == DriverAction::Halt ? 0.0 : std::max(0.0, std::min(plan.v1, plan.target) - v1);
        accumulate(res.total, op, dt, step_distance, deficit, fuel_map_rate * dt, fuel_rate * dt, co2_rate * dt, shifted);
        s += step_distance;
        t += dt;
        if (record_steps) {
            if (k >= capacity) {
                capacity *= 2;
                res.steps.conservativeResize(static_cast<Eigen::Index>(capacity), kStepColumnCount);
            }
            record_step(res.steps.data() + k, capacity, t, dt, s, plan.target, v, v1, plan.grade, -1, op, fuel_map_rate, fuel_rate,
                        co2_rate, deficit);
        }
        v = v1;
    }
    if (record_steps) res.steps.conservativeResize(static_cast<Eigen::Index>(k), kStepColumnCount);
    res.total.mean_speed_kmh = res.total.duration_s > 0 ? res.total.distance_km / (res.total.duration_s / 3600.0) : 0.0;
    res.total.fuel_map_outside_steps = state.fuel_map_outside_steps;
    res.total.full_load_exceeded_steps = shift.full_load_exceeded_steps();
}

}  // namespace

void simulate_distance(const PreparedVehicle& pv, const DistanceCycle& cycle, const AccelerationLimits& limits, bool record_steps,
                       Result& res) {
    if (pv.options.model.shift_strategy == ShiftStrategyModel::Vecto) {
        VectoShiftStrategy shift(pv);
        run_distance_cycle(pv, cycle, limits, shift, record_steps, res);
    } else {
        HesShiftRules shift(pv);
        run_distance_cycle(pv, cycle, limits, shift, record_steps, res);
    }
}

Cycle time_trace(const DistanceCycle& d, const AccelerationLimits& limits) {
    VectoDriver driver(d, limits, /*kinematic=*/true);
    Cycle c;
    double s = 0, v = 0, t = 0;
    std::size_t hint = 0;
    c.time_s.push_back(0);
    c.speed_mps.push_back(0);
    std::vector<double> altitude{d.altitude_at(0, hint)};
    const std::size_t limit = step_limit(d);
    for (std::size_t k = 0;; ++k) {
        const DriverStep plan = driver.plan(s, v);
        if (plan.done) break;
        if (k >= limit) throw InputError(d.source, "no time trace: the cycle does not end");
        double dt = plan.dt;
        if (plan.action != DriverAction::Halt) {
            s += plan.ds;
            dt = 2 * plan.ds / (v + plan.v1);
        }
        v = plan.v1;
        t += dt;
        c.time_s.push_back(t);
        c.speed_mps.push_back(v);
        altitude.push_back(d.altitude_at(s, hint));
    }
    // Grade of each step from the altitude over its distance (flat at rest: the row's gradient).
    const std::size_t n = c.time_s.size();
    c.grade.assign(n, 0.0);
    c.phase.assign(n, -1);
    for (std::size_t i = 0; i + 1 < n; ++i) {
        const double ds = 0.5 * (c.speed_mps[i] + c.speed_mps[i + 1]) * (c.time_s[i + 1] - c.time_s[i]);
        c.grade[i] = ds > 1e-9 ? (altitude[i + 1] - altitude[i]) / ds : (i > 0 ? c.grade[i - 1] : 0.0);
    }
    if (n >= 2) c.grade[n - 1] = c.grade[n - 2];
    c.grade_from_altitude = true;
    return c;
}

}  // namespace hes
