// Physics with answers derived by hand for the hand-check truck of test_support.hpp.
#include <gtest/gtest.h>

#include <cmath>

#include "hes/run.hpp"
#include "hes/simulator.hpp"
#include "test_support.hpp"

namespace {

constexpr double g = 9.81, rho = 1.188, m = 12000.0, crr = 0.007, cda = 6.0, r = 0.5, fd = 4.0, eta_fd = 0.96;
constexpr double aux = 2000.0, i_wheels = 40.0, i_engine = 3.0;

hes::Vehicle truck(int gears = 6, double full_load = 1500.0) {
    return hes::load_vehicle_json(hes_test::simple_vehicle(gears, full_load).dump());
}

double gear_ratio(int gear) { return std::vector<double>{6.0, 3.6, 2.2, 1.5, 1.0, 0.8}[gear - 1]; }
double gear_eff(int gear) { return gear == 5 ? 0.99 : 0.97; }

// Steady driving force F at speed v in `gear` -> engine torque and fuel (g/h) by hand.
void by_hand(double force, double v, double accel, int gear, double& n_rpm, double& torque, double& fuel_g_per_h) {
    const double w_engine = v / r * fd * gear_ratio(gear);
    const double alpha_engine = accel / r * fd * gear_ratio(gear);
    const double t_wheel = force * r + i_wheels * accel / r;
    const double t_clutch = t_wheel / (fd * eta_fd) / (gear_ratio(gear) * gear_eff(gear));  // driving: torque / (ratio * eta)
    torque = t_clutch + i_engine * alpha_engine + aux / w_engine;
    n_rpm = w_engine * 30 / M_PI;
    fuel_g_per_h = hes_test::map_fuel_g_per_h(n_rpm, torque);
}

}  // namespace

TEST(Physics, ConstantSpeedOnTheFlat) {
    const double v = 60 / 3.6;
    const auto res = hes::simulate(truck(), hes_test::constant_cycle(300, 60));
    const auto& s = res.steps;
    const int k = 200;  // well after the gear has settled
    const int gear = static_cast<int>(s(k, hes::kGear));
    const double force = crr * m * g + 0.5 * rho * cda * v * v;
    double n, t, fuel;
    by_hand(force, v, 0.0, gear, n, t, fuel);
    EXPECT_NEAR(s(k, hes::kRollingResistance + hes::kPowerFirst), crr * m * g * v * 1e-3, 1e-9);
    EXPECT_NEAR(s(k, hes::kAirDrag + hes::kPowerFirst), 0.5 * rho * cda * v * v * v * 1e-3, 1e-9);
    EXPECT_NEAR(s(k, hes::kEngineSpeed), n, 1e-9 * n);
    EXPECT_NEAR(s(k, hes::kEngineTorque), t, 1e-3 * t);
    EXPECT_NEAR(s(k, hes::kFuelRate) * 3600, fuel, 1e-3 * fuel);
    // CO2 per km over the settled part: fuel rate / speed times the diesel carbon factor.
    double co2_g = 0, km = 0;
    for (Eigen::Index i = 100; i < s.rows(); ++i) co2_g += s(i, hes::kCo2Rate) * s(i, hes::kStepDuration), km += v * 1e-3;
    const double co2_g_per_km = fuel * 3.146 / (v * 3.6);
    EXPECT_NEAR(co2_g / km, co2_g_per_km, 1e-3 * co2_g_per_km);
}

TEST(Physics, PureGradeAddsMgSinTheta) {
    const double v = 30 / 3.6, grade = 0.04;
    const auto flat = hes::simulate(truck(), hes_test::constant_cycle(120, 30, 0));
    const auto hill = hes::simulate(truck(), hes_test::constant_cycle(120, 30, 4));
    const int k = 100;
    const double theta = std::atan(grade);
    EXPECT_NEAR(hill.steps(k, hes::kPowerFirst + hes::kGrade), m * g * std::sin(theta) * v * 1e-3, 1e-9);
    EXPECT_NEAR(hill.steps(k, hes::kPowerFirst + hes::kRollingResistance), crr * m * g * std::cos(theta) * v * 1e-3, 1e-9);
    const int gear = static_cast<int>(hill.steps(k, hes::kGear));
    const double force = crr * m * g * std::cos(theta) + 0.5 * rho * cda * v * v + m * g * std::sin(theta);
    double n, t, fuel;
    by_hand(force, v, 0.0, gear, n, t, fuel);
    EXPECT_NEAR(hill.steps(k, hes::kEngineTorque), t, 1e-9 * t);
    EXPECT_GT(hill.total.fuel_g, flat.total.fuel_g);
}

