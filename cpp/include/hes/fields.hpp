// The tables every output is generated from: the energy-ledger terms and the per-step columns.
// A new column is one line here (name with its unit, kind, and the expression that fills it in
// the step recorder, over the names the recorder has in scope); the CSV writer, the bindings'
// column list and the Python column types all follow.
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

}  // namespace hes
