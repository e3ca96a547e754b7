// The shift state machine and the speed-reduction retry.
#include <gtest/gtest.h>

#include <cmath>

#include "hes/run.hpp"
#include "hes/simulator.hpp"
#include "test_support.hpp"

namespace {

hes::Cycle demo() { return hes::parse_cycle_csv(hes::default_cycle_csv()); }

struct Shift {
    double time_s;
    int from, to;
    double torque_use;  // engine torque / full load right after the shift
    bool emergency;     // engine below idle with the clutch slipping, or above the max speed
};

std::vector<Shift> shifts(const hes::Result& r) {
    std::vector<Shift> out;
    const auto& s = r.steps;
    for (Eigen::Index k = 1; k < s.rows(); ++k) {
        const int a = static_cast<int>(s(k - 1, hes::kGear)), b = static_cast<int>(s(k, hes::kGear));
        if (a == 0 || b == 0 || a == b) continue;
        // Shift decided for the step starting at time(k-1).
        out.push_back({s(k - 1, hes::kTime), a, b, s(k, hes::kEngineTorque) / s(k, hes::kFullLoadTorque),
                       s(k, hes::kSpeedReduced) > 0 || s(k - 1, hes::kClutchState) != hes::kClutchEngaged});
    }
    return out;
}

}  // namespace

TEST(Shifting, NoShiftInsideTheDelay) {
    const hes::Vehicle v = hes::load_vehicle_json(hes_test::simple_vehicle(12).dump());
    const auto res = hes::simulate(v, demo());
    const auto list = shifts(res);
    ASSERT_GT(list.size(), 20u);
    for (std::size_t i = 1; i < list.size(); ++i) {
        if (list[i].emergency) continue;
        EXPECT_GE(list[i].time_s - list[i - 1].time_s, v.gearbox.shift_delay_s - 1e-9)
            << "shift " << list[i].from << "->" << list[i].to << " at " << list[i].time_s;
    }
}

TEST(Shifting, SkipGearOnlyOnBoxesOfMoreThanSevenGearsAndWithTheLargerReserve) {
    const hes::Vehicle v12 = hes::load_vehicle_json(hes_test::simple_vehicle(12).dump());
    const auto list12 = shifts(hes::simulate(v12, demo()));
    int skips = 0;
    for (const auto& s : list12)
        if (s.to - s.from == 2) {
            ++skips;
            EXPECT_LT(s.torque_use + v12.gearbox.skip_gear_torque_reserve, 1.0) << "at " << s.time_s;
        }
    EXPECT_GT(skips, 0);
    for (const auto& s : shifts(hes::simulate(hes::load_vehicle_json(hes_test::simple_vehicle(6).dump()), demo())))
        EXPECT_LE(s.to - s.from, 1) << "6-speed box skipped a gear at " << s.time_s;
    auto j = hes_test::simple_vehicle(12);
    j["gearbox"]["skip_gears"] = false;
    for (const auto& s : shifts(hes::simulate(hes::load_vehicle_json(j.dump()), demo())))
        EXPECT_LE(s.to - s.from, 1) << "skip_gears=false skipped at " << s.time_s;
}

TEST(Shifting, UpshiftsKeepTheTorqueReserve) {
    const hes::Vehicle v = hes::load_vehicle_json(hes_test::simple_vehicle(6).dump());
    for (const auto& s : shifts(hes::simulate(v, demo())))
        if (s.to == s.from + 1 && !s.emergency) EXPECT_LT(s.torque_use + v.gearbox.torque_reserve, 1.0 + 1e-9) << s.time_s;
}

TEST(Shifting, LaunchFromRestEngagesAGearAndSlipsTheClutch) {
    const hes::Vehicle v = hes::load_vehicle_json(hes_test::simple_vehicle(6).dump());
    hes::CycleColumns c;
    for (int t = 0; t <= 30; ++t) c.time_s.push_back(t), c.speed_kmh.push_back(t < 3 ? 0.0 : std::min(40.0, 2.0 * (t - 3)));
    const auto res = hes::simulate(v, hes::build_cycle(c));
    EXPECT_EQ(res.steps(1, hes::kGear), 0);                        // at rest: no gear
    EXPECT_GE(res.steps(3, hes::kGear), 1);                        // drive-off step
    EXPECT_EQ(res.steps(3, hes::kClutchState), hes::kClutchSlipping);
    EXPECT_NEAR(res.steps(3, hes::kEngineSpeed), 600.0, 1e-9);     // held at idle while slipping
    EXPECT_GT(res.steps(3, hes::kPowerFirst + hes::kClutchLoss), 0.0);
    EXPECT_EQ(res.total.reduced_speed_steps, 0);
}

// An underpowered truck (300 Nm) meets an 8 % climb: it falls behind without ever exceeding full
// load, then catches up on the flat.
TEST(Retry, UnderpoweredTruckFallsBehindNeverExceedsFullLoadAndCatchesUp) {
    const hes::Vehicle v = hes::load_vehicle_json(hes_test::simple_vehicle(6, 300.0).dump());
    hes::CycleColumns c;
    for (int t = 0; t <= 600; ++t) {
        c.time_s.push_back(t);
        c.speed_kmh.push_back(t < 30 ? t * 2.0 : 60.0);
        c.grade_percent.push_back(t >= 100 && t < 300 ? 8.0 : 0.0);
    }
    const auto res = hes::simulate(v, hes::build_cycle(c));
    const auto& s = res.steps;
    EXPECT_GT(res.total.reduced_speed_time_s, 100.0);
    EXPECT_GT(res.total.max_speed_deficit_kmh, 20.0);
    for (Eigen::Index k = 0; k < s.rows(); ++k)
        ASSERT_LE(s(k, hes::kEngineTorque), s(k, hes::kFullLoadTorque) * (1 + 1e-9) + 1e-9) << "step " << k;
    EXPECT_LT(s(250, hes::kSpeed), 40.0);            // on the climb it is well below the target
    EXPECT_NEAR(s(s.rows() - 1, hes::kSpeed), 60.0, 1e-9);  // back on target at the end
    // Distance comes from the speed actually driven, so the truck is behind the target trace.
    double target_km = 0;
    for (Eigen::Index k = 0; k < s.rows(); ++k) target_km += 0.5 * (c.speed_kmh[k] + c.speed_kmh[k + 1]) / 3.6e3;
    EXPECT_LT(res.total.distance_km, target_km - 0.5);
    EXPECT_LT(std::abs(res.total.ledger_residual_kwh()), 1e-9 * res.total.engine_positive_kwh);
}

TEST(Shifting, PerGearShiftDelayOverridesTheGearboxDefault) {
    auto j = hes_test::simple_vehicle(6);
    j["gearbox"]["gears"][1]["shift_delay_s"] = 8.0;  // stay at least 8 s in 2nd
    const hes::Vehicle v = hes::load_vehicle_json(j.dump());
    EXPECT_DOUBLE_EQ(v.gearbox.shift[1].shift_delay_s, 8.0);
    EXPECT_DOUBLE_EQ(v.gearbox.shift[2].shift_delay_s, 2.0);
    const auto list = shifts(hes::simulate(v, demo()));
    int checked = 0;
    for (std::size_t i = 1; i < list.size(); ++i)
        if (list[i].from == 2 && list[i - 1].to == 2 && !list[i].emergency) {
            EXPECT_GE(list[i].time_s - list[i - 1].time_s, 8.0 - 1e-9) << list[i].time_s;
            ++checked;
        }
    EXPECT_GT(checked, 0);
}
