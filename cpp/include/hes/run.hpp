// One run from files or embedded defaults to result files: the code path shared by `hes_cli`,
// the Python `hes run` command and `hes.simulate`, so all give the same numbers and files.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "hes/prepared.hpp"
#include "hes/simulator.hpp"

namespace hes {

const char* version();
// The build: a digest of the source files that make the results (cmake/build_id.cmake; the same
// source gives the same id) and the compiler and build type. summary.json records both.
const char* build_id();
const char* build_compiler();
std::string sha256_hex(const std::string& bytes);

// The embedded default vehicle (JSON) and demonstration cycle (CSV), compiled in from
// vehicles/ and cycles/.
const std::string& default_vehicle_json();
const std::string& default_cycle_csv();
const char* default_vehicle_name();
const char* default_cycle_name();

struct InputRecord {
    std::string role;    // "vehicle" or "cycle"
    std::string source;  // file path or "embedded:<name>" or "python:<kind>"
    std::string sha256;
};

struct RunRequest {
    std::optional<std::string> vehicle_path;  // not given: the embedded default; "" is refused ("empty path")
    std::optional<std::string> cycle_path;    // not given: the embedded default; "" is refused
    std::optional<std::string> acceleration_limits_path;  // a .vacc for a distance cycle's driver
    LoadingOverride loading;
    Options options;
    bool strict = false;  // warnings are errors (check_strict)
};

struct RunOutput {
    Vehicle vehicle;
    Result result;
    std::vector<std::string> phase_names;
    std::vector<InputRecord> inputs;
    std::vector<std::string> warnings;  // "field: reason", one per suspicious-but-valid condition (run_warnings)
    Variant variant;  // a prepared vehicle's variant (run_prepared, summaries_many); summary.json records what it changes
};

// Suspicious-but-valid input shown by a finished run (docs/robustness.md, rule 9), each
// "field: reason": the vehicle's own load-time warnings, imposed gears that put the engine
// beyond its full-load curve or that it could not follow, neutral while the trace needs traction,
// a run that never moves or covers less than half the trace, altitude noise that inflates the
// grade energy, fuel-map lookups outside the map. Computed from the cycle and the result after
// the run; the simulation itself is not changed.
std::vector<std::string> run_warnings(const Vehicle& vehicle, const Cycle& cycle, const Result& result);
// What run_warnings takes from the cycle alone (its own distance, its altitude-noise warning):
// worked out once per cycle by a batch, not once per run.
struct CycleFacts {
    double trace_m = 0;            // a distance cycle's length, a time trace's integral of speed
    std::string altitude_warning;  // "" or the altitude-noise warning
};
CycleFacts cycle_facts(const Cycle& cycle);
std::vector<std::string> run_warnings(const Vehicle& vehicle, const Cycle& cycle, const Result& result, const CycleFacts& facts);
// --strict / strict=True: a run with warnings is bad input (InputError naming the first
// warning's field; the reason counts the others).
void check_strict(const RunOutput& out);
// The same for a list of warnings (hes.batch's strict=True): throws the InputError check_strict
// throws for a run with these warnings; returns when there are none.
void check_strict_warnings(const std::vector<std::string>& warnings);

// Reads the files (or embedded defaults) and simulates.
RunOutput run(const RunRequest& request);
// Simulates inputs already loaded; `inputs` records where they came from.
RunOutput run_loaded(Vehicle vehicle, const Cycle& cycle, std::vector<InputRecord> inputs,
                     const LoadingOverride& loading, const Options& options);

// One run of a prepared vehicle (hes/prepared.hpp) with a variant; the output's vehicle is the
// vehicle with the variant applied (what a vehicle file with that change would hold).
RunOutput run_prepared(const PreparedVehicle& prepared, const Cycle& cycle, std::vector<InputRecord> inputs,
                       const Variant& variant, bool record_steps);
// Many runs (simulate_many's pairing of cycles and variants, on `threads` threads): the summary
// document (summary.json text) of each, in input order. cycle_inputs[i] records cycles[i].
std::vector<std::string> summaries_many(const PreparedVehicle& prepared, const std::vector<const Cycle*>& cycles,
                                        const std::vector<InputRecord>& cycle_inputs, const InputRecord& vehicle_input,
                                        const std::vector<Variant>& variants, unsigned threads, bool record_steps);

// Throws DivergedError naming the first quantity that is not finite (a summary field of the
// cycle or a phase, or a step column with its step and time). run, run_loaded, run_prepared and
// summaries_many call it, so no NaN or infinity reaches a result file or a Python Result.
void check_finite(const RunOutput& out);

// The numbers of many runs' summary documents as one table, without JSON text: one row per run
// (simulate_many's pairing, in input order), the columns generated from HES_SUMMARY_DOCUMENT:
// the whole cycle's fields ("co2_g_per_km", "energy_kwh.air_drag", ...), then each phase of the
// cycles in order of first appearance ("urban.co2_g_per_km", ...), then the simulated
// "mass_kg" and "payload_kg". NaN where summary.json has null or the run lacks the phase; every
// other value is the double summary.json holds.
// Appends the flattened names of a summary's numbers, each after `prefix`: the whole cycle's
// (total: with its TotalOnly fields) or a phase's ("co2_g_per_km", "energy_kwh.air_drag", ...).
void summary_column_names(bool total, const std::string& prefix, std::vector<std::string>& names);
struct SummaryTable {
    std::vector<std::string> columns;
    std::vector<double> values;  // rows x columns.size(), row-major
    std::size_t rows = 0;
    // Per run, its warnings (run_warnings, as summary.json's `warnings`); filled with with_warnings.
    std::vector<std::vector<std::string>> warnings;
};
SummaryTable summary_table_many(const PreparedVehicle& prepared, const std::vector<const Cycle*>& cycles,
                                const std::vector<Variant>& variants, unsigned threads, bool record_steps,
                                bool with_warnings = false);

// Result files: summary JSON (text) and the per-step CSV.
std::string summary_json(const RunOutput& out);
std::string steps_csv(const RunOutput& out);
// Writes <dir>/summary.json and, when steps were recorded, <dir>/steps.csv, then the files of
// `after` (e.g. certificate.json); creates dir. Every file is first written to a temporary file
// in dir with a checked write, flush, fsync and close; only when all are written are they renamed,
// steps.csv first, summary.json next, `after` in its order, and the folder is fsync'ed. A failure
// removes the temporaries and throws OutputError, leaving the folder as it was. Without steps an
// older steps.csv is removed. An output that is one of out.inputs is refused (InputError "out").
// HES_NO_FSYNC=1 in the environment skips the fsyncs (to measure their cost only).
struct OutputFile {
    std::string name;  // a file name in dir (not summary.json or steps.csv)
    std::string text;
};
void write_outputs(const std::string& dir, const RunOutput& out, const std::vector<OutputFile>& after = {});

// Human summary printed by both command lines.
std::string summary_text(const RunOutput& out);

}  // namespace hes
