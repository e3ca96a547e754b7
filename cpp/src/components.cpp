// Gear stages (loss model both ways) and the crosswind correction.
#include <algorithm>
#include <cmath>

#include "hes/error.hpp"
#include "hes/vehicle.hpp"

namespace hes {

GearStage GearStage::with_efficiency(double ratio, double efficiency) {
    GearStage g;
    g.ratio_ = ratio;
    g.efficiency_ = efficiency;
    return g;
}

GearStage GearStage::with_loss_map(double ratio, const std::vector<double>& speed, const std::vector<double>& torque_in,
                                   const std::vector<double>& loss, const std::string& field) {
    GearStage g;
    g.ratio_ = ratio;
    g.has_map_ = true;
    g.loss_by_input_ = RowMap(speed, torque_in, loss, field, true);
    // Invert each speed row: T_out = (T_in - T_loss) * ratio must increase with T_in.
    std::vector<double> t_out(torque_in.size());
    for (std::size_t i = 0; i < torque_in.size(); ++i) t_out[i] = (torque_in[i] - loss[i]) * ratio;
    const RowMap& m = g.loss_by_input_;
    for (std::size_t r = 0; r < m.rows(); ++r)
        for (std::size_t i = m.row_begin(r) + 1; i < m.row_begin(r) + m.row_size(r); ++i)
            if (!(t_out[i] > t_out[i - 1]))
                throw InputError(field, "not invertible: torque loss grows as fast as input torque, point " +
                                            std::to_string(i));
    g.input_by_output_ = RowMap(speed, t_out, torque_in, field, true);
    return g;
}

double vecto_rolling_resistance(const std::vector<Axle>& axles, double mass_kg) {
    constexpr double beta = 0.9;
    double rrc = 0;
    for (const Axle& a : axles)
        rrc += a.load_share * a.rrc_iso * std::pow(a.load_share * mass_kg * kGravity / (a.tyres * a.fz_iso_n), beta - 1);
    return rrc;
}

Curve1D vecto_crosswind_factor(VehicleCategory category, double cda0) {
    // Delta CdA(beta) = a1 b + a2 b^2 + a3 b^3 [m2], beta in degrees; VECTO's declaration
    // parameter sets chosen by vehicle category as VECTO 3.0.1 does (vecto-model-notes 3.3).
    double a1, a2, a3;
    switch (category) {
        case VehicleCategory::Tractor: a1 = 0.034767, a2 = 0.039367, a3 = -0.001897; break;
        case VehicleCategory::Bus: a1 = -0.000794, a2 = 0.02109, a3 = -0.00109; break;
        default: a1 = 0.013526, a2 = 0.017746, a3 = -0.000666; break;  // RigidSolo
    }
    const double wind = 3.0;  // m/s
    std::vector<double> speed{0.0}, factor{0.0};
    for (int kmh = 60; kmh <= 100; kmh += 5) {
        const double v = kmh / 3.6;
        double cda = 0;
        for (int deg = 0; deg <= 180; deg += 10) {
            const double w = (deg == 0 || deg == 180) ? 5.0 / 180.0 : 10.0 / 180.0;
            const double alpha = deg * kPi / 180.0;
            const double vx = v + wind * std::cos(alpha), vy = wind * std::sin(alpha);
            const double beta = std::atan(vy / vx) * 180.0 / kPi;
            const double dcda = a1 * beta + a2 * beta * beta + a3 * beta * beta * beta;
            cda += w * (cda0 + dcda) * (vx * vx + vy * vy) / (v * v);
        }
        speed.push_back(v);
        factor.push_back(cda / cda0);
    }
    factor[0] = factor[1];  // flat below 60 km/h
    // Above 100 km/h the factor is held (VECTO extrapolates linearly): see docs/model.md.
    return Curve1D(speed, factor, "crosswind");
}

}  // namespace hes
