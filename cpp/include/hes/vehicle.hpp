// The vehicle's parameters as the simulation uses them: SI units (m, s, kg, N, Nm, rad/s, W, kg/s),
// every table already validated and turned into a lookup. Built only by load_vehicle_json
// (vehicle_json.cpp), so validation lives in one place. Nothing here changes during a run: the
// per-run state (operating point, engine history, lookup cursors) lives in the simulation, and
// what is derived from a vehicle and its options once lives in hes/prepared.hpp.
#pragma once

#include <algorithm>
#include <optional>
#include <string>
#include <vector>

#include "hes/lookup/curve.hpp"
#include "hes/lookup/row_map.hpp"
#include "hes/units.hpp"

namespace hes {

enum class VehicleCategory { RigidTruck, Tractor, Bus };
enum class FuelType { Diesel, Cng };
// A bus's service (Table 2 weights city buses apart from the rest); None for trucks and tractors.
enum class BusService { None, City, InterCity, Express, Ordinary };
enum class RetarderPosition { None, GearboxOutput, GearboxInput };

const char* to_string(VehicleCategory c);
const char* to_string(FuelType f);
const char* to_string(BusService s);  // "" for None
const char* to_string(RetarderPosition p);

// A gear stage (gear or final drive): ratio = input speed / output speed, and its losses either
// as a constant efficiency or as a torque-loss map over input speed and input torque (VECTO's
// .vtlm convention: T_out = (T_in - T_loss) * ratio).
class GearStage {
public:
    GearStage() = default;
    static GearStage with_efficiency(double ratio, double efficiency);
    // Map axes in rad/s and Nm. The map must be invertible: T_in - T_loss increasing in T_in.
    static GearStage with_loss_map(double ratio, const std::vector<double>& input_speed_radps,
                                   const std::vector<double>& input_torque_nm,
                                   const std::vector<double>& torque_loss_nm, const std::string& field);

    double ratio() const { return ratio_; }
    bool has_loss_map() const { return has_map_; }
    double efficiency() const { return efficiency_; }
    const RowMap& loss_map() const { return loss_by_input_; }

