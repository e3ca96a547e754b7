// Moving in neutral (an imposed gear sequence's traction interruption): no torque through the
// gearbox; the axle and an output-side retarder still turn with the wheels, the brakes absorb any
// surplus and a deficit is booked as traction shortfall. The paper's engine idles; VECTO's idle
// controller (engine.hpp) runs it down from the speed it had.
#pragma once

#include <algorithm>

#include "engine.hpp"
#include "final_drive.hpp"

namespace hes {

inline OperatingPoint& neutral(const PreparedVehicle& pv, RunState& st, OperatingPoint& op, const WheelDemand& wheel,
                               double w_fd_in, double t_ret_out) {
    const EngineParams& p = pv.engine;
    const Engine& e = *p.engine;
    const double t_fd_in = -t_ret_out;
    const double t_fd_out = stage_output(pv.final_drive, w_fd_in, t_fd_in, st.cursors.final_drive);
    const double surplus = t_fd_out - wheel.torque;
    op.clutch = kClutchOpen;
    op.p[kBrake] = std::max(0.0, surplus) * wheel.speed;
    op.p[kTractionShortfall] = std::min(0.0, surplus) * wheel.speed;
    book_axle_loss(t_fd_in, w_fd_in, t_fd_out, wheel.speed, op);
    op.p[kRetarderLoss] = t_ret_out * w_fd_in;
    op.feasible = true;
    if (!p.end_of_step) {  // the paper: the disengaged engine idles
        op.engine_speed = e.idle_speed;
        op.engine_torque = p.aux_power_w / op.engine_speed;
        op.p_engine = p.aux_power_w;
    } else {
        vecto_idle_controller(p, st, op);
    }
    op.full_load = e.full_load_torque(op.engine_speed, st.cursors.full_load);
    op.drag = e.drag_torque(op.engine_speed, st.cursors.drag);
    return op;
}

}  // namespace hes
