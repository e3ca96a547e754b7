// The engine: its torque limits at a speed, the torque its own inertia takes (from the
// acceleration, or with the VECTO step scheme from consecutive end speeds), and VECTO's idle
// controller in a traction interruption.
#pragma once

#include <algorithm>
#include <cmath>

#include "hes/prepared.hpp"
#include "run_state.hpp"

namespace hes {

inline double engine_full_load(const Engine& e, double w, std::size_t& cursor) {
    return w > e.max_speed * (1 + 1e-12) ? 0.0 : e.full_load_torque(w, cursor);
}

// Full-load (0 above the maximum speed) and drag torque at w; one lookup for both where the two
// curves share their speed points (the usual engine file). `c`: the cursors of the gear engaged.
inline void engine_torque_limits(const EngineParams& p, double w, StageCursor& c, double& full_load, double& drag) {
    const Engine& e = *p.engine;
    if (p.limits_share_axis) {
        e.full_load_torque.pair_at(e.drag_torque, w, c.full_load, full_load, drag);
        if (w > e.max_speed * (1 + 1e-12)) full_load = 0.0;
    } else {
        full_load = engine_full_load(e, w, c.full_load);
        drag = e.drag_torque(w, c.drag);
    }
}

inline double engine_inertia_torque(const EngineParams& p, double w_e, double w_previous, double dt, double alpha) {
    return p.end_of_step ? p.inertia_kgm2 * (w_e * w_e - w_previous * w_previous) / (2 * dt) / w_e : p.inertia_kgm2 * alpha;
}

// VECTO's idle controller in a traction interruption (notes 4.7): a power target falling from
// the power before the shift to the drag power within 4/3 s; while it exceeds the aux power
// the engine holds its speed, then it runs down (not below idle), at most along the drag curve.
inline void vecto_idle_controller(const EngineParams& p, RunState& st, OperatingPoint& op) {
    const Engine& e = *p.engine;
    const EngineHistory& h = st.history;
    const double w0 = std::max(e.idle_speed, h.speed), dt = st.step_dt;
    const double inertia = p.inertia_kgm2;
    const double p0 = h.neutral_elapsed_s > 0 ? h.power_before_neutral : h.power;
    const double p_drag = e.drag_torque(w0, st.cursors.drag) * w0;
    const double t = h.neutral_elapsed_s + dt;
    const double target = (p0 - p_drag) * std::max(1 - 0.75 * t, 0.0) + p_drag;
    const double p_aux = p.aux_power_w;
    double w = w0;
    if (target - p_aux <= 0 && inertia > 0) {
        w = std::max(e.idle_speed, w0 + (target - p_aux) / w0 / inertia * dt);
        // No faster than the drag curve lets it run down.
        const double w_drag_sq = w0 * w0 + 2 * dt * (p_drag - p_aux) / inertia;
        if (w_drag_sq > 0 && w * w < w_drag_sq) w = std::max(e.idle_speed, std::sqrt(w_drag_sq));
    }
    op.engine_speed = w;
    op.p[kEngineInertia] = inertia * (w * w - w0 * w0) / (2 * dt);
    op.p_engine = p_aux + op.p[kEngineInertia];
    op.engine_torque = op.p_engine / w;
    op.fuel_cut = op.engine_torque <= e.drag_torque(w, st.cursors.drag) + 1e-9;
}

}  // namespace hes
