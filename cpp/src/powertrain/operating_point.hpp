// The plain structs the per-step physics works on: the operating point of one step in one gear,
// the road angle, the engine's history and the run's lookup cursors (per-run state; the tables
// they index are immutable in the PreparedVehicle).
#pragma once

#include <cmath>
#include <cstddef>
#include <vector>

#include "hes/lookup/row_map.hpp"
#include "hes/simulator.hpp"

namespace hes {

// Everything known about one step in one gear. Powers are step means (at the mean speed, or at
// the end speed with the VECTO step scheme), so the ledger closes exactly: p_engine = sum(p).
struct OperatingPoint {
    int gear = 0;
    int clutch = kClutchOpen;
    double engine_speed = 0, engine_torque = 0, full_load = 0, drag = 0;
    double gearbox_input_speed = 0, clutch_torque = 0;
    double p[kEnergyTermCount] = {};
    double p_engine = 0;
    bool fuel_cut = false;
    bool feasible = true;  // within full load and engine speed limits
};

// sin and cos of the road angle, computed once per step rather than in every solve.
struct Slope {
    double sin = 0, cos = 1;
    explicit Slope(double rise_over_run) {
        const double theta = std::atan(rise_over_run);
        sin = std::sin(theta), cos = std::cos(theta);
    }
};

// What the engine did before the current step.
struct EngineHistory {
    double speed = 0;                 // rad/s at the end of the previous step
    double power = 0;                 // W over the previous step
    double neutral_elapsed_s = 0;     // time in the current traction interruption so far
    double power_before_neutral = 0;  // W of the last step before it
};

// A driveline stage's lookup cursors: its row maps (backward and forward: the two maps have
// different torque columns, so one cursor would make each lookup miss the other's hint) and
// its triangulated inverse.
// A gear's cursors also hold the engine's full-load and drag curve cursors at that gear's engine
// speed: the shift rules' solves in other gears would otherwise move one shared cursor far
// away and back every step (a cursor changes no result, only where the search starts).
struct StageCursor {
    RowMapCursor row;
    RowMapCursor row_forward;
    std::size_t tri = 0;
    std::size_t full_load = 0, drag = 0;
};

// The run's lookup cursors, one per table (caller-owned: the tables stay immutable).
struct Cursors {
    std::size_t full_load = 0, drag = 0, crosswind = 0, retarder = 0, fuel_tri = 0;
    RowMapCursor fuel;
    StageCursor final_drive;
    std::vector<StageCursor> gears;
};

// The step's kinematics at the wheel, shared by the chain below it.
struct StepKinematics {
    double v0 = 0, v1 = 0, dt = 1, vm = 0, a = 0;
    double v_drive = 0;  // the speed the driveline turns at (mean, or end with the VECTO step scheme)
};

}  // namespace hes
