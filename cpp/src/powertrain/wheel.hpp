// The wheel (eq. 5-7): road forces at the dynamic radius plus the wheels' inertia.
#pragma once

#include "hes/prepared.hpp"
#include "operating_point.hpp"
#include "road_load.hpp"

namespace hes {

struct WheelDemand {
    double speed = 0, acceleration = 0;  // rad/s, rad/s2
    double torque = 0;                   // Nm the driveline must deliver (negative: brake)
};

inline WheelDemand wheel_demand(const RoadLoadParams& r, const StepKinematics& s, const RoadForces& f, OperatingPoint& op) {
    WheelDemand w;
    const double radius = r.wheel_radius_m;
    w.speed = s.v_drive / radius, w.acceleration = s.a / radius;
    w.torque = radius * f.sum() + r.wheels_inertia_kgm2 * w.acceleration;
    op.p[kWheelInertia] = r.wheels_inertia_kgm2 * w.acceleration * w.speed;
    return w;
}

}  // namespace hes
