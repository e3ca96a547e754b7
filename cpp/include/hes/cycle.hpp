// Time-based driving cycle: samples of time and target speed, a grade for each step, and an
// optional phase label. Step k runs from sample k to sample k+1 and takes sample k's grade and
// phase (a row's values hold until the next row).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "hes/distance_cycle.hpp"

namespace hes {

struct Cycle {
    std::vector<double> time_s;
    std::vector<double> speed_mps;    // target speed at each sample
    std::vector<double> grade;        // rise over run for the step starting at each sample
    std::vector<int> phase;           // index into phase_names, -1 when the cycle has no phases
    std::vector<std::string> phase_names;
    std::vector<int> gear;            // imposed gear per step (0 = neutral); empty when not given
    bool grade_from_altitude = false;
    // A distance-based cycle (.vdri) instead of the samples above (which are then empty); the
    // driver "vecto" drives it, the driver "trace" follows its time trace (time_trace below).
    std::shared_ptr<const DistanceCycle> distance;
    // The driver's acceleration limits on a distance cycle; null: the declaration Truck.vacc.
    std::shared_ptr<const AccelerationLimits> acceleration;
    bool distance_based() const { return distance != nullptr; }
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
// A cycle file by its name: ".vdri" is a VECTO distance-based cycle (errors name the path),
// anything else our CSV (errors name `source`).
Cycle parse_cycle_text(const std::string& text, const std::string& path, const std::string& source = "cycle");
Cycle distance_cycle(DistanceCycle d);

// A distance cycle as a time trace (what the driver "trace" follows): accelerate at the limits'
// acc(v) up to each target, brake at dec(v) so as to reach each lower target (0 at a stop) at its
// distance, halt for each stop's duration; no look-ahead coasting (that depends on the vehicle).
// One sample per step of VECTO's distance stepping; grade from the altitude over each step.
Cycle time_trace(const DistanceCycle& d, const AccelerationLimits& limits);

}  // namespace hes
