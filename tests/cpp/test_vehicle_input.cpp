#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "hes/error.hpp"
#include "hes/run.hpp"
#include "hes/vehicle.hpp"
#include "test_support.hpp"

using hes_test::json;

namespace {

// Applies `mutate` to the hand-check vehicle and expects an InputError naming `field`.
void expect_rejected(const std::function<void(json&)>& mutate, const std::string& field) {
    json j = hes_test::simple_vehicle();
    mutate(j);
    try {
        hes::load_vehicle_json(j.dump());
        ADD_FAILURE() << "accepted a vehicle with bad " << field;
    } catch (const hes::InputError& e) {
        EXPECT_EQ(e.field().rfind(field, 0), 0u) << "field was " << e.field() << " (" << e.what() << ")";
        EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
    }
}

}  // namespace

TEST(VehicleInput, AcceptsTheHandCheckVehicle) {
    const hes::Vehicle v = hes::load_vehicle_json(hes_test::simple_vehicle().dump());
    EXPECT_DOUBLE_EQ(v.mass_kg, 12000.0);
    EXPECT_DOUBLE_EQ(v.payload_kg, 2000.0);
    EXPECT_DOUBLE_EQ(v.wheel_radius_m, 0.5);
    // Flat 1500 Nm: maximum power at the last speed of the curve.
    EXPECT_NEAR(v.engine.rated_speed * 30 / M_PI, 2500.0, 1e-9);
    EXPECT_NEAR(v.engine.max_power_w, 1500.0 * 2500.0 * M_PI / 30, 1e-6);
}

TEST(VehicleInput, EffectiveRadiusFromTheFreeRadiusByEq5) {
    json j = hes_test::simple_vehicle();
    j["vehicle"].erase("tyre_dynamic_radius_m");
    j["vehicle"]["tyre_free_radius_m"] = 0.52;
    EXPECT_NEAR(hes::load_vehicle_json(j.dump()).wheel_radius_m, 0.52 * 3 / M_PI, 1e-15);
}

TEST(VehicleInput, PassengersWeigh65kgEach) {
    json j = hes_test::simple_vehicle();
    j["vehicle"]["category"] = "bus";
    j["vehicle"]["passengers"] = 30;
    j["vehicle"]["payload_fraction"] = 0.0;
    EXPECT_DOUBLE_EQ(hes::load_vehicle_json(j.dump()).mass_kg, 10000.0 + 30 * 65.0);
}

TEST(VehicleInput, RatedPointOnASlopedSegmentIsTheExactMaximum) {
    // Between 2000 rpm / 1000 Nm and 3000 rpm / 0 Nm, P = w*T peaks at 1500 rpm... outside the
    // segment, so the vertex 2000 rpm wins; with a gentler slope the interior maximum is taken.
    json j = hes_test::simple_vehicle();
    auto& fl = j["engine"]["full_load_curve"];
    fl = {{"speed_rpm", {500, 2000, 5000}}, {"full_load_torque_nm", {1000, 1000, 0}}, {"drag_torque_nm", {-50, -60, -90}}};
    auto& fm = j["engine"]["fuel_map"];
    fm = {{"speed_rpm", {500, 500, 5000, 5000}}, {"torque_nm", {-100, 1100, -100, 1100}}, {"fuel_g_per_h", {0, 9000, 0, 90000}}};
    const hes::Vehicle v = hes::load_vehicle_json(j.dump());
    // T = 1000 - (w - w2000) * 1000 / (w5000 - w2000); P' = 0 at w = (w5000) / 2 = 2500 rpm.
    EXPECT_NEAR(v.engine.rated_speed * 30 / M_PI, 2500.0, 1e-9);
}

TEST(VehicleInput, DefaultVehicleLoadsAndIsDocumentedScale) {
    const hes::Vehicle v = hes::load_vehicle_json(hes::default_vehicle_json());
    EXPECT_NEAR(v.engine.max_power_w, 206e3, 0.01 * 206e3);  // 280 PS
    EXPECT_NEAR(v.engine.displacement_m3, 6.3e-3, 1e-9);
    EXPECT_EQ(v.gearbox.gears.size(), 6u);
}

TEST(VehicleInput, DefaultShiftThresholdsNeverHunt) {
    for (int gears : {6, 12}) {
        const hes::Vehicle v = hes::load_vehicle_json(hes_test::simple_vehicle(gears).dump());
        const auto& g = v.gearbox;
        for (std::size_t i = 0; i + 1 < g.gears.size(); ++i) {
            const double landing = g.shift[i].upshift_threshold * g.gears[i + 1].ratio() / g.gears[i].ratio();
            EXPECT_GT(landing, g.shift[i + 1].downshift_threshold) << "gear " << i + 1;
        }
    }
}

