// What both simulation loops (the time-based run_cycle in simulate.cpp, the distance-based one
// in simulate_distance.cpp) share: the WHTC factor of a phase, a step into its phase's summary
// and into the step table (both generated from hes/fields.hpp), the merge of phases.
#pragma once

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>

#include "hes/prepared.hpp"
#include "hes/simulator.hpp"
#include "hes/units.hpp"
#include "powertrain/operating_point.hpp"

namespace hes {

namespace {

// A strategy that keeps time at rest takes the step's start (VECTO's); the others need not.
template <class Shift>
auto at_rest(Shift& s, double t0) -> decltype(s.at_rest(t0), void()) { s.at_rest(t0); }
template <class Shift>
void at_rest(Shift& s, ...) { s.at_rest(); }

inline double whtc_factor(const Engine& e, const Options& o, std::string phase) {
    // Phase names match whatever their case ("Urban", "urban").
    std::transform(phase.begin(), phase.end(), phase.begin(), [](unsigned char c) { return std::tolower(c); });
    const bool by_phase = o.model.whtc == WhtcWeighting::ByPhase;
    if (by_phase && phase == "urban") return e.whtc_urban;
    if (by_phase && phase == "rural") return e.whtc_rural;
    if (by_phase && phase == "motorway") return e.whtc_motorway;
    return o.whtc_weight_urban * e.whtc_urban + o.whtc_weight_rural * e.whtc_rural + o.whtc_weight_motorway * e.whtc_motorway;
}

// A step's fuel and CO2 rates (kg/s): the map's rate, with the WHTC correction, and CO2 counted
// from the fuel before (VECTO 3.0.1) or after that correction.
struct StepRates {
    double fuel_map = 0, fuel = 0, co2 = 0;
};

// The step's rates, and the engine's history moved past the step: the time in a traction
// interruption (and the power just before it), the engine speed and power.
inline StepRates close_step(double fuel_map_rate, double whtc, bool co2_from_map, double co2_per_fuel, const OperatingPoint& op,
                            bool moving, double dt, EngineHistory& history) {
    StepRates r;
    r.fuel_map = fuel_map_rate;
    r.fuel = fuel_map_rate * whtc;
    r.co2 = (co2_from_map ? fuel_map_rate : r.fuel) * co2_per_fuel;
    const bool in_neutral = op.gear == 0 && moving;
    if (in_neutral && history.neutral_elapsed_s == 0) history.power_before_neutral = history.power;
    history.neutral_elapsed_s = in_neutral ? history.neutral_elapsed_s + dt : 0.0;
    history.speed = op.engine_speed;
    history.power = op.p_engine;
    return r;
}

inline void merge_field(int& into, int v, std::true_type /*sum*/) { into += v; }
inline void merge_field(double& into, double v, std::true_type /*sum*/) { into += v; }
inline void merge_field(double& into, double v, std::false_type /*max*/) { into = std::max(into, v); }
using Sum = std::true_type;
using Max = std::false_type;

// A step's ledger powers (W) over dt into energies (kWh), term by term. The arrays never overlap
// (restrict lets the compiler add two terms per instruction; each term's arithmetic is unchanged).
inline void add_energy(double* __restrict kwh, const double* __restrict p, double dt) {
    for (int t = 0; t < kEnergyTermCount; ++t) kwh[t] += p[t] * dt * kJouleToKwh;
}

// One step into its phase's summary, from HES_SUMMARY_FIELDS.
inline void accumulate(Summary& s, const OperatingPoint& op, double dt, double distance_m, double deficit_mps,
                double fuel_map_kg, double fuel_kg, double co2_kg, bool shifted) {
    const bool reduced = deficit_mps > kSpeedTolerance;
    const double e_kwh = op.p_engine * dt * kJouleToKwh;
    add_energy(s.energy_kwh, op.p, dt);
#define HES_ACCUMULATE(name, type, merge, step) merge_field(s.name, step, merge{});
    HES_SUMMARY_FIELDS(HES_ACCUMULATE)
#undef HES_ACCUMULATE
    (void)fuel_map_kg, (void)fuel_kg, (void)co2_kg, (void)shifted, (void)reduced;
}

inline void merge(Summary& into, const Summary& s) {
    for (int t = 0; t < kEnergyTermCount; ++t) into.energy_kwh[t] += s.energy_kwh[t];
#define HES_MERGE(name, type, merge, step) merge_field(into.name, s.name, merge{});
    HES_SUMMARY_FIELDS(HES_MERGE)
#undef HES_MERGE
}

inline void check_cycle(const Cycle& c) {
    if (c.distance_based()) {
        if (c.distance->rows() < 2) throw InputError("cycle", "needs at least 2 rows");
        return;
    }
    if (c.samples() < 2) throw InputError("cycle", "needs at least 2 samples");
    if (c.speed_mps.size() != c.samples() || c.grade.size() != c.samples() || c.phase.size() != c.samples())
        throw InputError("cycle", "columns differ in length");
}

// The step table's columns that are the cycle's alone (end time, step length, grade, phase):
// a time-based loop writes them for all steps at once (record_cycle_columns), not per step.
constexpr bool cycle_column(int id) { return id == kTime || id == kStepDuration || id == kGradePercent || id == kPhase; }

// One row of the step table, from HES_STEP_COLUMNS_* (hes/fields.hpp): column c of this step
// is at[c * stride] (the table is column-major). With_cycle false: all but the cycle's columns
// (record_cycle_columns writes those).
template <bool with_cycle = true>
inline void record_step(double* at, std::size_t stride, double t1, double dt, double distance_m, double target, double v0, double v1,
                        double grade, int phase, const OperatingPoint& op, double fuel_map_rate, double fuel_rate,
                        double co2_rate, double deficit) {
#define HES_RECORD(id, name, kind, value) \
    if (with_cycle || !cycle_column(id)) at[id * stride] = value;
    HES_STEP_COLUMNS_HEAD(HES_RECORD)
    for (int t = 0; t < kEnergyTermCount; ++t) at[(kPowerFirst + t) * stride] = op.p[t] * 1e-3;
    HES_STEP_COLUMNS_TAIL(HES_RECORD)
#undef HES_RECORD
}

// The cycle's columns of a time-based run's table (n steps, column-major), after the loop and a
// column at a time: each from its definition in HES_STEP_COLUMNS_HEAD, as record_step writes it.
inline void record_cycle_columns(double* table, const Cycle& cycle) {
    const std::size_t n = cycle.steps();
    const double* time = cycle.time_s.data();
    const double* grades = cycle.grade.data();
    const int* phases = cycle.phase.data();
    // What the other columns' definitions name (those columns are not written here).
    const OperatingPoint op{};
    const double distance_m = 0, target = 0, v0 = 0, v1 = 0;
#define HES_CYCLE_COLUMN(id, name, kind, value)                                           \
    if (cycle_column(id)) {                                                               \
        double* __restrict out = table + id * n;                                          \
        for (std::size_t k = 0; k < n; ++k) {                                             \
            const double t1 = time[k + 1], dt = time[k + 1] - time[k], grade = grades[k]; \
            const int phase = phases[k];                                                  \
            (void)t1, (void)dt, (void)grade, (void)phase;                                 \
            out[k] = value;                                                               \
        }                                                                                 \
    }
    HES_STEP_COLUMNS_HEAD(HES_CYCLE_COLUMN)
#undef HES_CYCLE_COLUMN
}

inline std::uint64_t bits(double x) {
    std::uint64_t b;
    std::memcpy(&b, &x, sizeof b);
    return b;
}

}  // namespace

}  // namespace hes
