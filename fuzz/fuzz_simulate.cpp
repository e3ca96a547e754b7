// libFuzzer harness: the simulation over arbitrary numeric content of a valid structure. The
// structure is the small test vehicle (tests/data/small_vehicle.json) and a cycle of time, speed,
// grade (or altitude) and optional gear columns; the fuzz input chooses which of the vehicle's
// numbers to replace and by what, and every number of the cycle (up to kMaxSamples samples). The vehicle goes through the
// validator (hes::load_vehicle_document) and the cycle through hes::build_cycle exactly as a file
// would; what passes them is simulated by hes::run_loaded, which checks every result for NaN and
// infinity. Allowed outcomes: a finite result, hes::InputError (the input was refused) or
// hes::DivergedError (docs/robustness.md rule 5: an input rule too loose, reported, never a NaN
// in a result). With HES_FUZZ_STRICT=1 in the environment a DivergedError is a finding too.
// Anything else (another exception, a crash, UB, a leak) is a finding.
//
// Cost: one execution is dominated by the simulation, ~25-60 us per step under the sanitizers
// and coverage instrumentation (a random trace is mostly steps the vehicle cannot follow, each
// a bisection over reduced speeds), so the cycle is bounded to kMaxSamples samples: every step
// runs the same code, and the state a step carries (gear, engine history, neutral time, phase)
// changes within a few steps. An input that changes no vehicle number reuses the vehicle
// validated once at start-up (the same document gives the same vehicle).
//
// Input layout: byte 0 = k, the number of vehicle numbers to change; then k records of 10 bytes
// (2 bytes: which number, in document order; 8 bytes: the new value as a raw IEEE double when the
// index's top bit is set, else as a factor 1 + int8/32 on the old value plus 7 ignored bytes);
// then byte m (cycle mode) and the cycle: mode bit 0 clear = compact samples of 4 bytes (dt
// 0..16 s, speed 0..127.5 km/h, grade +-32 %, gear 0..15 when mode bit 2 is set), set = raw
// doubles (dt, speed, grade, gear); mode bit 1 = the third column is altitude_m instead of grade.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hes/error.hpp"
#include "hes/run.hpp"
#include "hes/vehicle_document.hpp"

#ifndef HES_SOURCE_DIR
#error "HES_SOURCE_DIR must name the source tree (for tests/data/small_vehicle.json)"
#endif

namespace {

constexpr std::size_t kMaxSamples = 64;
nlohmann::json g_vehicle;
hes::Vehicle g_base;  // g_vehicle validated once (hes::load_vehicle_document)
std::vector<std::string> g_paths;  // JSON pointers of the vehicle's numbers, in document order
bool g_strict = false;

void collect(const nlohmann::json& j, const std::string& at) {
    if (j.is_object()) {
        for (auto it = j.begin(); it != j.end(); ++it) collect(it.value(), at + "/" + it.key());
    } else if (j.is_array()) {
        for (std::size_t i = 0; i < j.size(); ++i) collect(j[i], at + "/" + std::to_string(i));
    } else if (j.is_number()) {
        g_paths.push_back(at);
    }
}

double read_double(const std::uint8_t* p) {
    double d;
    std::memcpy(&d, p, sizeof d);
    return d;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
    std::ifstream in(HES_SOURCE_DIR "/tests/data/small_vehicle.json", std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    g_vehicle = nlohmann::json::parse(ss.str());
    collect(g_vehicle, "");
    g_base = hes::load_vehicle_document(g_vehicle);
    const char* strict = std::getenv("HES_FUZZ_STRICT");
    g_strict = strict && std::strcmp(strict, "1") == 0;
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    std::size_t at = 0;
    if (size < 2) return 0;
    nlohmann::json doc;
    const std::size_t k = data[at++] % 8;
    const bool changed = k > 0 && at + 10 <= size;
    if (changed) doc = g_vehicle;
    for (std::size_t r = 0; r < k && at + 10 <= size; ++r, at += 10) {
        const unsigned index = data[at] | (data[at + 1] << 8);
        const nlohmann::json::json_pointer ptr(g_paths[(index & 0x7fff) % g_paths.size()]);
        if (index & 0x8000) {
            doc[ptr] = read_double(data + at + 2);
        } else {
            doc[ptr] = doc[ptr].get<double>() * (1.0 + static_cast<std::int8_t>(data[at + 2]) / 32.0);
        }
    }
    if (at >= size) return 0;
    const unsigned mode = data[at++];
    const bool raw = mode & 1, altitude = mode & 2, gears = mode & 4;
    hes::CycleColumns c;
    double t = 0;
    const std::size_t width = raw ? 32 : 4;
    for (; at + width <= size && c.time_s.size() < kMaxSamples; at += width) {
        double dt, v, g, gear;
        if (raw) {
            dt = read_double(data + at), v = read_double(data + at + 8), g = read_double(data + at + 16);
            gear = read_double(data + at + 24);
        } else {
            dt = data[at] / 16.0, v = data[at + 1] / 2.0, g = static_cast<std::int8_t>(data[at + 2]) / 4.0;
            gear = data[at + 3] % 16;
        }
        c.time_s.push_back(c.time_s.empty() ? dt : t + dt);
        t = c.time_s.back();
        c.speed_kmh.push_back(v);
        (altitude ? c.altitude_m : c.grade_percent).push_back(g);
        if (gears) c.gear.push_back(gear);
    }
    try {
        hes::Vehicle vehicle = changed ? hes::load_vehicle_document(doc) : g_base;
        const hes::Cycle cycle = hes::build_cycle(c, "cycle");
        hes::Options options;
        if (mode & 8) hes::set_model(options, "vecto", {});
        const hes::RunOutput out = hes::run_loaded(std::move(vehicle), cycle, {}, {}, options);
        // The result files' text (run_loaded checked every figure for NaN and infinity).
        const std::string steps = hes::steps_csv(out);
        if (steps.find("nan") != std::string::npos || steps.find("inf") != std::string::npos) std::abort();
        hes::summary_json(out);
    } catch (const hes::InputError& e) {
        // The message names a field and a reason and is one line of valid UTF-8 (hes::printable).
        if (e.field().empty() || e.reason().empty() || hes::printable(e.what(), std::string(e.what()).size() + 1) != e.what()) std::abort();
    } catch (const hes::DivergedError&) {
        if (g_strict) std::abort();
    }
    return 0;
}
