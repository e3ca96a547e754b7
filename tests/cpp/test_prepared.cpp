// PreparedVehicle and simulate_many: runs from several threads over one prepared vehicle equal
// serial runs bit for bit; a variant equals the same change made in the vehicle file.
#include <gtest/gtest.h>

#include <cstring>

#include "hes/error.hpp"
#include "hes/prepared.hpp"
#include "hes/run.hpp"
#include "hes/simulator.hpp"
#include "test_support.hpp"

namespace {

bool same_bits(const hes::Summary& a, const hes::Summary& b) {
    return a.steps == b.steps && std::memcmp(&a.fuel_g, &b.fuel_g, sizeof(double)) == 0 &&
           std::memcmp(&a.co2_g, &b.co2_g, sizeof(double)) == 0 &&
           std::memcmp(a.energy_kwh, b.energy_kwh, sizeof a.energy_kwh) == 0 && a.gear_shifts == b.gear_shifts &&
           std::memcmp(&a.distance_km, &b.distance_km, sizeof(double)) == 0;
}

bool same_bits(const hes::Result& a, const hes::Result& b) {
    if (!same_bits(a.total, b.total) || a.phases.size() != b.phases.size()) return false;
    for (std::size_t i = 0; i < a.phases.size(); ++i)
        if (!same_bits(a.phases[i], b.phases[i])) return false;
    return a.steps.size() == b.steps.size() &&
           std::memcmp(a.steps.data(), b.steps.data(), sizeof(double) * static_cast<std::size_t>(a.steps.size())) == 0;
}

struct Inputs {
    hes::Vehicle vehicle = hes::load_vehicle_json(hes::default_vehicle_json());
    hes::Cycle cycle = hes::parse_cycle_csv(hes::default_cycle_csv());
};

}  // namespace

TEST(Prepared, SimulateOfPreparedEqualsSimulateOfVehicle) {
    Inputs in;
    const auto p = hes::prepare(in.vehicle, {});
    EXPECT_TRUE(same_bits(hes::simulate(*p, in.cycle, true), hes::simulate(in.vehicle, in.cycle)));
}

TEST(Prepared, TwoThreadsGiveTheSerialResultsBitForBit) {
    Inputs in;
    hes::Options o;
    o.model = hes::model_preset("vecto");
    o.model.rolling_resistance = hes::RollingResistanceModel::Paper;  // the default truck has no axle data
    const auto p = hes::prepare(in.vehicle, o);
    std::vector<hes::Variant> variants;
    for (int i = 0; i < 16; ++i) {
        hes::Variant x;
        x.payload_fraction = i / 15.0;
        x.final_drive_ratio = i % 2 ? 4.3 : 0;
        variants.push_back(x);
    }
    const auto threaded = hes::simulate_many(*p, {&in.cycle}, variants, 2, true);
    const auto serial = hes::simulate_many(*p, {&in.cycle}, variants, 1, true);
    ASSERT_EQ(threaded.size(), variants.size());
    for (std::size_t i = 0; i < variants.size(); ++i) {
        EXPECT_TRUE(same_bits(threaded[i], serial[i])) << i;
        EXPECT_TRUE(same_bits(threaded[i], hes::simulate(*hes::prepare(*p, variants[i]), in.cycle, true))) << i;
    }
    EXPECT_NE(threaded[0].total.co2_g, threaded[15].total.co2_g);  // the variants reach the physics
}

TEST(Prepared, AVariantEqualsTheSameChangeInTheVehicleFile) {
    auto base = hes_test::simple_vehicle();
    const hes::Cycle cycle = hes::parse_cycle_csv(hes::default_cycle_csv());
    const auto p = hes::prepare(hes::load_vehicle_json(base.dump()), {});
    hes::Variant x;
    x.payload_fraction = 0.25;
    x.cda_m2 = 5.5;
    x.rolling_resistance_coefficient = 0.0065;
    x.final_drive_ratio = 4.5;
    auto changed = base;
    changed["vehicle"]["payload_fraction"] = 0.25;
    changed["vehicle"]["cda_m2"] = 5.5;
    changed["vehicle"]["rolling_resistance_coefficient"] = 0.0065;
    changed["final_drive"]["ratio"] = 4.5;
    const hes::Result via_variant = hes::simulate(*hes::prepare(*p, x), cycle, true);
    const hes::Result via_file = hes::simulate(hes::load_vehicle_json(changed.dump()), cycle);
    EXPECT_TRUE(same_bits(via_variant, via_file));
    EXPECT_EQ(via_variant.mass_kg, via_file.mass_kg);
}

TEST(Prepared, BadBatchInputNamesTheField) {
    Inputs in;
    const auto p = hes::prepare(in.vehicle, {});
    hes::Variant bad;
    bad.cda_m2 = 100;
    try {
        hes::simulate_many(*p, {&in.cycle}, {bad}, 2, false);
        FAIL();
    } catch (const hes::InputError& e) {
        EXPECT_EQ(e.field(), "cda_m2");
    }
    EXPECT_THROW(hes::simulate_many(*p, {&in.cycle, &in.cycle, &in.cycle}, {hes::Variant{}, hes::Variant{}}, 2, false),
                 hes::InputError);
}
