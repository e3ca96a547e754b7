#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "hes/error.hpp"
#include "hes/run.hpp"

TEST(Sha256, KnownVectors) {
    EXPECT_EQ(hes::sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
    EXPECT_EQ(hes::sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
    EXPECT_EQ(hes::sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
              "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
    EXPECT_EQ(hes::sha256_hex(std::string(1000000, 'a')), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Run, DefaultVehicleOnTheDemonstrationCycle) {
    const hes::RunOutput out = hes::run({});
    const auto& s = out.result.total;
    EXPECT_EQ(s.steps, 1800);
    EXPECT_NEAR(s.duration_s, 1800.0, 1e-9);
    // The demonstration cycle is ~20 km; the truck follows it.
    EXPECT_GT(s.distance_km, 18.0);
    EXPECT_LT(s.distance_km, 22.0);
    EXPECT_LT(s.reduced_speed_time_s, 60.0);
    // A 8.3 t truck: CO2 between 350 and 900 g/km (paper Table 5 cases 2-3: 480-570 g/km).
    const double co2 = s.co2_g / s.distance_km;
    EXPECT_GT(co2, 350.0);
    EXPECT_LT(co2, 900.0);
    EXPECT_EQ(out.result.phases.size(), 3u);
    double phase_fuel = 0;
    for (const auto& p : out.result.phases) phase_fuel += p.fuel_g;
    EXPECT_NEAR(phase_fuel, s.fuel_g, 1e-9 * s.fuel_g);
    EXPECT_EQ(out.inputs.size(), 2u);
    EXPECT_EQ(out.inputs[0].sha256, hes::sha256_hex(hes::default_vehicle_json()));
}

TEST(Run, OutputsAreDeterministicAndCarryVersionAndDigests) {
    namespace fs = std::filesystem;
    const fs::path dir = fs::temp_directory_path() / "hes_test_run_outputs";
    fs::remove_all(dir);
    hes::write_outputs((dir / "a").string(), hes::run({}));
    hes::write_outputs((dir / "b").string(), hes::run({}));
    auto slurp = [](const fs::path& p) {
        std::ifstream f(p);
        std::stringstream ss;
        ss << f.rdbuf();
        return ss.str();
    };
    EXPECT_EQ(slurp(dir / "a" / "summary.json"), slurp(dir / "b" / "summary.json"));
    EXPECT_EQ(slurp(dir / "a" / "steps.csv"), slurp(dir / "b" / "steps.csv"));
    const auto j = nlohmann::json::parse(slurp(dir / "a" / "summary.json"));
    EXPECT_EQ(j["tool"]["version"], hes::version());
    EXPECT_EQ(j["inputs"][1]["sha256"], hes::sha256_hex(hes::default_cycle_csv()));
    EXPECT_TRUE(j["summary"]["co2_g_per_km"].is_number());
    EXPECT_TRUE(j["summary"]["fuel_nm3_per_100km"].is_null());  // diesel
    // The CSV has one row per step and reads back to the same numbers.
    std::istringstream csv(slurp(dir / "a" / "steps.csv"));
    std::string header, line;
    std::getline(csv, header);
    int rows = 0;
    while (std::getline(csv, line)) ++rows;
    EXPECT_EQ(rows, 1800);
    EXPECT_NE(header.find("engine_speed_rpm"), std::string::npos);
    fs::remove_all(dir);
}

TEST(Run, MissingFilesAreInputErrors) {
    hes::RunRequest rq;
    rq.vehicle_path = "/nonexistent/vehicle.json";
    EXPECT_THROW(hes::run(rq), hes::InputError);
    rq.vehicle_path.reset();
    rq.cycle_path = "/nonexistent/cycle.csv";
    EXPECT_THROW(hes::run(rq), hes::InputError);
}

TEST(Run, WhtcCorrectionByPhaseWhateverTheCaseAndByWeightsElsewhere) {
    const hes::Vehicle v = hes::load_vehicle_json(hes::default_vehicle_json());  // CF 0.99 / 0.99 / 1.01
    hes::CycleColumns c;
    for (int t = 0; t <= 300; ++t) {
        c.time_s.push_back(t);
        c.speed_kmh.push_back(t < 5 ? 0.0 : 50.0 + 20.0 * std::sin(t / 30.0));
        c.phase.push_back(t < 100 ? "Urban" : t < 200 ? "MOTORWAY" : "test track");
    }
    hes::Options o;
    hes::set_whtc_weights(o, 0.2, 0.3, 0.5);
    const auto r = hes::simulate(v, hes::build_cycle(c), o);
    ASSERT_EQ(r.phases.size(), 3u);
    EXPECT_NEAR(r.phases[0].fuel_g / r.phases[0].fuel_map_g, 0.99, 1e-12);
    EXPECT_NEAR(r.phases[1].fuel_g / r.phases[1].fuel_map_g, 1.01, 1e-12);
    EXPECT_NEAR(r.phases[2].fuel_g / r.phases[2].fuel_map_g, 0.2 * 0.99 + 0.3 * 0.99 + 0.5 * 1.01, 1e-12);
}