    // Backward: the input torque that yields `output_torque` at input speed `input_speed`.
    double input_torque(double input_speed, double output_torque, RowMapCursor& c) const {
        if (!has_map_) return output_torque >= 0 ? output_torque / (ratio_ * efficiency_) : output_torque * efficiency_ / ratio_;
        // A loss is never negative, whatever the interpolation between rows gives.
        return std::max(input_by_output_(input_speed, output_torque, c), output_torque / ratio_);
    }
    // Forward: the output torque for a given input torque.
    double output_torque(double input_speed, double input_torque, RowMapCursor& c) const {
        if (!has_map_) return input_torque >= 0 ? input_torque * ratio_ * efficiency_ : input_torque * ratio_ / efficiency_;
        return (input_torque - std::max(0.0, loss_by_input_(input_speed, input_torque, c))) * ratio_;
    }

private:
    double ratio_ = 1.0;
    double efficiency_ = 1.0;
    bool has_map_ = false;
    RowMap loss_by_input_;   // (w_in, T_in) -> T_loss
    RowMap input_by_output_; // (w_in, T_out) -> T_in, the inverse built at load time
};

// Shift parameters of one gear (paper 2.2.2.4); the reserves and the delay default to the
// gearbox-level values.
struct GearShiftParameters {
    double upshift_threshold = 0;         // upshift when n_engine / n_rated rises above this
    double downshift_threshold = 0;       // downshift when n_engine / n_rated falls below this
    double torque_reserve = 0.2;          // fraction of full load kept free after an upshift from this gear
    double skip_gear_torque_reserve = 0.35;
    double shift_delay_s = 2.0;           // minimum time in this gear before a normal shift
};

struct Engine {
    FuelType fuel = FuelType::Diesel;
    double displacement_m3 = 0;
    double idle_speed = 0;     // rad/s
    double rated_speed = 0;    // rad/s, speed of maximum power on the full-load curve
    double max_power_w = 0;
    double max_speed = 0;      // rad/s, last point of the full-load curve
    double inertia_kgm2 = 0;
    Curve1D full_load_torque;  // Nm over rad/s
    Curve1D drag_torque;       // Nm (negative) over rad/s
    Curve1D pt1_s;             // full-load build-up time constant (s) over rad/s; empty: not given
    RowMap fuel_map;           // kg/s over (rad/s, Nm)
    double whtc_urban = 1, whtc_rural = 1, whtc_motorway = 1;
    double co2_per_fuel = 0;   // kg CO2 per kg fuel (carbon balance)
};

// How the gearbox shifts, for VECTO's shift strategy: a manual box (the driver declutches) or an
// automated manual box (AMT). Both interrupt traction while shifting (MT 2 s, AMT 1 s by default).
enum class GearboxType { Amt, Mt };

// A given shift polygon (VECTO's .vgbs) of one gear: rising engine torques at the gearbox input
// with the down- and upshift engine speeds at each (rad/s). Empty: computed from the full-load curve.
struct GivenShiftPolygon {
    std::vector<double> torque_nm, downshift_speed, upshift_speed;
};

struct Gearbox {
    std::vector<GearStage> gears;                 // gear 1 at index 0
    std::vector<GearShiftParameters> shift;       // per gear, same indexing
    std::vector<GivenShiftPolygon> polygons;      // per gear, same indexing (VECTO's shift strategy only)
    GearboxType type = GearboxType::Amt;
    double traction_interruption_s = 1.0;         // no traction while shifting (VECTO's shift strategy only)
    bool early_upshift = true;                    // VECTO's early upshift (default: AMT only)
    double torque_reserve = 0.2;                  // fraction of full load kept free after an upshift
    double skip_gear_torque_reserve = 0.35;       // larger reserve for a +2 upshift
    double shift_delay_s = 2.0;
    double start_torque_reserve = 0.2;
    int start_gear = 0;                           // 0: chosen at each launch
    bool skip_gears = true;                       // only used on boxes of more than 7 gears
};

struct Retarder {
    RetarderPosition position = RetarderPosition::None;
    double ratio = 1.0;     // rotor speed / shaft speed
    Curve1D loss_torque;    // Nm at the rotor over rotor speed (rad/s)
};

// One axle for VECTO's rolling-resistance model: ISO 28580 coefficient and test load, tyres on
// the axle (2 single, 4 twin), share of the vehicle mass it carries.
struct Axle {
    double rrc_iso = 0;
    double fz_iso_n = 0;
    int tyres = 2;
    double load_share = 0;
};

struct Vehicle {
    std::string name;
    VehicleCategory category = VehicleCategory::RigidTruck;
    double curb_mass_kg = 0;
    double max_payload_kg = 0;
    double payload_fraction = 0.5;
    int passengers = 0;
    double payload_kg = 0;      // max_payload * fraction + 65 kg * passengers
    double mass_kg = 0;         // curb + payload
    BusService bus_service = BusService::None;
    double frontal_area_m2 = 0;  // 0: not given (needed only by the eq. 23 air-drag approximation)
    double cda_m2 = 0;
    Curve1D crosswind_factor;   // k(v) of eq. 3 over vehicle speed (m/s)
    std::string crosswind_model;
    double rolling_resistance_coefficient = 0;
    double wheel_radius_m = 0;  // effective (dynamic) radius used in eq. 4-7
    double wheels_inertia_kgm2 = 0;
    std::string wheels_inertia_source;  // empty: given in the file; else how it was derived from the tyre
    std::vector<Axle> axles;    // optional (truck and trailer), shares sum to 1
    double aux_power_w = 0;
    Engine engine;
    Gearbox gearbox;
    GearStage final_drive;
    Retarder retarder;
    // Suspicious-but-valid input found while loading (docs/robustness.md, rule 9), "field: reason";
    // a run adds them to its warnings.
    std::vector<std::string> warnings;
};

// Per-wheel inertia from the tyre diameter D (m) when the file omits wheels_inertia_kgm2:
// I = a D^b kg m2, least squares on log I over VECTO's declaration Wheels.csv (40 tyres; rms
// relative residual 17 %, max 55 %), fitted by tools/fit_wheel_inertia.py.
constexpr double kWheelInertiaFitA = 12.38;
constexpr double kWheelInertiaFitB = 4.068;

// Parses and validates a native vehicle file (JSON text). Throws InputError naming the field.
Vehicle load_vehicle_json(const std::string& json_text);
Vehicle load_vehicle_file(const std::string& path);

// Overrides applied at load time (certification runs fix them): an empty optional keeps the
// file's value. A given value obeys the vehicle file's rule for that field (payload_fraction in
// [0, 1], passengers a whole number in [0, 1000]); check_loading throws InputError otherwise
// (NaN and infinity included), with the same message from every front end.
struct LoadingOverride {
    std::optional<double> payload_fraction;
    std::optional<double> passengers;  // a double so that 2.5 or 1e9 reach the check, not a cast
};
void check_loading(const LoadingOverride& o);
void apply_loading(Vehicle& v, const LoadingOverride& o);

// VECTO's total RRC: sum_i s_i RRC_i (s_i m g / (w_i Fz_i))^(beta - 1), beta = 0.9 (notes 3.2).
double vecto_rolling_resistance(const std::vector<Axle>& axles, double mass_kg);

// k(v) from VECTO's declaration crosswind model (vecto-model-notes 3.3), as a factor on CdA.
Curve1D vecto_crosswind_factor(VehicleCategory category, double cda_m2);

}  // namespace hes
