// The clutch between gearbox input and engine: engaged, slipping (launch) or open, the engine
// speed that follows, and the factor from driveline-side to engine-side torque. Two models, the
// paper's (slip at idle with a loss) and VECTO's (a slip speed just above idle, power conserved),
// chosen when the vehicle is prepared (ClutchParams::model).
#pragma once

#include <algorithm>

#include "hes/prepared.hpp"
#include "operating_point.hpp"

namespace hes {

struct ClutchState_ {
    int state = kClutchOpen;
    double engine_speed = 0;
    double torque_factor = 1.0;  // engine-side torque = driveline-side torque x this
    double engine_acceleration = 0;
};

inline ClutchState_ clutch(const ClutchParams& c, const Engine& e, double w_gb_in, double alpha_gb_in, double t_clutch) {
    ClutchState_ s;
    if (c.model == ClutchModel::Vecto) {
        const double n_norm = (w_gb_in - e.idle_speed) / (e.rated_speed - e.idle_speed);
        if (w_gb_in <= 1e-9) {
            s.state = kClutchOpen;
            s.engine_speed = e.idle_speed;
        } else if (n_norm < 0.03) {  // VECTO slips at a speed just above idle, conserving power
            s.state = kClutchSlipping;
            s.engine_speed = c.vecto_slip_k * std::max(e.idle_speed, w_gb_in) / e.rated_speed * (e.rated_speed - e.idle_speed) +
                             e.idle_speed;
            s.torque_factor = w_gb_in / s.engine_speed;
        } else {
            s.state = kClutchEngaged;
            s.engine_speed = w_gb_in;
            s.engine_acceleration = alpha_gb_in;
        }
    } else if (w_gb_in >= e.idle_speed) {
        s.state = kClutchEngaged;
        s.engine_speed = w_gb_in;
        s.engine_acceleration = alpha_gb_in;
    } else {
        // Below idle the clutch slips (launch) while the driveline needs torque, else opens.
        s.state = t_clutch > 0 ? kClutchSlipping : kClutchOpen;
        s.engine_speed = e.idle_speed;
    }
    return s;
}

}  // namespace hes
