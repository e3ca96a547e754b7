// hes_bench: median wall time of one simulation from C++ (vehicle prepared once, cycle loaded),
// with the per-step table and summary-only; also simulate(vehicle, ...) including preparation,
// and simulate_many on 1 and 2 threads. Prints one JSON line for benchmarks/run_benchmarks.py.
//
//     hes_bench [repeats] [batch_runs]
//     hes_bench --profile N     # N summary-only runs, nothing else (for callgrind)
//     hes_bench --profile-many N [THREADS]   # the same N runs through simulate_many (results kept)
//     hes_bench --profile-table N [THREADS]  # through summary_table_many with warnings, as hes.batch calls it
//     hes_bench --long N        # one summary-only run of N steps (the demo cycle repeated): time, peak RSS
//     hes_bench --distance VEHICLE.json CYCLE.vdri [MODEL] [REPEATS] [KEY=VALUE...]
//                               # VECTO's driver over a distance cycle (vehicle prepared once): median wall
//                               # time with the step table and summary-only
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>


#include "hes/error.hpp"
#include "hes/prepared.hpp"
#include "hes/run.hpp"

namespace {

using Clock = std::chrono::steady_clock;

template <class F>
double median_s(int repeats, F&& f) {
    std::vector<double> t;
    for (int i = 0; i < repeats + 3; ++i) {
        const auto start = Clock::now();
        f();
        const auto stop = Clock::now();
        if (i >= 3) t.push_back(std::chrono::duration<double>(stop - start).count());
    }
    std::nth_element(t.begin(), t.begin() + t.size() / 2, t.end());
    return t[t.size() / 2];
}

// Peak resident memory of this process image (VmHWM: reset by exec, unlike ru_maxrss, which
// keeps the peak of the process that forked us).
long peak_rss_kb() {
    std::FILE* f = std::fopen("/proc/self/status", "r");
    if (!f) return -1;
    char line[256];
    long kb = -1;
    while (std::fgets(line, sizeof line, f))
        if (std::strncmp(line, "VmHWM:", 6) == 0) kb = std::atol(line + 6);
    std::fclose(f);
    return kb;
}

// The demonstration cycle repeated until it has `steps` steps (each repetition starts from rest).
hes::Cycle repeated(const hes::Cycle& c, std::size_t steps) {
    hes::Cycle r;
    r.phase_names = c.phase_names;
    const std::size_t n = c.steps();
    const double period = c.time_s[n] - c.time_s[0] + (c.time_s[1] - c.time_s[0]);
    r.time_s.reserve(steps + 1), r.speed_mps.reserve(steps + 1), r.grade.reserve(steps + 1), r.phase.reserve(steps + 1);
    for (std::size_t k = 0; k <= steps; ++k) {
        const std::size_t i = k % (n + 1);
        r.time_s.push_back(c.time_s[i] + period * static_cast<double>(k / (n + 1)));
        r.speed_mps.push_back(c.speed_mps[i]);
        r.grade.push_back(c.grade[i]);
        r.phase.push_back(c.phase[i]);
    }
    return r;
}

}  // namespace

int distance_run(int argc, char** argv) {
    const hes::Vehicle v = hes::load_vehicle_json(hes::read_input_file(argv[2], "vehicle"));
    const hes::Cycle c = hes::load_cycle_file(argv[3]);
    hes::Options o;
    std::vector<std::pair<std::string, std::string>> overrides;  // e.g. driver=trace
    for (int i = 6; i < argc; ++i) {
        const std::string kv = argv[i];
        const auto eq = kv.find('=');
        overrides.emplace_back(kv.substr(0, eq), eq == std::string::npos ? "" : kv.substr(eq + 1));
    }
    hes::set_model(o, argc > 4 ? argv[4] : "vecto", overrides);
    const int repeats = std::max(1, argc > 5 ? std::atoi(argv[5]) : 50);
    const auto prepared = hes::prepare(v, o);
    double checksum = 0;
    std::size_t steps = 0;
    double duration = 0;
    const double with_steps = median_s(repeats, [&] {
        const hes::Result r = hes::simulate(*prepared, c, true);
        checksum += r.total.co2_g, steps = static_cast<std::size_t>(r.total.steps), duration = r.total.duration_s;
    });
    const double without_steps = median_s(repeats, [&] { checksum += hes::simulate(*prepared, c, false).total.co2_g; });
    std::printf("{\"cycle\": \"%s\", \"length_m\": %.1f, \"steps\": %zu, \"duration_s\": %.1f, \"repeats\": %d, "
                "\"median_s_with_steps\": %.9g, \"median_s_summary_only\": %.9g, \"checksum\": %.9g}\n",
                argv[3], c.distance ? c.distance->length_m() : 0.0, steps, duration, repeats, with_steps, without_steps, checksum);
    return 0;
}

