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
// traction_shortfall is the power a disengaged driveline (an imposed neutral while moving) would
// have needed to follow the speed trace; it stays 0 otherwise.
enum EnergyTerm : int {
    kAirDrag, kRollingResistance, kGrade, kAcceleration, kWheelInertia, kBrake, kAxleLoss,
    kRetarderLoss, kGearboxLoss, kGearboxInertia, kClutchLoss, kEngineInertia, kAuxiliaries,
    kTractionShortfall, kEnergyTermCount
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

// Model options. The defaults are the paper's HES; the alternatives reproduce VECTO 3.0.1
// (vecto-model-notes; docs/model.md lists what each changes). Every run records its choices.
enum class RollingResistanceModel { Paper, VectoAxles };     // f_r as given | per axle with load correction
enum class AirDragModel { Paper, Vecto };                    // k held above 100 km/h | VECTO: extrapolated, exact step-mean power
enum class EngineInertiaModel { File, Vecto };               // the file's | 1.71 + 0.27 V[l]
enum class MapLookup { Bilinear, VectoTriangulated };        // row-wise bilinear | Delaunay (VECTO; no loss outside a loss map)
enum class Co2Basis { Paper, Vecto301, Vecto22 };            // 3.146/2.772 x corrected fuel | 3.16 x map fuel | 3.16 x corrected fuel
enum class StepScheme { MeanSpeed, VectoEndOfStep };         // powers at the step-mean speed | driveline at the end speed
enum class ClutchModel { Paper, Vecto };                     // slip at idle with a loss | VECTO's slip speed, power conserved
enum class WhtcWeighting { ByPhase, Weights };               // phase factor where named | the weights for every step

struct ModelOptions {
    RollingResistanceModel rolling_resistance = RollingResistanceModel::Paper;
    AirDragModel air_drag = AirDragModel::Paper;
    EngineInertiaModel engine_inertia = EngineInertiaModel::File;
    MapLookup loss_maps = MapLookup::Bilinear;
    MapLookup fuel_map = MapLookup::Bilinear;
    Co2Basis co2 = Co2Basis::Paper;
    StepScheme step = StepScheme::MeanSpeed;
    ClutchModel clutch = ClutchModel::Paper;
    WhtcWeighting whtc = WhtcWeighting::ByPhase;
    double gearbox_inertia_kgm2 = 0;  // at the gearbox input; VECTO declaration uses 0
    bool impose_gears = true;         // use the cycle's gear column when it has one
};

// "paper" (the defaults) or "vecto" (every VECTO 3.0.1 alternative); then key=value overrides,
// e.g. "fuel_map=bilinear". Throws InputError naming the key.
ModelOptions model_preset(const std::string& name);
void set_model_option(ModelOptions& m, const std::string& key, const std::string& value);
std::vector<std::pair<std::string, std::string>> describe(const ModelOptions& m);

struct Options {
    bool record_steps = true;
    // WHTC weights (urban, rural, motorway) for steps outside named phases, or for every step
    // with WhtcWeighting::Weights (VECTO's per-mission weighting).
    double whtc_weight_urban = 1.0 / 3, whtc_weight_rural = 1.0 / 3, whtc_weight_motorway = 1.0 / 3;
    ModelOptions model;
};

// Validates (non-negative, summing to 1) and sets the WHTC weights; InputError "whtc_weights".
void set_whtc_weights(Options& o, double urban, double rural, double motorway);
// The model preset, then KEY=VALUE overrides: the form both command lines and Python take.
void set_model(Options& o, const std::string& preset, const std::vector<std::pair<std::string, std::string>>& overrides);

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
    int fuel_map_outside_steps = 0;    // triangulated lookup outside the map: bilinear value used
    int full_load_exceeded_steps = 0;  // imposed gears: steps the engine could not deliver (kept as imposed)
    double ledger_residual_kwh() const;
};

// One row per step, written row by row in the hot loop, so stored row-major.
using StepTable = Eigen::Array<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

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

Result simulate(const Vehicle& vehicle, const Cycle& cycle, const Options& options = {});

}  // namespace hes
