// Fuel: the map's rate at the operating point, before the WHTC correction (bilinear on the row
// map, or VECTO's triangulation over torque and rpm, falling back to bilinear outside its hull).
#pragma once

#include <algorithm>
#include <cmath>

#include "hes/prepared.hpp"
#include "hes/units.hpp"
#include "run_state.hpp"

namespace hes {

inline double fuel_map_rate(const EngineParams& p, const OperatingPoint& op, RunState& st) {  // kg/s
    if (op.fuel_cut) return 0.0;
    if (p.fuel_tri) {
        const double f = (*p.fuel_tri)(op.engine_torque, op.engine_speed * kRadpsToRpm, st.cursors.fuel_tri);
        if (std::isfinite(f)) return std::max(0.0, f);
        ++st.fuel_map_outside_steps;  // outside the hull: VECTO would give NaN; keep the bilinear value
    }
    return std::max(0.0, p.engine->fuel_map(op.engine_speed, op.engine_torque, st.cursors.fuel));
}

}  // namespace hes