int bench(int argc, char** argv) {
    if (argc > 3 && std::strcmp(argv[1], "--distance") == 0) return distance_run(argc, argv);
    const hes::Vehicle v = hes::load_vehicle_json(hes::default_vehicle_json());
    const hes::Cycle c = hes::parse_cycle_csv(hes::default_cycle_csv());
    const auto prepared = hes::prepare(v, {});
    double checksum = 0;
    if (argc > 2 && std::strcmp(argv[1], "--profile") == 0) {
        const int n = std::atoi(argv[2]);
        for (int i = 0; i < n; ++i) checksum += hes::simulate(*prepared, c, argc > 3).total.co2_g;
        std::printf("%.6g\n", checksum);
        return 0;
    }
    if (argc > 2 && (std::strcmp(argv[1], "--profile-many") == 0 || std::strcmp(argv[1], "--profile-table") == 0)) {
        const std::vector<const hes::Cycle*> cycles(static_cast<std::size_t>(std::atoi(argv[2])), &c);
        const unsigned threads = argc > 3 ? static_cast<unsigned>(std::atoi(argv[3])) : 1;
        if (std::strcmp(argv[1], "--profile-many") == 0) {
            for (const hes::Result& r : hes::simulate_many(*prepared, cycles, {}, threads, false)) checksum += r.total.co2_g;
        } else {
            const hes::SummaryTable t = hes::summary_table_many(*prepared, cycles, {}, threads, false, true);
            for (std::size_t i = 0; i < t.rows; ++i) checksum += t.values[i * t.columns.size()];
        }
        std::printf("%.6g\n", checksum);
        return 0;
    }
    if (argc > 2 && std::strcmp(argv[1], "--long") == 0) {
        const long rss_start = peak_rss_kb();
        const hes::Cycle longer = repeated(c, static_cast<std::size_t>(std::atol(argv[2])));
        const long rss_cycle = peak_rss_kb();
        const auto start = Clock::now();
        const hes::Result r = hes::simulate(*prepared, longer, false);
        const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
        std::printf("{\"steps\": %zu, \"seconds\": %.6g, \"us_per_step\": %.6g, \"peak_rss_kb_before_cycle\": %ld, "
                    "\"peak_rss_kb_with_cycle\": %ld, \"peak_rss_kb_after_run\": %ld, \"co2_g\": %.9g}\n",
                    longer.steps(), seconds, seconds / static_cast<double>(longer.steps()) * 1e6, rss_start, rss_cycle,
                    peak_rss_kb(), r.total.co2_g);
        return 0;
    }
    const int repeats = argc > 1 ? std::atoi(argv[1]) : 500;
    const int batch = argc > 2 ? std::atoi(argv[2]) : 10000;
    if (repeats < 1 || batch < 0) throw hes::InputError("arguments", "hes_bench [repeats >= 1] [batch_runs >= 0]");
    const double with_steps = median_s(repeats, [&] { checksum += hes::simulate(*prepared, c, true).total.co2_g; });
    const double without_steps = median_s(repeats, [&] { checksum += hes::simulate(*prepared, c, false).total.co2_g; });
    hes::Options o;
    const double unprepared = median_s(repeats, [&] { checksum += hes::simulate(v, c, o).total.co2_g; });
    auto wall = [&](unsigned threads) {
        const std::vector<const hes::Cycle*> cycles(static_cast<std::size_t>(batch), &c);
        return median_s(2, [&] { checksum += hes::simulate_many(*prepared, cycles, {}, threads, false).back().total.co2_g; });
    };
    const double batch1 = batch > 0 ? wall(1) : 0.0, batch2 = batch > 0 ? wall(2) : 0.0;  // 0 runs: no batch figures
    std::printf("{\"steps\": %zu, \"repeats\": %d, \"median_s_with_steps\": %.9g, \"median_s_summary_only\": %.9g, "
                "\"median_s_unprepared_with_steps\": %.9g, \"batch_runs\": %d, \"batch_wall_s_1_thread\": %.9g, "
                "\"batch_wall_s_2_threads\": %.9g, \"checksum\": %.6g}\n",
                c.steps(), repeats, with_steps, without_steps, unprepared, batch, batch1, batch2, checksum);
    return 0;
}

int main(int argc, char** argv) {
    try {
        return bench(argc, argv);
    } catch (const std::exception& e) {  // bad arguments or input files: one line, no abort
        std::fprintf(stderr, "hes_bench: %s\n", e.what());
        return 2;
    }
}
