// Distance-based driving cycles (VECTO's .vdri, vecto-model-notes 1.10) and the driver's
// acceleration limits (.vacc, notes 1.11). A distance cycle holds the target speed as a function
// of distance, the stops with their durations and the road's altitude; the driver (VectoDriver,
// cpp/src/control/vecto_driver.hpp) decides the speed, and so the time, itself.
#pragma once

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

namespace hes {

// Maximum acceleration and deceleration over speed, linear between points and extrapolated
// linearly beyond both ends (VECTO's AccelerationCurve).
struct AccelerationLimits {
    std::vector<double> speed_mps;
    std::vector<double> acc_mps2;  // > 0
    std::vector<double> dec_mps2;  // < 0
    std::string source;            // "declaration:Truck.vacc", a path or "python:dict"

    double acc(double v) const { return at(acc_mps2, v); }
    double dec(double v) const { return at(dec_mps2, v); }
    // Distance to go from v_from down to v_to (v_to < v_from) braking at dec(v), exactly for the
    // piecewise-linear curve.
    double braking_distance(double v_from, double v_to) const;
    // Distance to go from v_from up to v_to (v_to > v_from) accelerating at acc(v).
    double acceleration_distance(double v_from, double v_to) const;

private:
    double at(const std::vector<double>& y, double v) const;
    double distance(const std::vector<double>& y, double v_lo, double v_hi) const;
};

// The declaration Truck.vacc (every truck class): 1 m/s2 up to 25 km/h, 0.5 above 60; braking
// -1 up to 50 km/h, -0.5 above 60 (notes 1.11).
const AccelerationLimits& declaration_truck_acceleration();
// Validates (speeds strictly increasing and >= 0, acc > 0, dec < 0, at least 2 points).
AccelerationLimits build_acceleration_limits(const std::vector<double>& speed_kmh, const std::vector<double>& acc_mps2,
                                             const std::vector<double>& dec_mps2, const std::string& source);
// A .vacc file's text: header v,acc,dec (units in [] ignored), '#' comments.
AccelerationLimits parse_vacc_csv(const std::string& text, const std::string& source);

// The cycle after VECTO's preprocessing (notes 1.10): rows merged where nothing changes, the
// altitude integrated from each row's (left) gradient. Row j starts at distance_m[j]; the driver
// halts there for stop_s[j] (0: no stop) and then aims at speed_mps[j] until the next row. A
// stop row's target is the next row's (VECTO's duplicated stop row), so approach_mps[j] (0 at a
// stop, else speed_mps[j]) is what the vehicle must have slowed to on reaching the row.
struct DistanceCycle {
    std::vector<double> distance_m;
    std::vector<double> speed_mps;
    std::vector<double> approach_mps;
    std::vector<double> stop_s;
    std::vector<double> altitude_m;
    std::string source;

    std::size_t rows() const { return distance_m.size(); }
    double length_m() const { return distance_m.empty() ? 0.0 : distance_m.back(); }
    // Altitude at distance s, linear between rows; `hint` is a row index the caller keeps.
    double altitude_at(double s, std::size_t& hint) const;
};

// Raw .vdri columns in file units. Exactly one of grade_percent and altitude_m, or neither
// (flat). stop_s may be empty only when no row stops. padd_kw may be empty.
struct DistanceCycleColumns {
    std::vector<double> distance_m;
    std::vector<double> speed_kmh;
    std::vector<double> grade_percent;
    std::vector<double> altitude_m;
    std::vector<double> stop_s;
    std::vector<double> padd_kw;
};

// Validates (errors name `source`, the column and the row) and preprocesses.
DistanceCycle build_distance_cycle(const DistanceCycleColumns& columns, const std::string& source = "cycle");
// A .vdri file's text: header keys as VECTO reads them ("<s>", "v [km/h]": [..] and <> dropped),
// s, v, stop required, grad or alt optional, Padd optional (0 only: extra aux power is not modelled yet), n and gear read and not used; Aux_<ID> columns (engineering-mode
// aux supply) are read and not used; any other column is an error.
DistanceCycle parse_vdri_csv(const std::string& text, const std::string& source = "cycle");

}  // namespace hes