TEST(VehicleInput, RejectsMalformedFiles) {
    EXPECT_THROW(hes::load_vehicle_json("{not json"), hes::InputError);
    EXPECT_THROW(hes::load_vehicle_json("[1,2]"), hes::InputError);
    expect_rejected([](json& j) { j["format_version"] = 7; }, "format_version");
    expect_rejected([](json& j) { j["vehicle"].erase("curb_mass_kg"); }, "vehicle.curb_mass_kg");
    expect_rejected([](json& j) { j["vehicle"]["curb_mass_kg"] = -5; }, "vehicle.curb_mass_kg");
    expect_rejected([](json& j) { j["vehicle"]["curb_mass_kg"] = "heavy"; }, "vehicle.curb_mass_kg");
    expect_rejected([](json& j) { j["vehicle"]["category"] = "van"; }, "vehicle.category");
    expect_rejected([](json& j) { j["vehicle"]["payload_fraction"] = 1.5; }, "vehicle.payload_fraction");
    expect_rejected([](json& j) { j["vehicle"]["cda_m2"] = 0; }, "vehicle.cda_m2");
    expect_rejected([](json& j) { j["vehicle"]["tyre_dynamic_radius_m"] = 5.0; }, "vehicle.tyre_dynamic_radius_m");
    expect_rejected([](json& j) { j["vehicle"]["cdA_m2"] = 5.0; }, "vehicle.cdA_m2");  // unknown field (typo)
    expect_rejected([](json& j) { j["engine"]["fuel"] = "petrol"; }, "engine.fuel");
    expect_rejected([](json& j) { j["engine"]["full_load_curve"]["speed_rpm"][3] = 100; }, "engine.full_load_curve");
    expect_rejected([](json& j) { j["engine"]["full_load_curve"]["drag_torque_nm"][0] = 50; }, "engine.full_load_curve.drag_torque_nm");
    expect_rejected([](json& j) { j["engine"]["full_load_curve"]["full_load_torque_nm"].erase(0); }, "engine.full_load_curve");
    expect_rejected([](json& j) { j["engine"]["fuel_map"]["fuel_g_per_h"][4] = -1; }, "engine.fuel_map.fuel_g_per_h");
    // A fuel map that stops below the full-load torque does not cover the engine's range.
    expect_rejected([](json& j) { for (auto& t : j["engine"]["fuel_map"]["torque_nm"]) if (t.get<double>() > 1000) t = 1000.0; },
                    "engine.fuel_map.torque_nm");
    // A map that ends before the full-load curve's last speed.
    expect_rejected([](json& j) {
        auto& m = j["engine"]["fuel_map"];
        for (int k = 0; k < 3; ++k) m["speed_rpm"].erase(m["speed_rpm"].size() - 1), m["torque_nm"].erase(m["torque_nm"].size() - 1),
            m["fuel_g_per_h"].erase(m["fuel_g_per_h"].size() - 1);
    }, "engine.fuel_map.speed_rpm");
    expect_rejected([](json& j) { j["engine"]["whtc_correction"]["urban"] = 7.0; }, "engine.whtc_correction.urban");
    expect_rejected([](json& j) { j["gearbox"]["gears"] = json::array(); }, "gearbox.gears");
    expect_rejected([](json& j) { j["gearbox"]["gears"][2]["ratio"] = 9.0; }, "gearbox.gears[2].ratio");
    expect_rejected([](json& j) { j["gearbox"]["gears"][1]["efficiency"] = 1.2; }, "gearbox.gears[1].efficiency");
    expect_rejected([](json& j) { j["gearbox"]["gears"][1].erase("efficiency"); }, "gearbox.gears[1]");
    expect_rejected([](json& j) { j["gearbox"]["start_gear"] = 9; }, "gearbox.start_gear");
    expect_rejected([](json& j) { j["gearbox"]["gears"][0]["upshift_threshold"] = 0.3; j["gearbox"]["gears"][0]["downshift_threshold"] = 0.4; },
                    "gearbox.gears[0].downshift_threshold");
    expect_rejected([](json& j) {
        j["final_drive"].erase("efficiency");
        j["final_drive"]["loss_map"] = {{"input_speed_rpm", {0, 0, 3000, 3000}}, {"input_torque_nm", {-100, 100, -100, 100}},
                                        {"torque_loss_nm", {1, 1, 1, 1}}};
    }, "final_drive.loss_map.input_torque_nm");  // does not cover 1500 Nm x 6.0
    expect_rejected([](json& j) { j["retarder"] = {{"type", "gearbox_output"}}; }, "retarder.loss_curve");
    expect_rejected([](json& j) { j["retarder"] = {{"type", "hydraulic"}}; }, "retarder.type");
    expect_rejected([](json& j) { j["auxiliaries"]["power_w"] = -10; }, "auxiliaries.power_w");
}

