// The retarder: a drag torque on the gearbox output or input shaft, from its loss curve at the
// rotor speed.
#pragma once

#include "hes/vehicle.hpp"

namespace hes {

inline double retarder_torque(const Retarder& rt, RetarderPosition where, double shaft_speed, std::size_t& cursor) {
    if (rt.position != where) return 0.0;
    return rt.ratio * rt.loss_torque(rt.ratio * shaft_speed, cursor);
}

}  // namespace hes
