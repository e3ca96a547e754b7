// Per-run state of the physics: the lookup cursors, the engine's history and the step length,
// plus counters the summary reports. One per run; the PreparedVehicle is never written.
#pragma once

#include "operating_point.hpp"

namespace hes {

struct RunState {
    Cursors cursors;
    EngineHistory history;  // history.speed: the engine speed at the end of the previous step
    double step_dt = 1.0;   // the step's length (the idle controller and standstill use it)
    int fuel_map_outside_steps = 0;
};

}  // namespace hes
