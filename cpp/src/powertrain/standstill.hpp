// At rest: the engine idles carrying the auxiliaries only.
#pragma once

#include "engine.hpp"

namespace hes {

inline OperatingPoint standstill(const EngineParams& p, RunState& st) {
    const Engine& e = *p.engine;
    OperatingPoint op;
    op.engine_speed = e.idle_speed;
    op.engine_torque = p.aux_power_w / e.idle_speed;
    if (p.end_of_step) {
        // At rest the engine returns to idle; the energy of that change is the inertia term.
        const double w_previous = st.history.speed;
        op.p[kEngineInertia] = p.inertia_kgm2 * (op.engine_speed * op.engine_speed - w_previous * w_previous) / (2 * st.step_dt);
        op.engine_torque += op.p[kEngineInertia] / op.engine_speed;
    }
    op.full_load = e.full_load_torque(e.idle_speed, st.cursors.full_load);
    op.drag = e.drag_torque(e.idle_speed, st.cursors.drag);
    op.p[kAuxiliaries] = p.aux_power_w;
    op.p_engine = op.engine_torque * op.engine_speed;
    op.feasible = op.engine_torque <= op.full_load;
    return op;
}

}  // namespace hes
