// Time-based driving cycle: samples of time and target speed, a grade for each step, and an
// optional phase label. Step k runs from sample k to sample k+1 and takes sample k's grade and
// phase (a row's values hold until the next row).
#pragma once

#include <string>
#include <vector>

namespace hes {

struct Cycle {
    std::vector<double> time_s;
    std::vector<double> speed_mps;    // target speed at each sample
    std::vector<double> grade;        // rise over run for the step starting at each sample
    std::vector<int> phase;           // index into phase_names, -1 when the cycle has no phases
    std::vector<std::string> phase_names;
    std::vector<int> gear;            // imposed gear per step (0 = neutral); empty when not given
    bool grade_from_altitude = false;
    std::size_t samples() const { return time_s.size(); }
    std::size_t steps() const { return time_s.empty() ? 0 : time_s.size() - 1; }
};

// Raw columns as a user gives them (units of the file format). Exactly one of grade_percent and
// altitude_m is non-empty, or neither (flat). phase may be empty.
struct CycleColumns {
    std::vector<double> time_s;
    std::vector<double> speed_kmh;
    std::vector<double> grade_percent;
    std::vector<double> altitude_m;
    std::vector<std::string> phase;
    std::vector<double> gear;
};

// Validates and converts; errors name `source` and the column and row.
Cycle build_cycle(const CycleColumns& columns, const std::string& source = "cycle");
// CSV: '#' comments, header time_s,speed_kmh[,grade_percent|altitude_m][,phase][,gear].
Cycle parse_cycle_csv(const std::string& text, const std::string& source = "cycle");
Cycle load_cycle_file(const std::string& path);

}  // namespace hes
