// docs/robustness.md in C++: loading overrides obey the vehicle file's rules, a given empty path
// is refused, results are written by rename after a checked flush, and no NaN reaches a result.
#include <gtest/gtest.h>

#include <sys/resource.h>
#include <unistd.h>

#include <csignal>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>

#include "hes/error.hpp"
#include "hes/run.hpp"

namespace fs = std::filesystem;

namespace {

std::string refusal(const hes::LoadingOverride& o) {
    try {
        hes::check_loading(o);
    } catch (const hes::InputError& e) {
        return e.what();
    }
    return "";
}

fs::path fresh_dir(const std::string& name) {
    const fs::path dir = fs::temp_directory_path() / ("hes_robust_" + name + "_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir;
}

}  // namespace

TEST(Robustness, LoadingOverridesObeyTheFileRules) {
    const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
    for (double f : {-1.0, -0.0001, 1.0000001, nan, inf, -inf})
        EXPECT_EQ(refusal({f, std::nullopt}).rfind("payload_fraction: must lie in [0, 1], got ", 0), 0u) << f;
    for (double p : {-1.0, 2.5, 1001.0, 1e9, nan, inf})
        EXPECT_EQ(refusal({std::nullopt, p}).rfind("passengers: must be a whole number in [0, 1000], got ", 0), 0u) << p;
    EXPECT_EQ(refusal({0.0, 0.0}), "");
    EXPECT_EQ(refusal({1.0, 1000.0}), "");
    EXPECT_EQ(refusal({}), "");
    // -1 is no longer "not given": it is refused, and the file's values are kept only when absent.
    hes::Vehicle v = hes::load_vehicle_json(hes::default_vehicle_json());
    const double file_fraction = v.payload_fraction;
    EXPECT_THROW(hes::apply_loading(v, {-1.0, std::nullopt}), hes::InputError);
    hes::apply_loading(v, {});
    EXPECT_EQ(v.payload_fraction, file_fraction);
    hes::apply_loading(v, {0.0, 3.0});
    EXPECT_EQ(v.passengers, 3);
    EXPECT_EQ(v.payload_kg, 3 * 65.0);  // 65 kg a passenger, no payload
}

TEST(Robustness, AGivenEmptyPathIsRefused) {
    hes::RunRequest rq;
    rq.vehicle_path = "";
    try {
        hes::run(rq);
        FAIL() << "an empty vehicle path ran";
    } catch (const hes::InputError& e) {
        EXPECT_EQ(std::string(e.what()), "vehicle file: empty path");
    }
    rq.vehicle_path.reset();
    rq.cycle_path = "";
    EXPECT_THROW(hes::run(rq), hes::InputError);
}

TEST(Robustness, AFileSizeLimitLeavesNoFileAndThrowsOutputError) {
    const hes::RunOutput out = hes::run({});
    const fs::path dir = fresh_dir("fsize");
    std::signal(SIGXFSZ, SIG_IGN);
    rlimit old{};
    ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old), 0);
    rlimit small = old;
    small.rlim_cur = 64 * 1024;  // the summary fits, the 1800-row step table does not
    ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
    bool threw = false;
    try {
        hes::write_outputs(dir.string(), out);
    } catch (const hes::OutputError& e) {
        threw = true;
        EXPECT_NE(std::string(e.what()).find("steps.csv"), std::string::npos) << e.what();
    }
    setrlimit(RLIMIT_FSIZE, &old);
    std::signal(SIGXFSZ, SIG_DFL);
    EXPECT_TRUE(threw);
    EXPECT_TRUE(fs::is_empty(dir)) << "a failed write left a file (summary or temporary)";
    fs::remove_all(dir);
}

TEST(Robustness, NoStepsRemovesAnOlderStepTable) {
    const fs::path dir = fresh_dir("nosteps");
    hes::write_outputs(dir.string(), hes::run({}));
    ASSERT_TRUE(fs::exists(dir / "steps.csv"));
    hes::RunRequest rq;
    rq.options.record_steps = false;
    hes::write_outputs(dir.string(), hes::run(rq));
    EXPECT_TRUE(fs::exists(dir / "summary.json"));
    EXPECT_FALSE(fs::exists(dir / "steps.csv"));
    fs::remove_all(dir);
}

TEST(Robustness, AnInputIsNeverOverwritten) {
    const fs::path dir = fresh_dir("same");
    const fs::path cycle = dir / "summary.json";  // a cycle file that happens to carry this name
    { std::ofstream(cycle, std::ios::binary) << hes::default_cycle_csv(); }
    hes::RunRequest rq;
    rq.cycle_path = cycle.string();
    const hes::RunOutput out = hes::run(rq);
    EXPECT_THROW(hes::write_outputs(dir.string(), out), hes::InputError);
    std::ostringstream text;
    text << std::ifstream(cycle, std::ios::binary).rdbuf();
    EXPECT_EQ(text.str(), hes::default_cycle_csv());
    fs::remove_all(dir);
}

TEST(Robustness, ADivergedRunIsAnErrorNotANaN) {
    // A curb mass of 1e308 kg passes the file's rules (positive, finite) but m g sin(a) overflows.
    auto doc = nlohmann::json::parse(hes::default_vehicle_json());
    doc["vehicle"]["curb_mass_kg"] = 1e308;
    try {
        hes::run_loaded(hes::load_vehicle_json(doc.dump()), hes::parse_cycle_csv(hes::default_cycle_csv(), "cycle"), {}, {},
                        {});
        FAIL() << "a run with a 1e308 kg vehicle gave a result";
    } catch (const hes::DivergedError& e) {
        EXPECT_EQ(std::string(e.what()).rfind("steps.", 0), 0u) << e.what();
        EXPECT_NE(std::string(e.what()).find("diverged"), std::string::npos);
    }
}
