// A small vehicle whose every number is chosen so results can be derived by hand: efficiency
// gear stages, a flat full-load curve and a fuel map that bilinear interpolation reproduces
// exactly (fuel = 500 + 0.2 n + 0.020944 n T g/h, i.e. 200 g/kWh plus a speed term).
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hes/cycle.hpp"
#include "hes/vehicle.hpp"

namespace hes_test {

using json = nlohmann::json;

inline double map_fuel_g_per_h(double n_rpm, double t_nm) { return 500.0 + 0.2 * n_rpm + 0.020944 * n_rpm * t_nm; }

inline json simple_vehicle(int gear_count = 6, double full_load_nm = 1500.0) {
    json fl, fm;
    for (double n = 500; n <= 2500; n += 250) {
        fl["speed_rpm"].push_back(n);
        fl["full_load_torque_nm"].push_back(full_load_nm);
        fl["drag_torque_nm"].push_back(-100.0);
        for (double t : {-100.0, 0.0, full_load_nm + 100.0}) {
            fm["speed_rpm"].push_back(n);
            fm["torque_nm"].push_back(t);
            fm["fuel_g_per_h"].push_back(t < 0 ? 0.0 : map_fuel_g_per_h(n, t));
        }
    }
    json gears = json::array();
    const std::vector<double> ratios12{14.9, 11.6, 9.0, 7.0, 5.6, 4.4, 3.4, 2.65, 2.05, 1.6, 1.28, 1.0};
    const std::vector<double> ratios6{6.0, 3.6, 2.2, 1.5, 1.0, 0.8};
    const auto& ratios = gear_count == 12 ? ratios12 : ratios6;
    for (int i = 0; i < gear_count; ++i) gears.push_back({{"ratio", ratios[i]}, {"efficiency", ratios[i] == 1.0 ? 0.99 : 0.97}});
    return {
        {"format", "hes-vehicle"},
        {"format_version", 1},
        {"name", "hand-check truck"},
        {"vehicle",
         {{"category", "rigid_truck"}, {"curb_mass_kg", 10000.0}, {"max_payload_kg", 4000.0}, {"payload_fraction", 0.5},
          {"cda_m2", 6.0}, {"rolling_resistance_coefficient", 0.007}, {"tyre_dynamic_radius_m", 0.5},
          {"wheels_inertia_kgm2", 40.0}, {"crosswind_correction", "none"}}},
        {"engine",
         {{"fuel", "diesel"}, {"displacement_cm3", 7000.0}, {"idle_speed_rpm", 600.0}, {"inertia_kgm2", 3.0},
          {"full_load_curve", fl}, {"fuel_map", fm}, {"whtc_correction", {{"urban", 1.0}, {"rural", 1.0}, {"motorway", 1.0}}}}},
        {"gearbox", {{"gears", gears}}},
        {"final_drive", {{"ratio", 4.0}, {"efficiency", 0.96}}},
        {"retarder", {{"type", "none"}}},
        {"auxiliaries", {{"power_w", 2000.0}}}};
}

inline hes::Cycle constant_cycle(double duration_s, double speed_kmh, double grade_percent = 0.0) {
    hes::CycleColumns c;
    for (double t = 0; t <= duration_s; t += 1.0) {
        c.time_s.push_back(t);
        c.speed_kmh.push_back(speed_kmh);
        c.grade_percent.push_back(grade_percent);
    }
    return hes::build_cycle(c);
}

}  // namespace hes_test
