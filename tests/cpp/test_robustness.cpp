// docs/robustness.md in C++: loading overrides obey the vehicle file's rules, a given empty path
// is refused, results are written by rename after a checked flush, and no NaN reaches a result.
#include <gtest/gtest.h>

#include <sys/resource.h>
#include <sys/stat.h>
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

std::string slurp(const fs::path& p) {
    std::ostringstream text;
    text << std::ifstream(p, std::ios::binary).rdbuf();
    return text.str();
}

// All of a result's files are written before any is renamed: a failure writing the last one (here
// a certificate whose temporary cannot be created) leaves the older summary, steps and certificate.
TEST(Robustness, AFailureWritingALaterFileLeavesTheOlderResultWhole) {
    const fs::path dir = fresh_dir("after");
    hes::write_outputs(dir.string(), hes::run({}), {{"certificate.json", "{\"run\": 1}\n"}});
    const std::string summary = slurp(dir / "summary.json"), steps = slurp(dir / "steps.csv");
    ASSERT_EQ(slurp(dir / "certificate.json"), "{\"run\": 1}\n");
    hes::RunRequest rq;
    rq.loading.payload_fraction = 1.0;  // another result: other numbers in both files
    const hes::RunOutput second = hes::run(rq);
    ASSERT_NE(hes::summary_json(second), summary);
    const fs::path blocker = dir / ("certificate.json.tmp." + std::to_string(static_cast<long>(getpid())));
    fs::create_directory(blocker);
    EXPECT_THROW(hes::write_outputs(dir.string(), second, {{"certificate.json", "{\"run\": 2}\n"}}), hes::OutputError);
    fs::remove(blocker);
    EXPECT_EQ(slurp(dir / "summary.json"), summary);
    EXPECT_EQ(slurp(dir / "steps.csv"), steps);
    EXPECT_EQ(slurp(dir / "certificate.json"), "{\"run\": 1}\n");
    std::size_t files = 0;
    for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file();
    EXPECT_EQ(files, 3u) << "a temporary was left behind";
    // An extra file may not stand in for the run's own files.
    EXPECT_THROW(hes::write_outputs(dir.string(), second, {{"summary.json", "x"}}), std::invalid_argument);
    EXPECT_THROW(hes::write_outputs(dir.string(), second, {{"sub/x.json", "x"}}), std::invalid_argument);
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

TEST(Robustness, ADivergedResultIsAnErrorNotANaN) {
    // No valid input diverges any more (rule 6); the check still guards every result: a NaN put
    // into a finished run's step table is found with its step and time.
    hes::RunOutput out = hes::run({});
    out.result.steps(10, 4) = std::numeric_limits<double>::quiet_NaN();
    try {
        hes::check_finite(out);
        FAIL() << "a NaN in the step table passed";
    } catch (const hes::DivergedError& e) {
        EXPECT_EQ(std::string(e.what()).rfind("steps.speed_kmh is nan at step 11 (time_s 11)", 0), 0u) << e.what();
    }
}

TEST(Robustness, EveryNonFiniteCellIsFoundAndNoFiniteOneIsFlagged) {
    // check_finite scans the step table's exponent bits in one pass (run.cpp, all_finite): each
    // kind of NaN and infinity, in the first, a middle and the last cell, is reported at its step and
    // column; the finite extremes (largest, smallest normal, subnormal, negative zero) pass.
    const hes::RunOutput clean = hes::run({});
    const auto rows = clean.result.steps.rows(), cols = clean.result.steps.cols();
    const double bad[] = {std::numeric_limits<double>::quiet_NaN(), -std::numeric_limits<double>::quiet_NaN(),
                          std::numeric_limits<double>::signaling_NaN(), std::numeric_limits<double>::infinity(),
                          -std::numeric_limits<double>::infinity()};
    const double fine[] = {std::numeric_limits<double>::max(), -std::numeric_limits<double>::max(),
                           std::numeric_limits<double>::min(), std::numeric_limits<double>::denorm_min(), -0.0};
    const std::pair<Eigen::Index, Eigen::Index> cells[] = {{0, 1}, {rows / 2, cols / 2}, {rows - 1, cols - 1}};
    for (const auto& [row, col] : cells) {
        for (double x : bad) {
            hes::RunOutput out = clean;
            out.result.steps(row, col) = x;
            try {
                hes::check_finite(out);
                ADD_FAILURE() << "a non-finite value at (" << row << ", " << col << ") passed";
            } catch (const hes::DivergedError& e) {
                const std::string expected = std::string("steps.") + hes::step_column_name(static_cast<int>(col)) + " is " +
                                             (std::isnan(x) ? "nan" : (x > 0 ? "inf" : "-inf")) + " at step " +
                                             std::to_string(row + 1) + " ";
                EXPECT_EQ(std::string(e.what()).rfind(expected, 0), 0u) << e.what();
            }
        }
        for (double x : fine) {
            hes::RunOutput out = clean;
            out.result.steps(row, col) = x;
            EXPECT_NO_THROW(hes::check_finite(out)) << x;
        }
    }
    hes::RunOutput out = clean;
    out.result.total.energy_kwh[0] = std::numeric_limits<double>::infinity();
    try {
        hes::check_finite(out);
        ADD_FAILURE() << "an infinite summary energy passed";
    } catch (const hes::DivergedError& e) {
        EXPECT_EQ(std::string(e.what()).rfind(std::string("summary.energy_kwh.") + hes::energy_term_name(0) + " is inf", 0), 0u)
            << e.what();
    }
}

namespace {
std::string vehicle_refusal(const std::string& text) {
    try {
        hes::load_vehicle_json(text);
    } catch (const hes::InputError& e) {
        return e.what();
    }
    return "";
}
std::string cycle_refusal(const std::string& text) {
    try {
        hes::parse_cycle_csv(text, "cycle");
    } catch (const hes::InputError& e) {
        return e.what();
    }
    return "";
}
}  // namespace

TEST(Robustness, AbsurdNumbersAreRefusedWithTheFieldsRange) {
    auto doc = nlohmann::json::parse(hes::default_vehicle_json());
    auto with = [&](const char* section, const char* key, double value) {
        auto d = doc;
        d[section][key] = value;
        return vehicle_refusal(d.dump());
    };
    EXPECT_EQ(with("vehicle", "curb_mass_kg", 1e308), "vehicle.curb_mass_kg: must lie in [100, 200000], got 1e+308");
    EXPECT_EQ(with("engine", "inertia_kgm2", 1e308), "engine.inertia_kgm2: must lie in [0, 100], got 1e+308");
    EXPECT_EQ(with("final_drive", "ratio", 1e6), "final_drive.ratio: must lie in [0.1, 50], got 1000000");
    auto d = doc;
    d["vehicle"]["crosswind_correction"] = {{"speed_kmh", {0, 100}}, {"factor", {1.0, 1e300}}};
    EXPECT_EQ(vehicle_refusal(d.dump()), "vehicle.crosswind_correction.factor: must lie in [0.5, 3], got 1e+300 at item 1");
    // A number beyond a double is bad input, not an internal error.
    std::string text = doc.dump();
    text.replace(text.find("\"curb_mass_kg\":") + 15, 0, "1e309,\"x\":");
    EXPECT_EQ(vehicle_refusal(text).rfind("vehicle file: not a valid vehicle file (number overflow", 0), 0u) << vehicle_refusal(text);
}

TEST(Robustness, DuplicatedKeysAndWrongTypesAreRefused) {
    const std::string text = hes::default_vehicle_json();
    std::string twice = text;
    twice.replace(twice.find("\"curb_mass_kg\""), 0, "\"curb_mass_kg\": 1, ");
    EXPECT_EQ(vehicle_refusal(twice), "vehicle file: key \"curb_mass_kg\" appears twice in one object");
    auto doc = nlohmann::json::parse(text);
    doc["name"] = 42;
    EXPECT_EQ(vehicle_refusal(doc.dump()), "name: must be a string");
    doc["name"] = "ok";
    doc["description"] = nlohmann::json::array({nlohmann::json::array({1})});
    EXPECT_EQ(vehicle_refusal(doc.dump()), "description: must be a string");
}

TEST(Robustness, CycleNumbersAreDecimalAndInRange) {
    EXPECT_EQ(cycle_refusal("time_s,speed_kmh\n0,0\n1,0x1A\n"), "cycle.speed_kmh: not a decimal number: \"0x1A\", line 3");
    EXPECT_EQ(cycle_refusal("time_s,speed_kmh\n0,0\n1,inf\n"), "cycle.speed_kmh: not a decimal number: \"inf\", line 3");
    EXPECT_EQ(cycle_refusal("time_s,speed_kmh\n0,0\n1,1e309\n"), "cycle.speed_kmh: number out of range: \"1e309\", line 3");
    EXPECT_EQ(cycle_refusal("time_s,speed_kmh\n0,0\n1e300,0\n"), "cycle.time_s: must lie in [0, 10000000] s, got 1e+300, row 2");
    EXPECT_EQ(cycle_refusal("time_s,speed_kmh\n0,0\n1e-7,0\n"), "cycle.time_s: steps must last 1e-06 to 3600 s, got 1e-07 s, row 2");
    const std::string huge(5000000, '7');
    const std::string m = cycle_refusal("time_s,speed_kmh\n0,0\n1," + huge + "\n");
    EXPECT_EQ(m, "cycle.speed_kmh: not a number: a cell of 5000000 characters, line 3");
    EXPECT_EQ(cycle_refusal("time_s,speed_kmh\n0,0\n1,1.5e1\n2,-0\n"), "");  // decimal forms stay accepted
}

TEST(Robustness, MessagesArePrintableOneLineAndShort) {
    EXPECT_EQ(hes::printable("a\nb\xff" "c\xc3\xa9"), "a\\x0Ab\\xFFc\xc3\xa9");
    const std::string cut = hes::printable(std::string(5000, 'x'));
    EXPECT_LE(cut.size(), 330u);
    EXPECT_NE(cut.find("(5000 bytes)"), std::string::npos);
    const hes::InputError e("cycle.phase\n", std::string("bad \x01 label ") + std::string(1000, 'y'));
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
    EXPECT_LE(std::string(e.what()).size(), 460u);
    EXPECT_EQ(e.field(), "cycle.phase\\x0A");
}

TEST(Robustness, LineSeparatorsAndBidiControlsAreEscaped) {
    // U+2028 (a line end for Python's splitlines) and U+202E (right-to-left override): valid UTF-8
    // that breaks or reverses a message; U+00E9 stays as it is.
    EXPECT_EQ(hes::printable("a\xe2\x80\xa8" "b\xe2\x80\xae" "c\xc3\xa9"), "a\\u2028b\\u202Ec\xc3\xa9");
    EXPECT_EQ(hes::printable("\xe2\x81\xa6x\xe2\x80\xa9"), "\\u2066x\\u2029");
    EXPECT_EQ(cycle_refusal("time_s,speed_kmh,phase\n0,0,urban\xe2\x80\xa8x\n1,10,urban\n"),
              "cycle.phase: label is not text (a control character, a line break or text-direction control, or invalid "
              "UTF-8: urban\\u2028x), row 1");
}

TEST(Robustness, ACommandLineNumberIsDecimalOrNanOrInf) {
    EXPECT_EQ(hes::option_number(" 2.5e1 ", "passengers"), 25.0);
    EXPECT_EQ(hes::option_number("+.5", "payload_fraction"), 0.5);
    EXPECT_TRUE(std::isnan(hes::option_number("NaN", "passengers")));
    EXPECT_EQ(hes::option_number("-Infinity", "passengers"), -HUGE_VAL);
    EXPECT_EQ(hes::option_number("1e309", "passengers"), HUGE_VAL);  // the range refuses it by name
    for (const char* bad : {"0x10", "0x1p-1", "1_0", "1,5", "", ".", "1e", "--1", "5x"}) {
        try {
            hes::option_number(bad, "passengers");
            FAIL() << bad << " was taken";
        } catch (const hes::InputError& e) {
            EXPECT_EQ(std::string(e.what()), std::string("passengers: not a decimal number: \"") + bad + "\"");
        }
    }
}

TEST(Robustness, ANamedPipeWithoutWriterIsReadAsEmptyNotWaitedFor) {
    const std::string fifo = (std::filesystem::temp_directory_path() / ("hes-fifo-" + std::to_string(::getpid()))).string();
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    EXPECT_EQ(hes::read_input_file(fifo, "cycle"), "");  // it blocked in open for ever before
    std::filesystem::remove(fifo);
}

TEST(Robustness, TextInputMustBeUtf8) {
    EXPECT_EQ(cycle_refusal(std::string("\xff\xfet\0i\0m\0e\0", 10)), "cycle file: is UTF-16 text; save it as UTF-8");
    EXPECT_EQ(cycle_refusal(std::string("time_s,speed_kmh\n0,0\n\0\0\0", 25)),
              "cycle file: holds a NUL byte at line 3 (a binary file, or UTF-16 without a byte-order mark?); text input must be UTF-8");
    EXPECT_EQ(cycle_refusal("time_s,speed_kmh,phase\n0,0,ur\xe9\n1,0,ur\xe9\n"),
              "cycle file: is not valid UTF-8: byte 0xE9 at line 2 (save the file as UTF-8)");
    EXPECT_EQ(vehicle_refusal("{\"name\": \"\xff\"}"), "vehicle file: is not valid UTF-8: byte 0xFF at line 1 (save the file as UTF-8)");
}

TEST(Robustness, AnInputFileIsReadUpToTheLimit) {
    try {
        hes::read_input_file("/dev/zero", "cycle");
        FAIL() << "/dev/zero was read";
    } catch (const hes::InputError& e) {
        EXPECT_EQ(std::string(e.what()), "cycle file: \"/dev/zero\" is larger than the input limit of 64 MiB");
    }
    EXPECT_THROW(hes::read_input_file("/tmp", "vehicle"), hes::InputError);
}

TEST(Robustness, WarningsComeFromTheRunAndStrictRefusesThem) {
    hes::RunOutput quiet = hes::run({});
    EXPECT_TRUE(quiet.warnings.empty());
    // Gear 1 imposed at 80 km/h: far beyond the full-load curve.
    const hes::Cycle c = hes::parse_cycle_csv("time_s,speed_kmh,gear\n0,80,1\n1,80,1\n2,80,1\n", "cycle");
    const hes::RunOutput out = hes::run_loaded(hes::load_vehicle_json(hes::default_vehicle_json()), c, {}, {}, {});
    ASSERT_FALSE(out.warnings.empty());
    EXPECT_EQ(out.warnings.front().rfind("cycle.gear: the imposed gears turn the engine beyond its full-load curve", 0), 0u)
        << out.warnings.front();
    try {
        hes::check_strict(out);
        FAIL() << "strict accepted a run with warnings";
    } catch (const hes::InputError& e) {
        EXPECT_EQ(e.field(), "cycle.gear");
        EXPECT_NE(e.reason().find("[strict]"), std::string::npos);
    }
    // Idle only: never moves.
    const hes::Cycle idle = hes::parse_cycle_csv("time_s,speed_kmh\n0,0\n600,0\n", "cycle");
    const hes::RunOutput still = hes::run_loaded(hes::load_vehicle_json(hes::default_vehicle_json()), idle, {}, {}, {});
    ASSERT_EQ(still.warnings.size(), 1u);
    EXPECT_EQ(still.warnings[0].rfind("cycle.speed_kmh: the trace never moves", 0), 0u);
    EXPECT_NE(hes::summary_text(still).find("g/h"), std::string::npos);
    EXPECT_EQ(hes::summary_text(still).find("0.00 g/km"), std::string::npos);
}
