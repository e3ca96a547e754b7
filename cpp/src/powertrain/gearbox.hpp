// The gearbox in one gear: speed and acceleration at its input, the torque its input needs
// (stage.hpp), the inertia of its input side, and the gearbox terms of the ledger.
//
// The loss is the input-side convention of VECTO (T_out = (T_in - T_loss(w_in, T_in)) * ratio,
// the .vtlm maps): see docs/model.md, "Gearbox loss: input side".
#pragma once

#include "stage.hpp"

namespace hes {

struct GearboxShaft {
    double speed = 0;         // rad/s at the input
    double acceleration = 0;  // rad/s2 at the input
    double inertia_torque = 0;
};

inline GearboxShaft gearbox_input(const Stage& fd, const Stage& gear, double w_fd_in, double alpha_wheel, double gearbox_inertia) {
    GearboxShaft s;
    s.speed = w_fd_in * gear.gear->ratio();
    s.acceleration = alpha_wheel * fd.gear->ratio() * gear.gear->ratio();
    s.inertia_torque = gearbox_inertia * s.acceleration;
    return s;
}

inline void book_gearbox(double t_gb_in, double w_gb_in, double t_gb_out, double w_gb_out, double t_inertia, OperatingPoint& op) {
    op.p[kGearboxLoss] = t_gb_in * w_gb_in - t_gb_out * w_gb_out;
    op.p[kGearboxInertia] = t_inertia * w_gb_in;
}

}  // namespace hes
