// The VECTO-parity model options, each against a value derived by hand or given in
// vecto-model-notes.
#include <gtest/gtest.h>

#include <cmath>

#include "hes/error.hpp"
#include "hes/run.hpp"
#include "hes/simulator.hpp"
#include "test_support.hpp"

namespace {

hes::Vehicle truck() { return hes::load_vehicle_json(hes_test::simple_vehicle().dump()); }

hes::Options vecto(const std::vector<std::pair<std::string, std::string>>& overrides = {}) {
    hes::Options o;
    auto all = overrides;
    all.insert(all.begin(), {"rolling_resistance", "paper"});  // the hand-check truck has no axles
    hes::set_model(o, "vecto", all);
    return o;
}

}  // namespace

TEST(ModelOptions, VectoAxleRollingResistanceMatchesTheNotes) {
    // 40t TestData tractor on Long Haul: truck axles 20 % / 25 %, trailer 55 % on 3 axles (notes 3.2).
    std::vector<hes::Axle> axles{{0.0055, 31300, 2, 0.20}, {0.0065, 31300, 4, 0.25}};
    for (int i = 0; i < 3; ++i) axles.push_back({0.00555, 37500, 2, 0.55 / 3});
    EXPECT_NEAR(hes::vecto_rolling_resistance(axles, 14600), 0.006421, 1e-6);
    EXPECT_NEAR(hes::vecto_rolling_resistance(axles, 33900), 0.005903, 1e-6);
    EXPECT_NEAR(hes::vecto_rolling_resistance(axles, 40000), 0.005806, 1e-6);
}

TEST(ModelOptions, PresetsAndOverridesAreCheckedAndRecorded) {
    hes::Options o;
    hes::set_model(o, "vecto", {{"fuel_map", "bilinear"}});
    EXPECT_EQ(o.model.fuel_map, hes::MapLookup::Bilinear);
    EXPECT_EQ(o.model.loss_maps, hes::MapLookup::VectoTriangulated);
    EXPECT_EQ(o.model.co2, hes::Co2Basis::Vecto301);
    const auto d = hes::describe(o.model);
    EXPECT_EQ(d.front().first, "rolling_resistance");
    auto field_of = [](auto fn) {
        try {
            fn();
        } catch (const hes::InputError& e) {
            return e.field();
        }
        return std::string("(accepted)");
    };
    EXPECT_EQ(field_of([&] { hes::set_model(o, "gem", {}); }), "model");
    EXPECT_EQ(field_of([&] { hes::set_model(o, "paper", {{"fuel_map", "spline"}}); }), "model.fuel_map");
    EXPECT_EQ(field_of([&] { hes::set_model(o, "paper", {{"fuelmap", "bilinear"}}); }), "model.fuelmap");
    EXPECT_EQ(field_of([&] { hes::set_whtc_weights(o, 0.5, 0.5, 0.5); }), "whtc_weights");
    // The per-axle model needs axles in the vehicle file.
    hes::Options axle;
    hes::set_model(axle, "paper", {{"rolling_resistance", "vecto_axles"}});
    EXPECT_THROW(hes::simulate(truck(), hes_test::constant_cycle(5, 30), axle), hes::InputError);
}

TEST(ModelOptions, VectoClutchSlipsJustAboveIdleConservingPower) {
    hes::CycleColumns c;
    for (int t = 0; t <= 10; ++t) c.time_s.push_back(t), c.speed_kmh.push_back(t < 2 ? 0.0 : 1.0 * (t - 1));
    const auto res = hes::simulate(truck(), hes::build_cycle(c), vecto());
    // k = 0.03 / ((n_idle + 0.03 (n_rated - n_idle)) / n_rated); n = k n_idle / n_rated (n_rated - n_idle) + n_idle.
    const double idle = 600, rated = 2500, k = 0.03 / ((idle + 0.03 * (rated - idle)) / rated);
    EXPECT_EQ(res.steps(2, hes::kClutchState), hes::kClutchSlipping);
    EXPECT_NEAR(res.steps(2, hes::kEngineSpeed), k * idle / rated * (rated - idle) + idle, 1e-9);  // 652.05 rpm
    EXPECT_NEAR(res.steps(2, hes::kPowerFirst + hes::kClutchLoss), 0.0, 1e-9);
}

TEST(ModelOptions, EndOfStepSchemeUsesTheExactMeanAirPowerAndTheEndSpeed) {
    hes::CycleColumns c;
    for (int t = 0; t <= 30; ++t) c.time_s.push_back(t), c.speed_kmh.push_back(36 + 1.8 * t);  // 0.5 m/s2 from 10 m/s
    const auto res = hes::simulate(truck(), hes::build_cycle(c), vecto());
    const int k = 10;
    const double v0 = 10 + 0.5 * k, v1 = v0 + 0.5, vm = 0.5 * (v0 + v1);
    // The hand-check truck has no crosswind correction: P_air,mean = rho/2 CdA (v1^4 - v0^4) / (4 a dt).
    const double p_mean = 0.5 * 1.188 * 6.0 * (std::pow(v1, 4) - std::pow(v0, 4)) / (4 * 0.5 * 1.0);
    EXPECT_NEAR(res.steps(k, hes::kPowerFirst + hes::kAirDrag) * 1e3, p_mean / vm * v1, 1e-6);  // F_air at the end speed
    const double w_end = v1 / 0.5 * 4.0 * 60 / (2 * M_PI);  // wheel rpm x final drive
    const int gear = static_cast<int>(res.steps(k, hes::kGear));
    const double ratios[] = {6.0, 3.6, 2.2, 1.5, 1.0, 0.8};
    EXPECT_NEAR(res.steps(k, hes::kEngineSpeed), w_end * ratios[gear - 1], 1e-9);
    EXPECT_LT(std::abs(res.total.ledger_residual_kwh()), 1e-9 * res.total.engine_positive_kwh);
}

