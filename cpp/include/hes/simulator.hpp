// The backward-looking simulation: per step, road loads -> wheel -> final drive -> retarder ->
// gearbox (shift state machine) -> clutch -> engine, with the gear and speed-reduction retry when
// the engine cannot deliver, fuel from the map with the WHTC correction, and the energy ledger.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "hes/cycle.hpp"
#include "hes/vehicle.hpp"

namespace hes {

// The terms of the energy ledger (paper eq. 24, plus the slipping-clutch loss at launch). Their
// sum is the engine's crankshaft energy, to round-off.
enum EnergyTerm : int {
    kAirDrag, kRollingResistance, kGrade, kAcceleration, kWheelInertia, kBrake, kAxleLoss,
    kRetarderLoss, kGearboxLoss, kClutchLoss, kEngineInertia, kAuxiliaries, kEnergyTermCount
};
const char* energy_term_name(int term);  // e.g. "air_drag"

// Columns of the per-step table; names carry units as written to files.
enum StepColumn : int {
    kTime, kStepDuration, kDistance, kTargetSpeed, kSpeed, kAcceleration_, kGradePercent, kPhase, kGear,
    kClutchState, kEngineSpeed, kEngineTorque, kFullLoadTorque, kDragTorque,
    kPowerFirst,  // kEnergyTermCount power columns follow, then the engine power
    kEnginePower = kPowerFirst + kEnergyTermCount,
    kFuelMapRate, kFuelRate, kCo2Rate, kSpeedReduced, kStepColumnCount
};
const char* step_column_name(int column);  // e.g. "engine_speed_rpm"

enum ClutchState : int { kClutchEngaged = 0, kClutchSlipping = 1, kClutchOpen = 2 };

struct Options {
    bool record_steps = true;
    // WHTC weights for steps whose phase is not urban/rural/motorway (or a cycle without phases).
    double whtc_weight_urban = 1.0 / 3, whtc_weight_rural = 1.0 / 3, whtc_weight_motorway = 1.0 / 3;
};

struct Summary {
    std::string phase;  // "" for the whole cycle
    int steps = 0;
    double duration_s = 0, distance_km = 0, mean_speed_kmh = 0;
    double fuel_map_g = 0;  // before the WHTC correction
    double fuel_g = 0;      // after it; the basis of CO2 and fuel economy
    double co2_g = 0;
    double energy_kwh[kEnergyTermCount] = {};
    double engine_kwh = 0, engine_positive_kwh = 0, engine_negative_kwh = 0;
    double reduced_speed_time_s = 0, reduced_speed_distance_km = 0, max_speed_deficit_kmh = 0;
    int reduced_speed_steps = 0, gear_shifts = 0;
    double ledger_residual_kwh() const;
};

struct Result {
    Eigen::ArrayXXd steps;       // steps x kStepColumnCount (empty when !record_steps)
    Summary total;
    std::vector<Summary> phases; // in order of first appearance
    double payload_kg = 0, mass_kg = 0;
    FuelType fuel = FuelType::Diesel;
    Options options;
};

Result simulate(const Vehicle& vehicle, const Cycle& cycle, const Options& options = {});

}  // namespace hes
