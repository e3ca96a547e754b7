// PreparedVehicle and simulate_many: runs from several threads over one prepared vehicle equal
// serial runs bit for bit; a variant equals the same change made in the vehicle file.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include <nlohmann/json.hpp>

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

TEST(Prepared, SummaryTableHoldsTheNumbersOfTheSummaryDocuments) {
    Inputs in;
    const auto p = hes::prepare(in.vehicle, {});
    hes::Cycle flat = hes::parse_cycle_csv("time_s,speed_kmh\n0,0\n1,5\n2,10\n3,10\n");
    const std::vector<const hes::Cycle*> cycles{&in.cycle, &flat};
    hes::Variant empty;
    empty.payload_fraction = 0;  // no payload: co2_g_per_tkm is null
    const std::vector<hes::Variant> variants{hes::Variant{}, empty};
    const hes::SummaryTable t = hes::summary_table_many(*p, cycles, variants, 2, false);
    const hes::InputRecord record{"cycle", "x", "y"};
    const std::vector<std::string> docs = hes::summaries_many(*p, cycles, {record, record}, record, variants, 1, false);
    const std::size_t k = t.columns.size();
    ASSERT_EQ(t.rows, 2u);
    ASSERT_EQ(t.values.size(), 2 * k);
    auto at = [&](std::size_t row, const std::string& name) {
        for (std::size_t c = 0; c < k; ++c)
            if (t.columns[c] == name) return t.values[row * k + c];
        ADD_FAILURE() << "no column " << name;
        return 0.0;
    };
    std::size_t compared = 0;
    for (std::size_t i = 0; i < 2; ++i) {
        const auto j = nlohmann::ordered_json::parse(docs[i]);
        auto check = [&](const std::string& prefix, const nlohmann::ordered_json& object) {
            for (const auto& [key, value] : object.items()) {
                if (key == "phase") continue;
                const auto leaf = [&](const std::string& name, const nlohmann::ordered_json& v) {
                    const double got = at(i, name);
                    if (v.is_null()) EXPECT_TRUE(std::isnan(got)) << name;
                    else {
                        const double want = v.get<double>();
                        EXPECT_EQ(std::memcmp(&got, &want, sizeof want), 0) << name << ": " << got << " vs " << want;
                    }
                    ++compared;
                };
                if (value.is_object())
                    for (const auto& [k2, v2] : value.items()) leaf(prefix + key + "." + k2, v2);
                else
                    leaf(prefix + key, value);
            }
        };
        check("", j["summary"]);
        for (const auto& [phase, values] : j["phases"].items()) check(phase + ".", values);
        EXPECT_EQ(at(i, "mass_kg"), j["vehicle"]["mass_kg"].get<double>());
        EXPECT_EQ(at(i, "payload_kg"), j["vehicle"]["payload_kg"].get<double>());
        compared += 2;
    }
    std::vector<std::string> phase_columns;
    hes::summary_column_names(false, "", phase_columns);
    ASSERT_FALSE(in.cycle.phase_names.empty());
    EXPECT_EQ(compared, 2 * k - in.cycle.phase_names.size() * phase_columns.size());  // every number, once
    EXPECT_TRUE(std::isnan(at(1, "co2_g_per_tkm")));
    EXPECT_TRUE(std::isnan(at(1, in.cycle.phase_names[0] + ".co2_g_per_km")));  // the flat cycle has no phases
    EXPECT_EQ(at(1, "steps"), 3);
}

// The table's per-run work runs on the pool's threads, a repeated variant is prepared once per
// thread, a cycle's own facts once per distinct cycle: none of it may change a number or a
// warning. Two threads against one, and each row's warnings against run_warnings of that run.
TEST(Prepared, SummaryTableOnThreadsEqualsSerialWithRepeatedVariantsAndCycles) {
    Inputs in;
    const auto p = hes::prepare(in.vehicle, {});
    const hes::Cycle rest = hes::parse_cycle_csv("time_s,speed_kmh\n0,0\n1,0\n2,0\n");  // never moves: a warning
    hes::Variant light, heavy;
    light.payload_fraction = 0.1;
    heavy.payload_fraction = 0.9;
    heavy.final_drive_ratio = 3.0;
    const std::vector<hes::Variant> variants{light, light, heavy, heavy, light, heavy};
    const std::vector<const hes::Cycle*> cycles{&in.cycle, &in.cycle, &rest, &in.cycle, &rest, &rest};
    const hes::SummaryTable two = hes::summary_table_many(*p, cycles, variants, 2, false, true);
    const hes::SummaryTable one = hes::summary_table_many(*p, cycles, variants, 1, false, true);
    ASSERT_EQ(two.columns, one.columns);
    ASSERT_EQ(two.values.size(), one.values.size());
    EXPECT_EQ(std::memcmp(two.values.data(), one.values.data(), one.values.size() * sizeof(double)), 0);
    ASSERT_EQ(two.warnings.size(), variants.size());
    for (std::size_t i = 0; i < variants.size(); ++i) {
        EXPECT_EQ(two.warnings[i], one.warnings[i]) << i;
        const hes::Result r = hes::simulate(*hes::prepare(*p, variants[i]), *cycles[i], false);
        EXPECT_EQ(two.warnings[i], hes::run_warnings(hes::apply_variant(in.vehicle, variants[i]), *cycles[i], r)) << i;
        const std::size_t k = two.columns.size();
        const std::size_t co2 = static_cast<std::size_t>(
            std::find(two.columns.begin(), two.columns.end(), "co2_g_per_km") - two.columns.begin());
        ASSERT_LT(co2, k);
        if (r.total.distance_km > 0) EXPECT_EQ(two.values[i * k + co2], r.total.co2_g / r.total.distance_km) << i;
        else EXPECT_TRUE(std::isnan(two.values[i * k + co2])) << i;
        EXPECT_EQ(two.values[i * k + k - 2], r.mass_kg) << i;  // mass_kg: the variant's loading
    }
    EXPECT_FALSE(two.warnings[2].empty());  // the cycle at rest warns
}
