// The tables every output is generated from: the energy-ledger terms, the per-step columns and
// the summary fields. A new column is one line here (name with its unit, kind, and the expression
// that fills it in the step recorder, over the names the recorder has in scope); the CSV writer,
// the bindings' column list and the Python column types all follow. A new summary field is one
// line in HES_SUMMARY_FIELDS (the Summary member, its per-step accumulation, the merge of phases)
// and one in HES_SUMMARY_DOCUMENT (its place in summary.json).
#pragma once

namespace hes {

// The terms of the energy ledger (paper eq. 24, plus the slipping-clutch loss at launch). Their
// sum is the engine's crankshaft energy, to round-off. traction_shortfall is the power a
// disengaged driveline (an imposed neutral while moving) would have needed to follow the speed
// trace; it stays 0 otherwise.
#define HES_ENERGY_TERMS(X)                                                                                      \
    X(kAirDrag, "air_drag") X(kRollingResistance, "rolling_resistance") X(kGrade, "grade")                       \
    X(kAcceleration, "acceleration") X(kWheelInertia, "wheel_inertia") X(kBrake, "brake")                        \
    X(kAxleLoss, "axle_loss") X(kRetarderLoss, "retarder_loss") X(kGearboxLoss, "gearbox_loss")                  \
    X(kGearboxInertia, "gearbox_inertia") X(kClutchLoss, "clutch_loss") X(kEngineInertia, "engine_inertia")     \
    X(kAuxiliaries, "auxiliaries") X(kTractionShortfall, "traction_shortfall")

// Kinds of step column: how the CSV writer prints it and which dtype Python gives it.
enum class ColumnKind : int { Real, Integer, Phase };

// Per-step columns before the ledger's power columns: id, file name, kind, value. In scope in the
// recorder: t1 (end time), dt, distance_m, target, v0, v1 (m/s), grade (rise/run), phase, op
// (the operating point), fuel_map_rate, fuel_rate, co2_rate (kg/s), deficit (m/s).
#define HES_STEP_COLUMNS_HEAD(X)                                                                      \
    X(kTime, "time_s", Real, t1)                                                                      \
    X(kStepDuration, "step_duration_s", Real, dt)                                                     \
    X(kDistance, "distance_m", Real, distance_m)                                                      \
    X(kTargetSpeed, "target_speed_kmh", Real, target * kMpsToKmh)                                     \
    X(kSpeed, "speed_kmh", Real, v1 * kMpsToKmh)                                                      \
    X(kAcceleration_, "acceleration_mps2", Real, (v1 - v0) / dt)                                      \
    X(kGradePercent, "grade_percent", Real, grade * 100)                                              \
    X(kPhase, "phase", Phase, phase)                                                                  \
    X(kGear, "gear", Integer, op.gear)                                                                \
    X(kClutchState, "clutch_state", Integer, op.clutch)                                               \
    X(kEngineSpeed, "engine_speed_rpm", Real, op.engine_speed * kRadpsToRpm)                          \
    X(kEngineTorque, "engine_torque_nm", Real, op.engine_torque)                                      \
    X(kFullLoadTorque, "full_load_torque_nm", Real, op.full_load)                                     \
    X(kDragTorque, "drag_torque_nm", Real, op.drag)
// Then one "<term>_kw" column per energy term (op.p[term] * 1e-3), then these.
#define HES_STEP_COLUMNS_TAIL(X)                                                                      \
    X(kEnginePower, "engine_kw", Real, op.p_engine * 1e-3)                                            \
    X(kFuelMapRate, "fuel_map_rate_g_per_s", Real, fuel_map_rate * 1e3)                               \
    X(kFuelRate, "fuel_rate_g_per_s", Real, fuel_rate * 1e3)                                          \
    X(kCo2Rate, "co2_rate_g_per_s", Real, co2_rate * 1e3)                                             \
    X(kSpeedReduced, "speed_reduced", Integer, deficit > kSpeedTolerance ? 1.0 : 0.0)

#define HES_ENUM_ENTRY(id, ...) id,
enum EnergyTerm : int { HES_ENERGY_TERMS(HES_ENUM_ENTRY) kEnergyTermCount };
namespace detail {
enum HeadColumn : int { HES_STEP_COLUMNS_HEAD(HES_ENUM_ENTRY) kHeadCount };
enum TailColumn : int { HES_STEP_COLUMNS_TAIL(HES_ENUM_ENTRY) kTailCount };
}  // namespace detail
#undef HES_ENUM_ENTRY

enum StepColumn : int {
#define HES_HEAD_ENTRY(id, ...) id = detail::id,
    HES_STEP_COLUMNS_HEAD(HES_HEAD_ENTRY)
#undef HES_HEAD_ENTRY
    kPowerFirst = detail::kHeadCount,  // kEnergyTermCount power columns follow
#define HES_TAIL_ENTRY(id, ...) id = kPowerFirst + kEnergyTermCount + detail::id,
    HES_STEP_COLUMNS_TAIL(HES_TAIL_ENTRY)
#undef HES_TAIL_ENTRY
    kStepColumnCount = kPowerFirst + kEnergyTermCount + detail::kTailCount
};

const char* energy_term_name(int term);    // e.g. "air_drag"
const char* step_column_name(int column);  // e.g. "engine_speed_rpm"
ColumnKind step_column_kind(int column);

constexpr double kSpeedTolerance = 1e-6;  // m/s; below it a speed deficit is round-off

// Summary fields accumulated step by step into the step's phase, then merged over the phases into
// the cycle: member, type, merge (Sum or Max), the step's contribution. In scope in the
// accumulator: dt, distance_m, fuel_map_kg, fuel_kg, co2_kg (of this step), deficit_mps, reduced
// (deficit above tolerance), shifted, op (the operating point), e_kwh (op.p_engine * dt in kWh).
// The ledger terms (energy_kwh[]) are accumulated alike, from HES_ENERGY_TERMS.
#define HES_SUMMARY_FIELDS(X)                                                                             X(steps, int, Sum, 1)                                                                                 X(duration_s, double, Sum, dt)                                                                        X(distance_km, double, Sum, distance_m * 1e-3)                                                        X(fuel_map_g, double, Sum, fuel_map_kg * 1e3)  /* before the WHTC correction */                       X(fuel_g, double, Sum, fuel_kg * 1e3)          /* after it; the basis of CO2 and fuel economy */      X(co2_g, double, Sum, co2_kg * 1e3)                                                                   X(engine_kwh, double, Sum, e_kwh)                                                                     X(engine_positive_kwh, double, Sum, op.p_engine > 0 ? e_kwh : 0.0)                                    X(engine_negative_kwh, double, Sum, op.p_engine > 0 ? 0.0 : e_kwh)                                    X(reduced_speed_steps, int, Sum, reduced ? 1 : 0)                                                     X(reduced_speed_time_s, double, Sum, reduced ? dt : 0.0)                                              X(reduced_speed_distance_km, double, Sum, reduced ? distance_m * 1e-3 : 0.0)                          X(max_speed_deficit_kmh, double, Max, reduced ? deficit_mps * 3.6 : 0.0)                              X(gear_shifts, int, Sum, shifted ? 1 : 0)

// summary.json's summary (and each phase): key ("a.b" nests b in object a), when (Always, or
// TotalOnly: the whole cycle only), value. In scope in the writer: s (the Summary), km,
// fuel_g_per_km, co2_g_per_km, payload_t, km_per_l, km_per_nm3, diesel. TERMS(prefix) writes
// prefix.<term> for every ledger term.
#define HES_SUMMARY_DOCUMENT(X, TERMS)                                                                    X("steps", Always, s.steps)                                                                           X("duration_s", Always, s.duration_s)                                                                 X("distance_km", Always, km)                                                                          X("mean_speed_kmh", Always, s.mean_speed_kmh)                                                         X("fuel_map_g", Always, s.fuel_map_g)                                                                 X("fuel_g", Always, s.fuel_g)                                                                         X("fuel_g_per_km", Always, fuel_g_per_km)                                                             X("fuel_kg_per_100km", Always, fuel_g_per_km / 10.0)                                                  X("fuel_l_per_100km", Always, nan_if(!diesel, 100.0 / km_per_l))                                      X("fuel_economy_km_per_l", Always, nan_if(!diesel, km_per_l))                                         X("fuel_nm3_per_100km", Always, nan_if(diesel, 100.0 / km_per_nm3))                                   X("fuel_economy_km_per_nm3", Always, nan_if(diesel, km_per_nm3))                                      X("co2_g", Always, s.co2_g)                                                                           X("co2_g_per_km", Always, co2_g_per_km)                                                               X("co2_g_per_tkm", Always, nan_if(payload_t <= 0, co2_g_per_km / payload_t))                          TERMS("energy_kwh")                                                                                   X("energy_kwh.engine", Always, s.engine_kwh)                                                          X("energy_kwh.engine_positive", Always, s.engine_positive_kwh)                                        X("energy_kwh.engine_negative", Always, s.engine_negative_kwh)                                        X("energy_kwh.ledger_residual", Always, s.ledger_residual_kwh())                                      X("reduced_speed.steps", Always, s.reduced_speed_steps)                                               X("reduced_speed.time_s", Always, s.reduced_speed_time_s)                                             X("reduced_speed.distance_km", Always, s.reduced_speed_distance_km)                                   X("reduced_speed.max_deficit_kmh", Always, s.max_speed_deficit_kmh)                                   X("gear_shifts", Always, s.gear_shifts)                                                               X("fuel_map_outside_steps", TotalOnly, s.fuel_map_outside_steps)                                      X("full_load_exceeded_steps", TotalOnly, s.full_load_exceeded_steps)

}  // namespace hes
