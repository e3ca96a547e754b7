// The distance-based loop (simulate_distance.cpp), called by hes::simulate for the driver "vecto".
#pragma once

#include "hes/distance_cycle.hpp"
#include "hes/prepared.hpp"
#include "hes/simulator.hpp"

namespace hes {

// One run of VectoDriver over `cycle` into `res` (res.options etc. already set by the caller).
void simulate_distance(const PreparedVehicle& pv, const DistanceCycle& cycle, const AccelerationLimits& limits, bool record_steps,
                       Result& res);

}  // namespace hes