TEST(VehicleInput, BusServiceAndFrontalArea) {
    json j = hes_test::simple_vehicle();
    j["vehicle"]["category"] = "bus";
    j["vehicle"]["bus_service"] = "express";
    j["vehicle"]["frontal_area_m2"] = 7.5;
    const hes::Vehicle v = hes::load_vehicle_json(j.dump());
    EXPECT_EQ(v.bus_service, hes::BusService::Express);
    EXPECT_DOUBLE_EQ(v.frontal_area_m2, 7.5);
    EXPECT_EQ(hes::load_vehicle_json(hes_test::simple_vehicle().dump()).bus_service, hes::BusService::None);
    expect_rejected([](json& x) { x["vehicle"]["bus_service"] = "city"; }, "vehicle.bus_service");  // a truck
    expect_rejected([](json& x) { x["vehicle"]["category"] = "bus", x["vehicle"]["bus_service"] = "tour"; }, "vehicle.bus_service");
    expect_rejected([](json& x) { x["vehicle"]["frontal_area_m2"] = 0.2; }, "vehicle.frontal_area_m2");
}

// A file without wheels_inertia_kgm2 gets it from the tyre: per wheel 12.38 D^4.068 kg m2
// (tools/fit_wheel_inertia.py), D = 2 x free radius; 6 wheels by default, 12 for a tractor,
// the tyres of the axles when given. Hand numbers: 0.797^4.068 = exp(4.068 ln 0.797) = 0.3973127.
TEST(VehicleInput, WheelsInertiaDefaultsFromTheTyre) {
    json j = hes_test::simple_vehicle();
    j["vehicle"].erase("wheels_inertia_kgm2");
    j["vehicle"].erase("tyre_dynamic_radius_m");
    j["vehicle"]["tyre_free_radius_m"] = 0.3985;  // 235/75 R17.5: D = 0.797 m
    hes::Vehicle v = hes::load_vehicle_json(j.dump());
    EXPECT_NEAR(v.wheels_inertia_kgm2, 6 * 12.38 * 0.3973127, 1e-6);  // 29.51 (VECTO's table: 6 x 4.5 = 27.0)
    EXPECT_NE(v.wheels_inertia_source.find("6 wheels"), std::string::npos) << v.wheels_inertia_source;
    EXPECT_NE(v.wheels_inertia_source.find("tyre_free_radius_m"), std::string::npos);

    j["vehicle"]["category"] = "tractor";
    v = hes::load_vehicle_json(j.dump());
    EXPECT_NEAR(v.wheels_inertia_kgm2, 12 * 12.38 * 0.3973127, 1e-6);

    j["vehicle"]["axles"] = json::array({{{"rrc_iso", 0.006}, {"fz_iso_n", 30000}, {"tyres", 2}, {"load_share", 0.4}},
                                         {{"rrc_iso", 0.006}, {"fz_iso_n", 30000}, {"tyres", 4}, {"load_share", 0.6}}});
    v = hes::load_vehicle_json(j.dump());
    EXPECT_NEAR(v.wheels_inertia_kgm2, 6 * 12.38 * 0.3973127, 1e-6);
    EXPECT_NE(v.wheels_inertia_source.find("from the axles"), std::string::npos);

    // Only a dynamic radius: the free radius by eq. 5 inverted, r_free = r_dyn pi / 3.
    json k = hes_test::simple_vehicle();
    k["vehicle"].erase("wheels_inertia_kgm2");
    k["vehicle"]["tyre_dynamic_radius_m"] = 0.45;  // D = 0.9 pi / 3 = 0.942478 m
    v = hes::load_vehicle_json(k.dump());
    EXPECT_NEAR(v.wheels_inertia_kgm2, 6 * 12.38 * std::exp(4.068 * std::log(0.9 * M_PI / 3)), 1e-9);
    EXPECT_NEAR(v.wheels_inertia_kgm2, 58.372, 1e-3);

    // Given in the file: used as is, no source recorded (summary.json unchanged).
    v = hes::load_vehicle_json(hes_test::simple_vehicle().dump());
    EXPECT_TRUE(v.wheels_inertia_source.empty());
}
