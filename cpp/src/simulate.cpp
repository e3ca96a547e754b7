// The simulation loop: per step the driver's target speed, the shift strategy's gear (which
// solves the powertrain, powertrain/step.hpp), fuel with the WHTC correction and the CO2 basis,
// the engine history, the energy ledger by phase, and the step table. A template over the shift
// strategy and the driver, instantiated once per combination (no virtual call per step).
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include "control/driver.hpp"
#include "control/shift_strategy.hpp"
#include "control/vecto_shift.hpp"
#include "hes/error.hpp"
#include "hes/prepared.hpp"
#include "hes/simulator.hpp"
#include "hes/units.hpp"
#include "powertrain/step.hpp"
#include "simulate_distance.hpp"
#include "step_record.hpp"

namespace hes {

namespace {

template <class Shift, class Driver>
void run_cycle(const PreparedVehicle& pv, const Cycle& cycle, Shift& shift, Driver& driver, bool record_steps, Result& res) {
    const Vehicle& vehicle = *pv.vehicle;
    const Options& options = pv.options;
    const std::size_t n = cycle.steps();

    // Per-phase accumulators and WHTC factors, resolved once, not per step.
    std::vector<double> phase_factor(cycle.phase_names.size());
    res.phases.resize(cycle.phase_names.size());
    for (std::size_t p = 0; p < cycle.phase_names.size(); ++p) {
        res.phases[p].phase = cycle.phase_names[p];
        phase_factor[p] = whtc_factor(vehicle.engine, options, cycle.phase_names[p]);
    }
    const double default_factor = whtc_factor(vehicle.engine, options, "");

    RunState state;
    Powertrain powertrain(pv, state);
    const Engine& eng = vehicle.engine;
    // CO2 per kg of fuel and whether it counts fuel before (VECTO 3.0.1) or after the WHTC correction.
    const bool co2_from_map = options.model.co2 == Co2Basis::Vecto301;
    const double co2_per_fuel = options.model.co2 == Co2Basis::Paper ? eng.co2_per_fuel : kCo2PerFuelVecto;
    double v = cycle.speed_mps[0];
    double distance_m = 0;
    EngineHistory history;
    history.speed = eng.idle_speed;
    double* row = record_steps ? res.steps.data() : nullptr;

    Slope grade(cycle.grade[0]);
    std::uint64_t grade_bits = bits(cycle.grade[0]);
    // The step's point: every path below writes all of it (standstill, or a solve in a gear).
    OperatingPoint op;
    for (std::size_t k = 0; k < n; ++k) {
        const double t0 = cycle.time_s[k], dt = cycle.time_s[k + 1] - t0;
        if (bits(cycle.grade[k]) != grade_bits) {  // the trigonometry only when the grade changes
            grade = Slope(cycle.grade[k]);
            grade_bits = bits(cycle.grade[k]);
        }
        const StepInput in{k, t0, v, dt, &grade};
        const double target = driver.target(in);
        double v1 = target;
        bool shifted = false;
        double fuel_map_rate;
        powertrain.begin_step(dt, history);
        if (v <= 0 && v1 <= 0) {
            op = powertrain.standstill();
            fuel_map_rate = powertrain.fuel_rate_at_rest();
            at_rest(shift, t0);
        } else {
            shifted = shift.step(powertrain, driver, in, v1, op);
            fuel_map_rate = powertrain.fuel_rate(op);
        }
        const double step_distance = 0.5 * (v + v1) * dt;
        distance_m += step_distance;
        const int phase = cycle.phase[k];
        const double cf = phase >= 0 ? phase_factor[phase] : default_factor;
        const StepRates rates = close_step(fuel_map_rate, cf, co2_from_map, co2_per_fuel, op, v + v1 > 0, dt, history);
        const double fuel_rate = rates.fuel, co2_rate = rates.co2;
        const double deficit = target - v1;
        // Into the step's phase only; the whole-cycle summary is the sum of the phases (below).
        accumulate(phase >= 0 ? res.phases[phase] : res.total, op, dt, step_distance, deficit, fuel_map_rate * dt,
                   fuel_rate * dt, co2_rate * dt, shifted);
        if (row) {
            record_step<false>(row + k, n, cycle.time_s[k + 1], dt, distance_m, target, v, v1, cycle.grade[k], phase,
                               op, fuel_map_rate, fuel_rate, co2_rate, deficit);
        }
        v = v1;
    }
    if (row) record_cycle_columns(row, cycle);
    auto finish = [](Summary& s) {
        s.mean_speed_kmh = s.duration_s > 0 ? s.distance_km / (s.duration_s / 3600.0) : 0.0;
    };
    for (const auto& p : res.phases) merge(res.total, p);
    finish(res.total);
    res.total.fuel_map_outside_steps = state.fuel_map_outside_steps;
    res.total.full_load_exceeded_steps = shift.full_load_exceeded_steps();
    for (auto& p : res.phases) finish(p);
}

}  // namespace

double Summary::ledger_residual_kwh() const {
    double sum = 0;
    for (double e : energy_kwh) sum += e;
    return engine_kwh - sum;
}

Result simulate(const PreparedVehicle& pv, const Cycle& cycle, bool record_steps) {
    check_cycle(cycle);
    Result res;
    res.options = pv.options;
    res.options.record_steps = record_steps;
    res.payload_kg = pv.payload_kg;
    res.mass_kg = pv.road.mass_kg;
    res.fuel = pv.vehicle->engine.fuel;
    res.rolling_resistance_coefficient = pv.road.rolling_resistance_coefficient;
    res.engine_inertia_kgm2 = pv.engine.inertia_kgm2;
    const DriverModel driver_model = pv.options.model.driver;
    if (cycle.distance_based()) {
        const AccelerationLimits& limits = cycle.acceleration ? *cycle.acceleration : declaration_truck_acceleration();
        if (driver_model != DriverModel::Trace) {
            res.options.model.driver = DriverModel::Vecto;
            simulate_distance(pv, *cycle.distance, limits, record_steps, res);
            return res;
        }
        // The HES driver on a distance cycle: the cycle's time trace by the acceleration limits.
        const Cycle trace = time_trace(*cycle.distance, limits);
        res.options.model.driver = DriverModel::Trace;
        if (record_steps) res.steps.resize(static_cast<Eigen::Index>(trace.steps()), kStepColumnCount);
        TraceFollower driver(trace);
        HesShiftRules shift(pv);
        run_cycle(pv, trace, shift, driver, record_steps, res);
        return res;
    }
    if (driver_model == DriverModel::Vecto)
        throw InputError("model.driver", "vecto drives distance-based cycles (.vdri); this cycle is time-based (use trace)");
    res.options.model.driver = DriverModel::Trace;
    if (record_steps) res.steps.resize(static_cast<Eigen::Index>(cycle.steps()), kStepColumnCount);
    TraceFollower driver(cycle, pv.options.model.trace_follow == TraceFollow::Distance);
    if (pv.options.model.impose_gears && !cycle.gear.empty()) {
        ImposedGears shift(pv, cycle);
        run_cycle(pv, cycle, shift, driver, record_steps, res);
    } else if (pv.options.model.shift_strategy == ShiftStrategyModel::Vecto) {
        VectoShiftStrategy shift(pv);
        run_cycle(pv, cycle, shift, driver, record_steps, res);
    } else {
        HesShiftRules shift(pv);
        run_cycle(pv, cycle, shift, driver, record_steps, res);
    }
    return res;
}

Result simulate(const Vehicle& vehicle, const Cycle& cycle, const Options& options) {
    check_cycle(cycle);
    return simulate(*prepare(vehicle, options), cycle, options.record_steps);
}

const char* energy_term_name(int term) {
#define HES_NAME(id, name) name,
    static const char* names[kEnergyTermCount] = {HES_ENERGY_TERMS(HES_NAME)};
#undef HES_NAME
    return term >= 0 && term < kEnergyTermCount ? names[term] : "?";
}

const char* step_column_name(int c) {
    static const std::vector<std::string> names = [] {
        std::vector<std::string> v;
#define HES_COLUMN_NAME(id, name, kind, value) v.emplace_back(name);
        HES_STEP_COLUMNS_HEAD(HES_COLUMN_NAME)
        for (int t = 0; t < kEnergyTermCount; ++t) v.emplace_back(std::string(energy_term_name(t)) + "_kw");
        HES_STEP_COLUMNS_TAIL(HES_COLUMN_NAME)
#undef HES_COLUMN_NAME
        return v;
    }();
    return c >= 0 && c < kStepColumnCount ? names[c].c_str() : "?";
}

ColumnKind step_column_kind(int c) {
    static const std::vector<ColumnKind> kinds = [] {
        std::vector<ColumnKind> v;
#define HES_COLUMN_KIND(id, name, kind, value) v.push_back(ColumnKind::kind);
        HES_STEP_COLUMNS_HEAD(HES_COLUMN_KIND)
        for (int t = 0; t < kEnergyTermCount; ++t) v.push_back(ColumnKind::Real);
        HES_STEP_COLUMNS_TAIL(HES_COLUMN_KIND)
#undef HES_COLUMN_KIND
        return v;
    }();
    return c >= 0 && c < kStepColumnCount ? kinds[c] : ColumnKind::Real;
}

}  // namespace hes
