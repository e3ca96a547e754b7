// The backward-looking simulation: per step, road loads -> wheel -> final drive -> retarder ->
// gearbox -> clutch -> engine -> fuel (cpp/src/powertrain/), the gear from a shift strategy and
// the end speed from a driver (cpp/src/control/), the energy ledger and the step table
// (cpp/src/simulate.cpp). hes/prepared.hpp prepares a vehicle once for many runs.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "hes/cycle.hpp"
#include "hes/fields.hpp"
#include "hes/options.hpp"
#include "hes/vehicle.hpp"

namespace hes {

enum ClutchState : int { kClutchEngaged = 0, kClutchSlipping = 1, kClutchOpen = 2 };

// The summary of the cycle or of one phase; the accumulated fields come from HES_SUMMARY_FIELDS
// (hes/fields.hpp).
struct Summary {
    std::string phase;  // "" for the whole cycle
#define HES_SUMMARY_MEMBER(name, type, merge, step) type name = 0;
    HES_SUMMARY_FIELDS(HES_SUMMARY_MEMBER)
#undef HES_SUMMARY_MEMBER
    double mean_speed_kmh = 0;
    double energy_kwh[kEnergyTermCount] = {};
    int fuel_map_outside_steps = 0;    // triangulated lookup outside the map: bilinear value used
    int full_load_exceeded_steps = 0;  // imposed gears: steps the engine could not deliver (kept as imposed)
    double ledger_residual_kwh() const;
};

// One row per step, stored column-major: each column is one contiguous array (Python gets the
// columns as numpy views without a copy), preallocated and written in place in the hot loop.
using StepTable = Eigen::Array<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor>;

struct Result {
    StepTable steps;             // steps x kStepColumnCount (empty when !record_steps)
    Summary total;
    std::vector<Summary> phases; // in order of first appearance
    double payload_kg = 0, mass_kg = 0;
    double rolling_resistance_coefficient = 0;  // as simulated (per-axle model: for this mass)
    double engine_inertia_kgm2 = 0;
    FuelType fuel = FuelType::Diesel;
    Options options;
};

// prepare() then simulate(prepared, ...) (hes/prepared.hpp) in one call.
Result simulate(const Vehicle& vehicle, const Cycle& cycle, const Options& options = {});

}  // namespace hes
