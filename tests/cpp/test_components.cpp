#include <gtest/gtest.h>

#include <cmath>

#include "hes/error.hpp"
#include "hes/vehicle.hpp"

using hes::GearStage;

TEST(GearStage, EfficiencyLossesDependOnPowerDirection) {
    const GearStage g = GearStage::with_efficiency(4.0, 0.95);
    hes::RowMapCursor c;
    EXPECT_DOUBLE_EQ(g.input_torque(100, 400.0, c), 400.0 / (4.0 * 0.95));   // driving
    EXPECT_DOUBLE_EQ(g.input_torque(100, -400.0, c), -400.0 * 0.95 / 4.0);  // motoring
    EXPECT_NEAR(g.output_torque(100, g.input_torque(100, 400.0, c), c), 400.0, 1e-12);
    EXPECT_NEAR(g.output_torque(100, g.input_torque(100, -400.0, c), c), -400.0, 1e-12);
}

// Loss 40 Nm + 1.5 % of |T_in| (the form of VECTO's generic axle map): the inverse lookup must
// return T_in with (T_in - loss) * ratio = T_out, exactly where the map is linear.
TEST(GearStage, LossMapInverseMatchesTheDefiningRelation) {
    std::vector<double> w, t, l;
    for (double speed : {0.0, 100.0, 200.0})
        for (double tin : {-5000.0, -1000.0, 0.0, 1000.0, 5000.0, 35000.0})
            w.push_back(speed), t.push_back(tin), l.push_back(40.0 + 0.015 * std::abs(tin));
    const GearStage g = GearStage::with_loss_map(2.59, w, t, l, "axle");
    hes::RowMapCursor c;
    for (double tin : {500.0, 2500.0, 20000.0}) {
        const double tout = (tin - 40.0 - 0.015 * tin) * 2.59;
        EXPECT_NEAR(g.input_torque(150.0, tout, c), tin, 1e-9);
        EXPECT_NEAR(g.output_torque(150.0, tin, c), tout, 1e-9);
    }
    // Motoring (T_in < 0): loss still positive, so |T_out| < |T_in| * ratio... seen from the
    // output, the input torque is less negative than T_out / ratio.
    const double tout = (-3000.0 - 40.0 - 0.015 * 3000.0) * 2.59;
    EXPECT_NEAR(g.input_torque(150.0, tout, c), -3000.0, 1e-9);
}

TEST(GearStage, RejectsANonInvertibleMap) {
    // Loss grows faster than the input torque between the two points.
    std::vector<double> w{0, 0, 100, 100}, t{0, 100, 0, 100}, l{0, 150, 0, 150};
    EXPECT_THROW(GearStage::with_loss_map(2.0, w, t, l, "gearbox.gears[0].loss_map"), hes::InputError);
}

// VECTO 3.0.1 CdA(v) values for the 40t tractor (CdA0 6.2985) and the 12t rigid (5.28), from
// vecto-model-notes 3.3, reproduced as factors.
TEST(Crosswind, MatchesVectoDeclarationTable) {
    const auto tractor = hes::vecto_crosswind_factor(hes::VehicleCategory::Tractor, 6.2985);
    EXPECT_NEAR(tractor(60 / 3.6) * 6.2985, 7.9552, 5e-4);
    EXPECT_NEAR(tractor(85 / 3.6) * 6.2985, 7.2978, 5e-4);
    EXPECT_NEAR(tractor(100 / 3.6) * 6.2985, 7.0740, 5e-4);
    EXPECT_NEAR(tractor(30 / 3.6), tractor(60 / 3.6), 1e-12);  // flat below 60 km/h
    const auto rigid = hes::vecto_crosswind_factor(hes::VehicleCategory::RigidTruck, 5.28);
    EXPECT_NEAR(rigid(80 / 3.6) * 5.28, 5.8452, 5e-4);
    EXPECT_NEAR(rigid(85 / 3.6), 1.097, 1e-3);  // +9.7 % at 85 km/h
}
