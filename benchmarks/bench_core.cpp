// hes_bench: median wall time of one simulation from C++ (vehicle and cycle already loaded), with
// the per-step table and summary-only. Prints one JSON line for benchmarks/run_benchmarks.py.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "hes/run.hpp"

namespace {

double median_s(const hes::Vehicle& v, const hes::Cycle& c, const hes::Options& o, int repeats, double& checksum) {
    std::vector<double> t;
    for (int i = 0; i < repeats + 3; ++i) {
        const auto start = std::chrono::steady_clock::now();
        const hes::Result r = hes::simulate(v, c, o);
        const auto stop = std::chrono::steady_clock::now();
        checksum += r.total.co2_g;  // keeps the work observable
        if (i >= 3) t.push_back(std::chrono::duration<double>(stop - start).count());
    }
    std::nth_element(t.begin(), t.begin() + t.size() / 2, t.end());
    return t[t.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
    const int repeats = argc > 1 ? std::atoi(argv[1]) : 500;
    const hes::Vehicle v = hes::load_vehicle_json(hes::default_vehicle_json());
    const hes::Cycle c = hes::parse_cycle_csv(hes::default_cycle_csv());
    double checksum = 0;
    hes::Options full, summary_only;
    summary_only.record_steps = false;
    const double with_steps = median_s(v, c, full, repeats, checksum);
    const double without_steps = median_s(v, c, summary_only, repeats, checksum);
    std::printf("{\"steps\": %zu, \"repeats\": %d, \"median_s_with_steps\": %.9g, \"median_s_summary_only\": %.9g, "
                "\"checksum\": %.6g}\n",
                c.steps(), repeats, with_steps, without_steps, checksum);
    return 0;
}
