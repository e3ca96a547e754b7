// The final drive (axle): wheel speed up to the gearbox output, torque down to it, and the axle
// loss of the ledger.
#pragma once

#include "stage.hpp"
#include "wheel.hpp"

namespace hes {

inline double final_drive_input_speed(const Stage& fd, const WheelDemand& wheel) { return wheel.speed * fd.gear->ratio(); }

inline void book_axle_loss(double t_fd_in, double w_fd_in, double t_fd_out, double w_wheel, OperatingPoint& op) {
    op.p[kAxleLoss] = t_fd_in * w_fd_in - t_fd_out * w_wheel;
}

}  // namespace hes