TEST(ModelOptions, ImposedGearsReplaceTheShiftStrategyAndNeutralClosesTheLedger) {
    hes::CycleColumns c;
    for (int t = 0; t <= 40; ++t) {
        c.time_s.push_back(t);
        c.speed_kmh.push_back(t < 2 ? 0.0 : std::min(40.0, 2.0 * (t - 1)));
        c.gear.push_back(t < 2 ? 0 : t < 10 ? 2 : t < 12 ? 0 : 4);  // 2nd, a 2 s neutral, then 4th
    }
    for (const char* preset : {"paper", "vecto"}) {
        hes::Options o;
        hes::set_model(o, preset, {{"rolling_resistance", "paper"}});
        const auto res = hes::simulate(truck(), hes::build_cycle(c), o);
        for (int k = 2; k < 40; ++k) EXPECT_EQ(res.steps(k, hes::kGear), c.gear[k]) << preset << " step " << k;
        EXPECT_EQ(res.steps(10, hes::kClutchState), hes::kClutchOpen);
        EXPECT_LT(res.steps(10, hes::kPowerFirst + hes::kTractionShortfall), 0.0);  // accelerating with no drive
        EXPECT_LT(std::abs(res.total.ledger_residual_kwh()), 1e-9 * res.total.engine_positive_kwh) << preset;
        EXPECT_EQ(res.total.reduced_speed_steps, 0);  // the imposed trace is kept
    }
    c.gear[20] = 9;
    EXPECT_THROW(hes::simulate(truck(), hes::build_cycle(c)), hes::InputError);  // the box has 6 gears
}

TEST(ModelOptions, TriangulatedFuelMapStaysCloseToBilinearAndCo2BasisFollowsTheChoice) {
    // On the default truck's dense map (100 rpm x ~100 Nm cells) the two interpolations differ
    // only by the curvature inside a cell.
    const auto cycle = hes::parse_cycle_csv(hes::default_cycle_csv());
    const hes::Vehicle v = hes::load_vehicle_json(hes::default_vehicle_json());
    const auto bilinear = hes::simulate(v, cycle, vecto({{"fuel_map", "bilinear"}}));
    const auto triangulated = hes::simulate(v, cycle, vecto());
    EXPECT_EQ(triangulated.total.fuel_map_outside_steps, 0);
    EXPECT_NEAR(triangulated.total.fuel_map_g, bilinear.total.fuel_map_g, 0.01 * bilinear.total.fuel_map_g);
    EXPECT_NE(triangulated.total.fuel_map_g, bilinear.total.fuel_map_g);
    // VECTO 3.0.1: CO2 = 3.16 x map fuel (before the WHTC correction).
    EXPECT_NEAR(triangulated.total.co2_g, 3.16 * triangulated.total.fuel_map_g, 1e-9 * triangulated.total.co2_g);
    const auto v22 = hes::simulate(v, cycle, vecto({{"co2", "vecto_2.2"}}));
    EXPECT_NEAR(v22.total.co2_g, 3.16 * v22.total.fuel_g, 1e-9 * v22.total.co2_g);
}

TEST(ModelOptions, VectoIdleControllerHoldsThenRunsDownInANeutral) {
    // Accelerate in 3rd, then 6 s in neutral while rolling: the engine holds its speed while the
    // falling power target exceeds the aux power, then runs down towards idle, never below it.
    hes::CycleColumns c;
    for (int t = 0; t <= 30; ++t) {
        c.time_s.push_back(t);
        c.speed_kmh.push_back(t < 2 ? 0.0 : t < 20 ? 2.0 * (t - 1) : 38.0 - 0.5 * (t - 20));
        c.gear.push_back(t < 2 ? 0 : t < 20 ? 3 : t < 26 ? 0 : 3);
    }
    const auto res = hes::simulate(truck(), hes::build_cycle(c), vecto());
    const double before = res.steps(19, hes::kEngineSpeed);
    EXPECT_DOUBLE_EQ(res.steps(20, hes::kEngineSpeed), before);  // t = 1 s: target still above P_aux
    EXPECT_LT(res.steps(23, hes::kEngineSpeed), before);          // t >= 4/3 s: running down
    for (int k = 20; k < 26; ++k) {
        EXPECT_GE(res.steps(k, hes::kEngineSpeed), 600.0 - 1e-9);
        EXPECT_LE(res.steps(k, hes::kEngineSpeed), res.steps(k - 1, hes::kEngineSpeed) + 1e-9);
    }
    EXPECT_LT(std::abs(res.total.ledger_residual_kwh()), 1e-9 * res.total.engine_positive_kwh);
}
