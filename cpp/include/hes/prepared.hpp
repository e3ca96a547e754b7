// A prepared vehicle: everything derived from a vehicle and its options once (inverted and
// triangulated maps, per-axle rolling resistance, crosswind table, engine inertia, clutch and
// shift thresholds), immutable, and shared by any number of threads simulating at once. The
// per-run state (operating point, engine history, lookup cursors) lives in each run.
//
//     auto p = hes::prepare(vehicle, options);            // once
//     hes::Result r = hes::simulate(*p, cycle);           // any number of times, from any thread
//     auto rs = hes::simulate_many(*p, {&cycle}, variants, 2);  // variants on a thread pool
#pragma once

#include <cstddef>
#include <functional>
#include <memory>
#include <vector>

#include "hes/cycle.hpp"
#include "hes/lookup/curve.hpp"
#include "hes/lookup/triangulated_map.hpp"
#include "hes/options.hpp"
#include "hes/vehicle.hpp"

namespace hes {

struct Result;

// How a driveline stage's loss is looked up, chosen when the stage is prepared: an efficiency or
// a row map (both in GearStage), or VECTO's triangulated inverse map.
enum class StageLoss { Efficiency, RowMap, Triangulated };

// A gear or the final drive as the step uses it.
struct Stage {
    const GearStage* gear = nullptr;                 // ratio, efficiency or row maps
    std::shared_ptr<const TriangulatedMap> inverse;  // (w_in, T_out) -> T_in, Triangulated only
    StageLoss loss = StageLoss::Efficiency;
    double ratio = 1;
};

// Road loads (eq. 2-7): the vehicle's mass, its rolling and air resistance as simulated.
struct RoadLoadParams {
    double mass_kg = 0;
    double rolling_resistance_coefficient = 0;  // as simulated (per-axle model: for this mass)
    double cda_m2 = 0;
    std::shared_ptr<const Curve1D> crosswind;   // k(v) over m/s
    bool vecto_air_drag = false;                // k extrapolated above the table, exact step-mean power
    double wheel_radius_m = 0, wheels_inertia_kgm2 = 0;
    // From the above (derive_road_constants), as the road-load expressions compute them:
    double rolling_force_n = 0;  // rolling resistance coefficient x m g, times cos(angle) on a slope
    double weight_n = 0;         // m g
    double air_drag_n_s2pm2 = 0; // rho / 2 x CdA, times the crosswind factor and v^2
};
// Computes the derived road-load constants after mass, rolling resistance or CdA change.
void derive_road_constants(RoadLoadParams& r);

struct ClutchParams {
    ClutchModel model = ClutchModel::Paper;
    double vecto_slip_k = 0;  // VECTO's slip-speed factor, from idle and rated speed
};

struct EngineParams {
    const Engine* engine = nullptr;
    double inertia_kgm2 = 0;                         // as simulated (file or VECTO's formula)
    std::shared_ptr<const TriangulatedMap> fuel_tri; // (Nm, rpm) -> kg/s, VECTO's fuel-map lookup
    bool end_of_step = false;                        // StepScheme::VectoEndOfStep: inertia from end speeds
    bool limits_share_axis = false;                  // full-load and drag curves on the same speed points
    double aux_power_w = 0;
};

// A shift line of VECTO's shift strategy as engine speed over gearbox-input torque: piecewise
// linear through rising torques, extended along its end segments.
struct ShiftLine {
    std::vector<double> torque_nm, speed;  // speed in rad/s
    double speed_at(double t) const;
};

// One gear's shift polygon (notes 5.2): below the down line (left of it, or below `idle`) shift
// down; above the up line (right of it, or above `top`) shift up.
struct ShiftPolygon {
    ShiftLine down, up;
    double idle = 0, top = 0;
    bool below_down(double w, double t) const { return w < idle || w < down.speed_at(t); }
    bool above_up(double w, double t) const { return w > top || w > up.speed_at(t); }
};

// The corner speeds VECTO's polygons are built from (notes 5.2), all rad/s.
struct PolygonCorners {
    double t_max = 0, p_max = 0, n_lo = 0, n_pref = 0, n_95h = 0;
};
PolygonCorners polygon_corners(const Curve1D& full_load, double idle_speed);
ShiftPolygon computed_polygon(const Curve1D& full_load, double idle_speed);

struct PreparedVehicle {
    std::shared_ptr<const Vehicle> vehicle;  // the parameters as loaded (loading applied)
    Options options;
    // The run's loading and what it changes (a variant may differ from the vehicle file).
    double payload_fraction = 0, payload_kg = 0;
    int passengers = 0;
    RoadLoadParams road;
    std::shared_ptr<const GearStage> final_drive_gear;  // set when a variant changed the ratio
    Stage final_drive;
    std::vector<Stage> gears;  // gear 1 at index 0
    ClutchParams clutch;
    EngineParams engine;
    std::vector<ShiftPolygon> shift_polygons;  // per gear (gear 1 at index 0), VECTO's shift strategy
};

// Parameter variants a batch can run over one prepared vehicle; each equals the same change made
// in the vehicle file. Negative (or 0 for the positive quantities) keeps the prepared value.
struct Variant {
    double payload_fraction = -1;
    int passengers = -1;
    double cda_m2 = 0;
    double rolling_resistance_coefficient = 0;
    double final_drive_ratio = 0;
};

// Validates (InputError naming the field) and prepares. Throws like simulate() would.
std::shared_ptr<const PreparedVehicle> prepare(const Vehicle& vehicle, const Options& options);
// A variant of a prepared vehicle; shares every table the variant does not change.
std::shared_ptr<const PreparedVehicle> prepare(const PreparedVehicle& base, const Variant& variant);
// The vehicle parameters with a variant applied (for reports): what the vehicle file would hold.
Vehicle apply_variant(const Vehicle& vehicle, const Variant& variant);

// One run; record_steps as in Options.
Result simulate(const PreparedVehicle& prepared, const Cycle& cycle, bool record_steps);

// Many runs over one prepared vehicle, on `threads` std::threads (0: the machine's cores). Pairs
// cycles[i] with variants[i]; a single cycle (or a single variant, or none) is used for every
// run. Results come in input order and are bit-identical to serial runs.
std::vector<Result> simulate_many(const PreparedVehicle& prepared, const std::vector<const Cycle*>& cycles,
                                  const std::vector<Variant>& variants, unsigned threads, bool record_steps);

// The pool under simulate_many (and the summary table): checks the pairing and the variants as
// simulate_many does, then calls run(i, vehicle, cycle) once for every run i on `threads`
// std::threads (0: the machine's cores), `vehicle` being the prepared vehicle with run i's
// variant. Runs are handed out one at a time from an atomic counter; everything a run writes
// belongs to that run. The first exception in input order is rethrown after all threads end.
// Returns the number of runs.
using RunFunction = std::function<void(std::size_t run, const PreparedVehicle& vehicle, const Cycle& cycle)>;
std::size_t for_each_run(const PreparedVehicle& prepared, const std::vector<const Cycle*>& cycles,
                         const std::vector<Variant>& variants, unsigned threads, const RunFunction& run);
// The number of runs simulate_many's pairing gives (InputError as simulate_many for a bad pairing).
std::size_t run_count(const std::vector<const Cycle*>& cycles, const std::vector<Variant>& variants);

}  // namespace hes