TEST(Physics, PureAccelerationInAFixedGear) {
    // 0.5 m/s2 from 20 to 50 km/h, gear fixed by a very high upshift threshold (no shifting).
    auto j = hes_test::simple_vehicle();
    for (auto& gear : j["gearbox"]["gears"]) gear["upshift_threshold"] = 1.4, gear["downshift_threshold"] = 0.0;
    j["gearbox"]["start_gear"] = 3;
    const hes::Vehicle veh = hes::load_vehicle_json(j.dump());
    hes::CycleColumns c;
    for (int t = 0; t <= 16; ++t) c.time_s.push_back(t), c.speed_kmh.push_back(20 + 1.8 * t);
    const auto res = hes::simulate(veh, hes::build_cycle(c));
    const int k = 8;
    const double v0 = (20 + 1.8 * k) / 3.6, v1 = (20 + 1.8 * (k + 1)) / 3.6, vm = 0.5 * (v0 + v1), a = 0.5;
    EXPECT_EQ(res.steps(k, hes::kGear), 3);
    EXPECT_NEAR(res.steps(k, hes::kAcceleration_), a, 1e-12);
    EXPECT_NEAR(res.steps(k, hes::kPowerFirst + hes::kAcceleration), m * a * vm * 1e-3, 1e-9);
    EXPECT_NEAR(res.steps(k, hes::kPowerFirst + hes::kWheelInertia), i_wheels * (a / r) * (vm / r) * 1e-3, 1e-12);
    const double w_e = vm / r * fd * 2.2, alpha_e = a / r * fd * 2.2;
    EXPECT_NEAR(res.steps(k, hes::kPowerFirst + hes::kEngineInertia), i_engine * alpha_e * w_e * 1e-3, 1e-12);
    const double force = crr * m * g + 0.5 * rho * cda * vm * vm + m * a;
    double n, t, fuel;
    by_hand(force, vm, a, 3, n, t, fuel);
    EXPECT_NEAR(res.steps(k, hes::kEngineTorque), t, 1e-9 * t);
}

TEST(Physics, StandstillIdlesOnAuxiliariesOnly) {
    const auto res = hes::simulate(truck(), hes_test::constant_cycle(10, 0));
    const double w_idle = 600 * M_PI / 30;
    EXPECT_NEAR(res.steps(3, hes::kEngineSpeed), 600.0, 1e-9);
    EXPECT_NEAR(res.steps(3, hes::kEngineTorque), aux / w_idle, 1e-9);
    EXPECT_NEAR(res.steps(3, hes::kFuelRate) * 3600, hes_test::map_fuel_g_per_h(600, aux / w_idle), 1e-6);
    EXPECT_EQ(res.total.distance_km, 0.0);
}

TEST(Physics, BrakingMotorsTheEngineWithoutFuel) {
    hes::CycleColumns c;
    for (int t = 0; t <= 80; ++t) c.time_s.push_back(t), c.speed_kmh.push_back(t < 40 ? 60.0 : std::max(0.0, 60.0 - 3.6 * (t - 40)));
    const auto res = hes::simulate(truck(), hes::build_cycle(c));
    const int k = 42;  // -1 m/s2 at ~55 km/h: more than the drag curve can absorb
    EXPECT_GT(res.steps(k, hes::kPowerFirst + hes::kBrake), 0.0);
    EXPECT_NEAR(res.steps(k, hes::kEngineTorque), -100.0, 1e-9);  // on the drag curve
    EXPECT_EQ(res.steps(k, hes::kFuelRate), 0.0);
}

TEST(Physics, EnergyLedgerClosesToRoundOff) {
    for (double load : {0.0, 0.5, 1.0}) {
        hes::Vehicle v = truck();
        hes::apply_loading(v, {load, std::nullopt});
        const auto res = hes::simulate(v, hes::parse_cycle_csv(hes::default_cycle_csv()));
        const auto& s = res.total;
        EXPECT_LT(std::abs(s.ledger_residual_kwh()), 1e-9 * s.engine_positive_kwh) << load;
        for (Eigen::Index k = 0; k < res.steps.rows(); ++k) {
            double sum = 0;
            for (int t = 0; t < hes::kEnergyTermCount; ++t) sum += res.steps(k, hes::kPowerFirst + t);
            ASSERT_NEAR(sum, res.steps(k, hes::kEnginePower), 1e-9 * (1 + std::abs(sum))) << "step " << k;
        }
        for (double e : {s.energy_kwh[hes::kBrake], s.energy_kwh[hes::kAxleLoss], s.energy_kwh[hes::kGearboxLoss],
                         s.energy_kwh[hes::kAirDrag], s.energy_kwh[hes::kRollingResistance], s.energy_kwh[hes::kClutchLoss]})
            EXPECT_GE(e, 0.0);
    }
}
