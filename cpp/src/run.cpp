#include "hes/run.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>

#include <fcntl.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "hes/error.hpp"
#include "hes/summary_document.hpp"
#include "hes/units.hpp"

namespace hes {

using json = nlohmann::ordered_json;

namespace {

// Below this distance the text summary shows 0.000 km: it gives grams per hour instead of per km,
// and a run that moves so little has a warning (docs/robustness.md, rule 10).
constexpr double kShownKm = 0.0005;

double nan_if(bool missing, double v) { return missing ? std::numeric_limits<double>::quiet_NaN() : v; }

// Eq. 20 with HC and CO neglected, km/L = SW_carbon / (0.273 CO2 g/km), with the CO2 of the
// (WHTC-corrected) fuel by the carbon balance, so that the economy follows the fuel under every
// CO2 basis option.
double diesel_km_per_l(double fuel_g_per_km) { return kDieselCarbonPerLitre / (0.273 * kCo2PerDiesel * fuel_g_per_km); }

// Calls f(key, term, value) for every field of HES_SUMMARY_DOCUMENT (hes/fields.hpp) that `s`
// has, in the table's order: key is the document key ("a.b" nests b in object a), term the
// ledger term's name for TERMS(prefix) entries (key is then the prefix), otherwise nullptr; value
// keeps its type (int or double). summary.json and the numeric summary table both come from here.
template <class F>
void visit_summary(const Summary& s, FuelType fuel, double payload_kg, F&& f) {
    const bool diesel = fuel == FuelType::Diesel;
    const double km = s.distance_km;
    const double fuel_g_per_km = km > 0 ? s.fuel_g / km : NAN;
    const double co2_g_per_km = km > 0 ? s.co2_g / km : NAN;
    const double payload_t = payload_kg * 1e-3;
    const double km_per_l = diesel ? diesel_km_per_l(fuel_g_per_km) : NAN;
    const double km_per_nm3 = diesel ? NAN : kCngDensityNormal * 1e3 / fuel_g_per_km;
    const bool total = s.phase.empty();
#define HES_DOCUMENT_ENTRY(key, when, value) \
    if (std::strcmp(#when, "Always") == 0 || total) f(key, static_cast<const char*>(nullptr), value);
#define HES_DOCUMENT_TERMS(prefix) \
    for (int t = 0; t < kEnergyTermCount; ++t) f(prefix, energy_term_name(t), s.energy_kwh[t]);
    HES_SUMMARY_DOCUMENT(HES_DOCUMENT_ENTRY, HES_DOCUMENT_TERMS)
#undef HES_DOCUMENT_ENTRY
#undef HES_DOCUMENT_TERMS
}

json summary_object(const Summary& s, const RunOutput& out) {
    json j;
    if (!s.phase.empty()) j["phase"] = s.phase;
    visit_summary(s, out.result.fuel, out.result.payload_kg, [&j](const char* key, const char* term, const auto& value) {
        if (term) {
            j[key][term] = value;
        } else if (const char* dot = std::strchr(key, '.')) {
            j[std::string(key, dot)][dot + 1] = value;
        } else {
            j[key] = value;
        }
    });
    return j;
}

// A summary's numbers in the order of summary_column_names, written to `row`; a value summary.json
// would write as null (not finite) is NaN.
double* put_summary_numbers(const Summary& s, FuelType fuel, double payload_kg, double* row) {
    visit_summary(s, fuel, payload_kg, [&row](const char*, const char*, const auto& value) {
        const double v = static_cast<double>(value);
        *row++ = std::isfinite(v) ? v : std::numeric_limits<double>::quiet_NaN();
    });
    return row;
}

void append_number(std::string& out, double v) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);  // shortest text that reads back exactly
    out.append(buf, r.ptr);
}

}  // namespace

namespace {

// True when every value is finite. A value is NaN or infinite when its exponent bits are all
// ones; adding one unit of the lowest exponent bit to them then carries into the sign bit, so an
// OR of those sums over the table has the sign bit set exactly when some value is not finite.
// Integer and/add/or only: the compiler vectorises it (about one instruction per value), and the
// earliest bad step is searched only when there is one.
bool all_finite_values(const double* x, std::size_t n) {
    constexpr std::uint64_t exponent = 0x7ff0000000000000ULL, lowest_exponent_bit = 1ULL << 52;
    std::uint64_t carried = 0;
    for (std::size_t i = 0; i < n; ++i) {
        std::uint64_t bits;
        std::memcpy(&bits, x + i, sizeof bits);
        carried |= (bits & exponent) + lowest_exponent_bit;
    }
    return (carried >> 63) == 0;
}

bool summary_finite(const Summary& s) {
    bool ok = std::isfinite(s.mean_speed_kmh);
#define HES_FINITE_FIELD(name, type, merge, expr) ok &= static_cast<bool>(std::isfinite(static_cast<double>(s.name)));
    HES_SUMMARY_FIELDS(HES_FINITE_FIELD)
#undef HES_FINITE_FIELD
    for (int t = 0; t < kEnergyTermCount; ++t) ok &= static_cast<bool>(std::isfinite(s.energy_kwh[t]));
    return ok;
}

// Whether check_finite would pass, without building any text: the step table, the summaries and
// the derived vehicle figures all finite.
bool all_finite(const Result& r, double mass_kg, double payload_kg, double wheels_inertia_kgm2) {
    const StepTable& st = r.steps;
    const Eigen::Index cols = std::min<Eigen::Index>(kStepColumnCount, st.cols());
    // The first `cols` columns of the column-major table are one contiguous block.
    if (!all_finite_values(st.data(), static_cast<std::size_t>(st.rows() * cols))) return false;
    bool ok = summary_finite(r.total);
    for (const Summary& p : r.phases) ok &= summary_finite(p);
    for (double x : {mass_kg, payload_kg, r.rolling_resistance_coefficient, r.engine_inertia_kgm2, wheels_inertia_kgm2})
        ok &= static_cast<bool>(std::isfinite(x));
    return ok;
}

}  // namespace

void check_finite(const RunOutput& out) {
    // The message names the first quantity that is not finite; it is built only when there is one.
    if (all_finite(out.result, out.vehicle.mass_kg, out.vehicle.payload_kg, out.vehicle.wheels_inertia_kgm2)) return;
    auto check_summary = [](const Summary& s) {
        // The message is built only for a value that is not finite (no string per field).
        auto bad = [&](const char* name, const char* suffix, double x) {
            if (std::isfinite(x)) return;
            const std::string where = s.phase.empty() ? "summary" : "phases." + s.phase;
            const std::string value = std::isnan(x) ? "nan" : (x > 0 ? "inf" : "-inf");
            throw DivergedError(where + "." + name + suffix + " is " + value +
                                ": the simulation diverged (an input far outside the physical range?); no result written");
        };
#define HES_CHECK_FIELD(name, type, merge, expr) bad(#name, "", static_cast<double>(s.name));
        HES_SUMMARY_FIELDS(HES_CHECK_FIELD)
#undef HES_CHECK_FIELD
        bad("mean_speed_kmh", "", s.mean_speed_kmh);
        for (int t = 0; t < kEnergyTermCount; ++t) bad("energy_kwh.", energy_term_name(t), s.energy_kwh[t]);
    };
    const StepTable& st = out.result.steps;
    for (Eigen::Index i = 0; i < st.rows(); ++i)  // the earliest step that diverged
        for (int c = 0; c < kStepColumnCount && c < st.cols(); ++c)
            if (!std::isfinite(st(i, c))) {
                const double x = st(i, c), t = st(i, 0);
                char buf[96];
                std::snprintf(buf, sizeof buf, " at step %ld (time_s %g)", static_cast<long>(i) + 1, t);
                throw DivergedError(std::string("steps.") + step_column_name(c) + " is " +
                                    (std::isnan(x) ? "nan" : (x > 0 ? "inf" : "-inf")) + buf +
                                    ": the simulation diverged (an input far outside the physical range?); no result written");
            }
    check_summary(out.result.total);
    for (const Summary& p : out.result.phases) check_summary(p);
    // The derived vehicle figures summary.json reports (a curb mass and a payload near 1e308 sum to inf).
    const std::pair<const char*, double> vehicle[] = {{"mass_kg", out.vehicle.mass_kg},
                                                      {"payload_kg", out.vehicle.payload_kg},
                                                      {"rolling_resistance_coefficient", out.result.rolling_resistance_coefficient},
                                                      {"engine_inertia_kgm2", out.result.engine_inertia_kgm2},
                                                      {"wheels_inertia_kgm2", out.vehicle.wheels_inertia_kgm2}};
    for (const auto& [name, x] : vehicle)
        if (!std::isfinite(x))
            throw DivergedError(std::string("vehicle.") + name + " is " + (std::isnan(x) ? "nan" : "inf") +
                                ": the simulation diverged (an input far outside the physical range?); no result written");
}

// The flattened names of a summary's numbers ("co2_g_per_km", "energy_kwh.air_drag"), each
// after `prefix`; `total`: the whole cycle's (with its TotalOnly fields) or a phase's.
void summary_column_names(bool total, const std::string& prefix, std::vector<std::string>& names) {
    Summary s;
    if (!total) s.phase = "phase";
    visit_summary(s, FuelType::Diesel, 0.0, [&](const char* key, const char* term, const auto&) {
        names.push_back(term ? prefix + key + "." + term : prefix + key);
    });
}

CycleFacts cycle_facts(const Cycle& c) {
    CycleFacts f;
    // The cycle's own distance (a distance cycle's length, a time trace's integral).
    if (c.distance_based()) f.trace_m = c.distance->length_m();
    else
        for (std::size_t k = 0; k + 1 < c.samples(); ++k)
            f.trace_m += 0.5 * (c.speed_mps[k] + c.speed_mps[k + 1]) * (c.time_s[k + 1] - c.time_s[k]);
    // Altitude noise: the climb step by step against the climb over stretches of 100 m or more.
    if (c.grade_from_altitude) {
        double climb_steps = 0, climb_stretches = 0, stretch_m = 0, stretch_rise = 0;
        for (std::size_t k = 0; k + 1 < c.samples(); ++k) {
            const double ds = 0.5 * (c.speed_mps[k] + c.speed_mps[k + 1]) * (c.time_s[k + 1] - c.time_s[k]);
            const double rise = c.grade[k] * ds;
            climb_steps += std::max(rise, 0.0);
            stretch_m += ds, stretch_rise += rise;
            if (stretch_m >= 100.0 || k + 2 == c.samples()) {
                climb_stretches += std::max(stretch_rise, 0.0);
                stretch_m = stretch_rise = 0;
            }
        }
        if (climb_steps > 1.5 * climb_stretches + 10.0) {
            char buf[512];
            std::snprintf(buf, sizeof buf,
                          "cycle.altitude_m: the altitude climbs %.0f m step by step but %.0f m over 100 m stretches: "
                          "measurement noise inflates the grade energy (smooth it: hes certify --real-road, "
                          "hes.cycles.real_road_cycle)",
                          climb_steps, climb_stretches);
            f.altitude_warning = buf;
        }
    }
    return f;
}

std::vector<std::string> run_warnings(const Vehicle& v, const Cycle& c, const Result& r) {
    return run_warnings(v, c, r, cycle_facts(c));
}

std::vector<std::string> run_warnings(const Vehicle& v, const Cycle& c, const Result& r, const CycleFacts& facts) {
    std::vector<std::string> w = v.warnings;
    char buf[512];
    const Summary& s = r.total;
    // Imposed gears: the engine speed the gear and the trace's speed ask, beyond the full-load curve.
    if (!c.gear.empty()) {
        std::size_t above = 0, worst_row = 0;
        double worst_rpm = 0, worst_kmh = 0;
        int worst_gear = 0;
        const double fd = v.final_drive.ratio();
        for (std::size_t k = 0; k + 1 < c.samples(); ++k) {
            const int g = c.gear[k];
            if (g <= 0 || g > static_cast<int>(v.gearbox.gears.size())) continue;
            const double speed = std::max(c.speed_mps[k], c.speed_mps[k + 1]);
            const double n = speed / v.wheel_radius_m * fd * v.gearbox.gears[g - 1].ratio();
            if (n > v.engine.max_speed * (1 + 1e-9)) {
                ++above;
                if (n > worst_rpm * kRpmToRadps) worst_rpm = n * kRadpsToRpm, worst_kmh = speed * 3.6, worst_gear = g, worst_row = k + 1;
            }
        }
        if (above) {
            std::snprintf(buf, sizeof buf,
                          "cycle.gear: the imposed gears turn the engine beyond its full-load curve (%.0f rpm) in %zu steps, "
                          "worst gear %d at %.1f km/h: %.0f rpm, row %zu",
                          v.engine.max_speed * kRadpsToRpm, above, worst_gear, worst_kmh, worst_rpm, worst_row);
            w.push_back(buf);
        }
        // Imposed gears too high for the speed: the gear turns the engine below idle where the first
        // gear would not, so the clutch slips (or opens) and the engine idles, its power lost as
        // clutch heat instead of moving the vehicle. A launch from standstill does this by design
        // (trucks start in 2nd or higher); held at speed or accelerating again it is a wrong gear
        // column (issue 9).
        std::size_t slipping = 0, slip_row = 0;
        double slip_s = 0, slip_rpm = 0, slip_kmh = 0;
        int slip_gear = 0;
        bool launching = false;  // accelerating without a break since standstill
        const double idle = v.engine.idle_speed;
        const double first_ratio = v.gearbox.gears.empty() ? 0 : v.gearbox.gears[0].ratio();
        for (std::size_t k = 0; k + 1 < c.samples(); ++k) {
            const double v0 = c.speed_mps[k], v1 = c.speed_mps[k + 1];
            if (v0 <= 0) launching = true;
            if (v1 <= v0) launching = false;
            const int g = c.gear[k];
            // Slowing down the clutch opens anyway (coasting, braking to a stop): no traction is lost.
            if (launching || v1 < v0 || g <= 1 || g > static_cast<int>(v.gearbox.gears.size())) continue;
            const double wheel = std::max(v0, v1) / v.wheel_radius_m * fd;  // rad/s at the final drive's input
            const double n = wheel * v.gearbox.gears[g - 1].ratio();
            if (wheel <= 0 || n >= idle || wheel * first_ratio < idle) continue;
            ++slipping;
            slip_s += c.time_s[k + 1] - c.time_s[k];
            if (slip_row == 0 || n < slip_rpm * kRpmToRadps)
                slip_rpm = n * kRadpsToRpm, slip_kmh = std::max(v0, v1) * 3.6, slip_gear = g, slip_row = k + 1;
        }
        if (slipping) {
            std::snprintf(buf, sizeof buf,
                          "cycle.gear: the imposed gears turn the engine below idle (%.0f rpm) where the first gear would "
                          "not, outside a launch, in %zu steps (%.4g s on a slipping or open clutch), worst gear %d at "
                          "%.1f km/h: %.0f rpm, row %zu",
                          idle * kRadpsToRpm, slipping, slip_s, slip_gear, slip_kmh, slip_rpm, slip_row);
            w.push_back(buf);
        }
        if (s.full_load_exceeded_steps > 0) {
            std::snprintf(buf, sizeof buf,
                          "cycle.gear: in %d steps the engine cannot deliver what the imposed gear and the trace ask (kept as "
                          "imposed: the fuel there is extrapolated beyond full load)",
                          s.full_load_exceeded_steps);
            w.push_back(buf);
        }
        const double unpaid = -s.energy_kwh[kTractionShortfall];  // the ledger books traction from nowhere as negative
        if (unpaid > 1e-3) {
            std::snprintf(buf, sizeof buf,
                          "cycle.gear: neutral while the trace needs traction: %.3g kWh the engine never delivered "
                          "(energy_kwh.traction_shortfall), so the fuel and CO2 are too low",
                          unpaid);
            w.push_back(buf);
        }
    }
    // Motion: the cycle's own distance against the simulated one.
    const double trace_m = facts.trace_m;
    const double hours = s.duration_s / 3600.0;
    if (trace_m <= 0) {
        std::snprintf(buf, sizeof buf,
                      "cycle.speed_kmh: the trace never moves: no per-km figures; %.4g g CO2 in %.4g s (%.4g g/h)", s.co2_g,
                      s.duration_s, hours > 0 ? s.co2_g / hours : 0.0);
        w.push_back(buf);
    } else if (s.distance_km < kShownKm) {  // moves, but less than the text summary shows (0.000 km)
        std::snprintf(buf, sizeof buf,
                      "cycle.speed_kmh: the vehicle moves only %.3g m: per-km figures mean nothing; %.4g g CO2 in %.4g s "
                      "(%.4g g/h)",
                      s.distance_km * 1e3, s.co2_g, s.duration_s, hours > 0 ? s.co2_g / hours : 0.0);
        w.push_back(buf);
    } else if (s.distance_km * 1e3 < 0.5 * trace_m) {
        std::snprintf(buf, sizeof buf,
                      "cycle.speed_kmh: the vehicle covered %.4g km of the trace's %.4g km (it could not follow for %.4g s: "
                      "too steep, too heavy or too weak?); per-km figures describe another trip",
                      s.distance_km, trace_m * 1e-3, s.reduced_speed_time_s);
        w.push_back(buf);
    }
    if (!facts.altitude_warning.empty()) w.push_back(facts.altitude_warning);
    if (s.fuel_map_outside_steps > 0) {
        std::snprintf(buf, sizeof buf, "engine.fuel_map: %d steps outside the fuel map (the bilinear value was used)",
                      s.fuel_map_outside_steps);
        w.push_back(buf);
    }
    return w;
}

void check_strict(const RunOutput& out) { check_strict_warnings(out.warnings); }

void check_strict_warnings(const std::vector<std::string>& warnings) {
    if (warnings.empty()) return;
    const std::string& first = warnings.front();
    const auto colon = first.find(": ");
    std::string more;
    if (warnings.size() > 1)
        more = " (and " + std::to_string(warnings.size() - 1) + " more warning" + (warnings.size() > 2 ? "s)" : ")");
    if (colon == std::string::npos) throw InputError("warnings", first + more + " [strict]");
    throw InputError(first.substr(0, colon), first.substr(colon + 2) + more + " [strict]");
}

RunOutput run_loaded(Vehicle vehicle, const Cycle& cycle, std::vector<InputRecord> inputs, const LoadingOverride& loading,
                     const Options& options) {
    apply_loading(vehicle, loading);
    RunOutput out;
    out.result = simulate(vehicle, cycle, options);
    out.vehicle = std::move(vehicle);
    out.phase_names = cycle.phase_names;
    out.inputs = std::move(inputs);
    check_finite(out);
    out.warnings = run_warnings(out.vehicle, cycle, out.result);
    return out;
}

RunOutput run_prepared(const PreparedVehicle& prepared, const Cycle& cycle, std::vector<InputRecord> inputs,
                       const Variant& variant, bool record_steps) {
    RunOutput out;
    const bool changed = variant.payload_fraction >= 0 || variant.passengers >= 0 || variant.cda_m2 > 0 ||
                         variant.rolling_resistance_coefficient > 0 || variant.final_drive_ratio > 0;
    if (changed) {
        out.vehicle = apply_variant(*prepared.vehicle, variant);
        out.result = simulate(*prepare(prepared, variant), cycle, record_steps);
    } else {
        out.vehicle = *prepared.vehicle;
        out.result = simulate(prepared, cycle, record_steps);
    }
    out.phase_names = cycle.phase_names;
    out.inputs = std::move(inputs);
    out.variant = variant;
    check_finite(out);
    out.warnings = run_warnings(out.vehicle, cycle, out.result);
    return out;
}

std::vector<std::string> summaries_many(const PreparedVehicle& prepared, const std::vector<const Cycle*>& cycles,
                                        const std::vector<InputRecord>& cycle_inputs, const InputRecord& vehicle_input,
                                        const std::vector<Variant>& variants, unsigned threads, bool record_steps) {
    std::vector<Result> results = simulate_many(prepared, cycles, variants, threads, record_steps);
    std::vector<std::string> out(results.size());
    RunOutput o;
    o.vehicle = *prepared.vehicle;
    for (std::size_t i = 0; i < results.size(); ++i) {
        const std::size_t c = cycles.size() == 1 ? 0 : i;
        if (!variants.empty()) {
            o.variant = variants[variants.size() == 1 ? 0 : i];
            o.vehicle = apply_variant(*prepared.vehicle, o.variant);
        }
        o.result = std::move(results[i]);
        o.phase_names = cycles[c]->phase_names;
        o.inputs = {vehicle_input, cycle_inputs[c]};
        check_finite(o);
        o.warnings = run_warnings(o.vehicle, *cycles[c], o.result);
        out[i] = summary_json(o);
    }
    return out;
}

SummaryTable summary_table_many(const PreparedVehicle& prepared, const std::vector<const Cycle*>& cycles,
                                const std::vector<Variant>& variants, unsigned threads, bool record_steps,
                                bool with_warnings) {
    const std::size_t runs = run_count(cycles, variants);
    SummaryTable table;
    summary_column_names(true, "", table.columns);
    const std::size_t total_columns = table.columns.size();
    std::vector<std::string> phase_columns;  // a phase's names without the prefix
    summary_column_names(false, "", phase_columns);
    // The phases of all the cycles, in order of first appearance; per distinct cycle, each of its
    // phases' first column and the facts its warnings need (a batch often passes one cycle object
    // many times: worked out once for it).
    std::vector<std::string> phases;
    std::vector<std::size_t> cycle_of(cycles.size());  // index into the distinct cycles
    std::vector<const Cycle*> distinct;
    std::vector<std::vector<std::size_t>> offsets;
    std::vector<CycleFacts> facts;
    for (std::size_t c = 0; c < cycles.size(); ++c) {
        if (c > 0 && cycles[c] == cycles[c - 1]) {
            cycle_of[c] = cycle_of[c - 1];
            continue;
        }
        const auto seen = std::find(distinct.begin(), distinct.end(), cycles[c]);
        if (seen != distinct.end() && distinct.size() <= 64) {  // a short search only; beyond, a repeat is recomputed
            cycle_of[c] = static_cast<std::size_t>(seen - distinct.begin());
            continue;
        }
        cycle_of[c] = distinct.size();
        distinct.push_back(cycles[c]);
        std::vector<std::size_t> at;
        for (const std::string& name : cycles[c]->phase_names) {
            std::size_t p = 0;
            while (p < phases.size() && phases[p] != name) ++p;
            if (p == phases.size()) {
                phases.push_back(name);
                for (const std::string& column : phase_columns) table.columns.push_back(name + "." + column);
            }
            at.push_back(total_columns + p * phase_columns.size());
        }
        offsets.push_back(std::move(at));
        if (with_warnings) facts.push_back(cycle_facts(*cycles[c]));
    }
    const std::size_t vehicle_columns = table.columns.size();
    table.columns.push_back("mass_kg");
    table.columns.push_back("payload_kg");
    const std::size_t k = table.columns.size();
    table.rows = runs;
    table.values.assign(table.rows * k, std::numeric_limits<double>::quiet_NaN());
    if (with_warnings) table.warnings.resize(runs);
    // Each run, on the pool's thread: simulated, checked (check_finite, as summaries_many does: the
    // table must not turn a divergence into NaN), its warnings, its row written in place. Nothing
    // is kept per run beyond its row and warnings.
    const Vehicle& vehicle = *prepared.vehicle;
    for_each_run(prepared, cycles, variants, threads, [&](std::size_t i, const PreparedVehicle& pv, const Cycle& cycle) {
        const Result r = simulate(pv, cycle, record_steps);
        if (!all_finite(r, r.mass_kg, r.payload_kg, vehicle.wheels_inertia_kgm2)) {
            RunOutput checked;  // the message check_finite gives
            checked.vehicle.mass_kg = r.mass_kg;
            checked.vehicle.payload_kg = r.payload_kg;
            checked.vehicle.wheels_inertia_kgm2 = vehicle.wheels_inertia_kgm2;
            checked.result = r;
            check_finite(checked);
        }
        const std::size_t c = cycle_of[cycles.size() == 1 ? 0 : i];
        if (with_warnings) {  // as summaries_many gives summary.json's: the vehicle with the run's variant
            // run_warnings reads the vehicle's load-time warnings, wheel radius, final drive, gearbox
            // and engine; of a variant's fields only the final drive ratio changes any of them, so
            // only then is the varied vehicle built (a copy per run cost ~5 % of a batch run).
            const Variant* x = variants.empty() ? nullptr : &variants[variants.size() == 1 ? 0 : i];
            table.warnings[i] = x && x->final_drive_ratio > 0 ? run_warnings(apply_variant(vehicle, *x), cycle, r, facts[c])
                                                              : run_warnings(vehicle, cycle, r, facts[c]);
        }
        const std::vector<std::size_t>& at = offsets[c];
        if (r.phases.size() != at.size()) throw std::logic_error("summary table: phases and cycle disagree");
        double* row = table.values.data() + i * k;
        put_summary_numbers(r.total, r.fuel, r.payload_kg, row);
        for (std::size_t p = 0; p < r.phases.size(); ++p) put_summary_numbers(r.phases[p], r.fuel, r.payload_kg, row + at[p]);
        row[vehicle_columns] = r.mass_kg;
        row[vehicle_columns + 1] = r.payload_kg;
    });
    return table;
}

RunOutput run(const RunRequest& rq) {
    std::vector<InputRecord> inputs;
    // A given path is a path: "" is refused, never taken for "the embedded default".
    if (rq.vehicle_path && rq.vehicle_path->empty()) throw InputError("vehicle file", "empty path");
    if (rq.cycle_path && rq.cycle_path->empty()) throw InputError("cycle file", "empty path");
    const std::string vehicle_text = !rq.vehicle_path ? default_vehicle_json() : read_input_file(*rq.vehicle_path, "vehicle");
    inputs.push_back({"vehicle", !rq.vehicle_path ? std::string("embedded:") + default_vehicle_name() : *rq.vehicle_path,
                      sha256_hex(vehicle_text)});
    const std::string cycle_text = !rq.cycle_path ? default_cycle_csv() : read_input_file(*rq.cycle_path, "cycle");
    inputs.push_back({"cycle", !rq.cycle_path ? std::string("embedded:") + default_cycle_name() : *rq.cycle_path,
                      sha256_hex(cycle_text)});
    Vehicle vehicle = load_vehicle_json(vehicle_text);
    Cycle cycle = rq.cycle_path ? parse_cycle_text(cycle_text, *rq.cycle_path, "cycle") : parse_cycle_csv(cycle_text, "cycle");
    if (rq.acceleration_limits_path) {
        if (rq.acceleration_limits_path->empty()) throw InputError("acceleration limits file", "empty path");
        if (!cycle.distance_based()) throw InputError("acceleration_limits", "apply to distance-based cycles (.vdri) only");
        const std::string text = read_input_file(*rq.acceleration_limits_path, "acceleration limits");
        cycle.acceleration = std::make_shared<const AccelerationLimits>(parse_vacc_csv(text, *rq.acceleration_limits_path));
        inputs.push_back({"acceleration_limits", *rq.acceleration_limits_path, sha256_hex(text)});
    }
    RunOutput out = run_loaded(std::move(vehicle), cycle, std::move(inputs), rq.loading, rq.options);
    if (rq.strict) check_strict(out);
    return out;
}

json summary_document(const RunOutput& out) {
    const Vehicle& v = out.vehicle;
    const Result& r = out.result;
    json j;
    j["tool"] = {{"name", "hes"}, {"version", version()}, {"build_id", build_id()}, {"compiler", build_compiler()}};
    json inputs = json::array();
    for (const auto& in : out.inputs) inputs.push_back({{"role", in.role}, {"source", in.source}, {"sha256", in.sha256}});
    j["inputs"] = inputs;
    j["options"] = {{"payload_fraction", v.payload_fraction},
                    {"passengers", v.passengers},
                    {"record_steps", r.options.record_steps},
                    {"whtc_weights_without_phase",
                     {{"urban", r.options.whtc_weight_urban}, {"rural", r.options.whtc_weight_rural},
                      {"motorway", r.options.whtc_weight_motorway}}}};
    json model = json::object();
    for (const auto& [key, value] : describe(r.options.model)) model[key] = value;
    j["options"]["model"] = model;
    // A prepared vehicle's variant changes the vehicle beyond its file: recorded so that the run can
    // be repeated (hes verify). Only what it changes; payload and passengers are above.
    json variant = json::object();
    if (out.variant.cda_m2 > 0) variant["cda_m2"] = out.variant.cda_m2;
    if (out.variant.rolling_resistance_coefficient > 0)
        variant["rolling_resistance_coefficient"] = out.variant.rolling_resistance_coefficient;
    if (out.variant.final_drive_ratio > 0) variant["final_drive_ratio"] = out.variant.final_drive_ratio;
    if (!variant.empty()) j["options"]["variant"] = variant;
    j["vehicle"] = {{"name", v.name},
                    {"category", to_string(v.category)},
                    {"fuel", to_string(v.engine.fuel)},
                    {"curb_mass_kg", v.curb_mass_kg},
                    {"payload_kg", v.payload_kg},
                    {"mass_kg", v.mass_kg},
                    {"wheel_radius_m", v.wheel_radius_m},
                    {"crosswind_correction", v.crosswind_model},
                    {"rolling_resistance_coefficient", r.rolling_resistance_coefficient},
                    {"engine_inertia_kgm2", r.engine_inertia_kgm2},
                    {"rated_speed_rpm", v.engine.rated_speed * kRadpsToRpm},
                    {"max_power_kw", v.engine.max_power_w * 1e-3},
                    {"gears", v.gearbox.gears.size()},
                    {"retarder", to_string(v.retarder.position)}};
    if (v.bus_service != BusService::None) j["vehicle"]["bus_service"] = to_string(v.bus_service);
    if (!v.wheels_inertia_source.empty()) {  // only when derived, so files that give it are unchanged
        j["vehicle"]["wheels_inertia_kgm2"] = v.wheels_inertia_kgm2;
        j["vehicle"]["wheels_inertia_source"] = v.wheels_inertia_source;
    }
    if (v.frontal_area_m2 > 0) j["vehicle"]["frontal_area_m2"] = v.frontal_area_m2;
    j["summary"] = summary_object(r.total, out);
    json phases = json::object();
    for (const auto& p : r.phases) phases[p.phase] = summary_object(p, out);
    j["phases"] = phases;
    j["warnings"] = out.warnings;
    return j;
}

std::string summary_json(const RunOutput& out) {
    // A recorded path that is not UTF-8 (a file name's bytes) is written with U+FFFD, not refused.
    return summary_document(out).dump(2, ' ', false, json::error_handler_t::replace) + "\n";
}

std::string steps_csv(const RunOutput& out) {
    const StepTable& s = out.result.steps;
    std::string csv;
    csv.reserve(static_cast<std::size_t>(s.rows()) * 300 + 1024);
    for (int c = 0; c < kStepColumnCount; ++c) {
        if (c) csv += ',';
        csv += step_column_name(c);
    }
    csv += '\n';
    for (Eigen::Index i = 0; i < s.rows(); ++i) {
        for (int c = 0; c < kStepColumnCount; ++c) {
            if (c) csv += ',';
            const double x = s(i, c);
            const ColumnKind kind = step_column_kind(c);
            if (kind == ColumnKind::Phase) {
                const int p = static_cast<int>(x);
                if (p >= 0 && p < static_cast<int>(out.phase_names.size())) csv += out.phase_names[p];
            } else if (kind == ColumnKind::Integer) {
                csv += std::to_string(static_cast<int>(x));
            } else {
                append_number(csv, x);
            }
        }
        csv += '\n';
    }
    return csv;
}

namespace {

std::string errno_text(int e) { return e ? std::strerror(e) : "write failed"; }

// HES_NO_FSYNC=1 in the environment skips the fsync calls (only to measure what they cost,
// docs/robustness.md rule 3); read once.
bool fsync_outputs() {
    static const bool on = [] {
        const char* off = std::getenv("HES_NO_FSYNC");
        return !(off && std::strcmp(off, "1") == 0);
    }();
    return on;
}

// Writes text to path (a temporary for `shown`) with every step checked: write, flush, fsync (the
// data on the disk before the rename makes it visible) and close; on failure removes the file
// and throws OutputError naming `shown`.
void write_checked(const std::filesystem::path& path, const std::string& text, const std::filesystem::path& shown) {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) throw OutputError("cannot write \"" + shown.string() + "\" (" + errno_text(errno) + ")");
    int err = 0;
    errno = 0;
    if (std::fwrite(text.data(), 1, text.size(), f) != text.size()) err = errno ? errno : EIO;
    if (std::fflush(f) != 0 && !err) err = errno ? errno : EIO;
    if (!err && fsync_outputs() && ::fsync(::fileno(f)) != 0) err = errno ? errno : EIO;
    if (std::fclose(f) != 0 && !err) err = errno ? errno : EIO;
    if (err) {
        std::error_code ignored;
        std::filesystem::remove(path, ignored);
        throw OutputError("cannot write \"" + shown.string() + "\" (" + errno_text(err) + ")");
    }
}

// The renames themselves on the disk: the folder's entry list fsync'ed (best effort: a folder
// that cannot be opened for reading is left to the file system).
void sync_directory(const std::filesystem::path& dir) {
    if (!fsync_outputs()) return;
    const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
    if (fd < 0) return;
    ::fsync(fd);
    ::close(fd);
}

}  // namespace

void write_outputs(const std::string& dir, const RunOutput& out, const std::vector<OutputFile>& after) {
    namespace fs = std::filesystem;
    check_finite(out);  // again: a Python caller may have edited the step table in place
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) throw InputError("out", "cannot create directory \"" + dir + "\": " + ec.message());
    const fs::path summary = fs::path(dir) / "summary.json", steps = fs::path(dir) / "steps.csv";
    std::vector<fs::path> targets{summary, steps};
    for (const OutputFile& extra : after) {
        if (extra.name.empty() || extra.name.find('/') != std::string::npos || extra.name == "summary.json" ||
            extra.name == "steps.csv")
            throw std::invalid_argument("write_outputs: an extra file must be a plain new file name, got \"" + extra.name + "\"");
        targets.push_back(fs::path(dir) / extra.name);
    }
    // No output file is ever an input of the same run (steps.csv too when it would be removed).
    for (const InputRecord& in : out.inputs)
        for (const fs::path& target : targets)
            if (fs::equivalent(in.source, target, ec))
                throw InputError("out", "no output file is ever an input of the same run: \"" + target.string() +
                                            "\" is the " + in.role + " file");
    const std::string suffix = ".tmp." + std::to_string(static_cast<long>(::getpid()));
    auto temporary = [&](const fs::path& target) { return fs::path(target.string() + suffix); };
    const bool with_steps = out.result.options.record_steps;
    // A folder in the place of an output (a folder named summary.json) would make its rename fail
    // after the files renamed before it had replaced the older ones: refused before anything is
    // written (the folder as it was).
    for (const fs::path& target : targets) {
        if ((target == steps && !with_steps) || !fs::is_directory(fs::symlink_status(target, ec))) continue;
        throw OutputError("cannot write \"" + target.string() + "\" (Is a directory)");
    }
    // Every file to a temporary first; only when all are written are they renamed, so a failure
    // (a full disk, a file-size limit) leaves the folder as it was.
    std::vector<fs::path> written;  // temporaries, in rename order: steps, summary, then `after`
    auto remove_written = [&] {
        std::error_code ignored;
        for (const fs::path& t : written) fs::remove(t, ignored);
    };
    try {
        if (with_steps) {
            written.push_back(temporary(steps));
            write_checked(written.back(), steps_csv(out), steps);
        }
        written.push_back(temporary(summary));
        write_checked(written.back(), summary_json(out), summary);
        for (std::size_t i = 0; i < after.size(); ++i) {
            written.push_back(temporary(targets[2 + i]));
            write_checked(written.back(), after[i].text, targets[2 + i]);
        }
    } catch (...) {
        remove_written();
        throw;
    }
    // Steps first, the summary after them, the extra files last: a summary.json beside a stale
    // steps.csv never appears, nor a certificate beside an older summary.
    auto rename = [&](const fs::path& from, const fs::path& to) {
        fs::rename(from, to, ec);
        if (ec) {
            const std::string why = ec.message();
            remove_written();
            throw OutputError("cannot write \"" + to.string() + "\" (" + why + ")");
        }
    };
    std::size_t next = 0;
    if (with_steps) {
        rename(written[next++], steps);
    } else if (fs::remove(steps, ec), ec) {  // an older run's table must not sit beside this summary
        const std::string why = ec.message();
        remove_written();
        throw OutputError("cannot remove the older \"" + steps.string() + "\" (" + why + ")");
    }
    rename(written[next++], summary);
    for (std::size_t i = 0; i < after.size(); ++i) rename(written[next++], targets[2 + i]);
    sync_directory(fs::path(dir));
}

std::string summary_text(const RunOutput& out) {
    const Summary& s = out.result.total;
    const double km = s.distance_km;
    char buf[1024];
    std::string text;
    std::snprintf(buf, sizeof buf, "HES %s  vehicle: %s  (%s, %s, %.0f kg incl. %.0f kg payload)\n", version(),
                  printable(out.vehicle.name, 200).c_str(), to_string(out.vehicle.category), to_string(out.vehicle.engine.fuel),
                  out.vehicle.mass_kg, out.vehicle.payload_kg);
    text += buf;
    for (const auto& in : out.inputs) {
        std::snprintf(buf, sizeof buf, "  %-7s %s  sha256 %.16s...\n", in.role.c_str(), printable(in.source, 400).c_str(), in.sha256.c_str());
        text += buf;
    }
    auto line = [&](const Summary& p, const char* label) {
        const double d = p.distance_km;
        if (d >= kShownKm) {
            std::snprintf(buf, sizeof buf,
                          "  %-9s %8.1f s %8.3f km %6.1f km/h  fuel %7.2f g/km  CO2 %7.2f g/km  reduced-speed %5.1f s\n", label,
                          p.duration_s, d, p.mean_speed_kmh, p.fuel_g / d, p.co2_g / d, p.reduced_speed_time_s);
        } else {  // no distance to show: per-km figures do not exist or mean nothing; the grams per hour do
            const double h = p.duration_s / 3600.0;
            char moved[32] = "does not move";
            if (d > 0) std::snprintf(moved, sizeof moved, "moves %.2g m", d * 1e3);
            std::snprintf(buf, sizeof buf, "  %-9s %8.1f s %8.3f km (%s)  fuel %7.2f g/h  CO2 %7.2f g/h  (%.2f g CO2)\n",
                          label, p.duration_s, d, moved, h > 0 ? p.fuel_g / h : 0.0, h > 0 ? p.co2_g / h : 0.0, p.co2_g);
        }
        text += buf;
    };
    line(s, "cycle");
    for (const auto& p : out.result.phases) line(p, p.phase.c_str());
    if (out.vehicle.engine.fuel == FuelType::Diesel && km >= kShownKm) {
        const double km_per_l = diesel_km_per_l(s.fuel_g / km);
        std::snprintf(buf, sizeof buf, "  fuel economy %.3f km/L (%.2f L/100 km)\n", km_per_l, 100.0 / km_per_l);
        text += buf;
    }
    std::snprintf(buf, sizeof buf, "  engine %.3f kWh (positive %.3f), ledger residual %.3g kWh\n", s.engine_kwh,
                  s.engine_positive_kwh, s.ledger_residual_kwh());
    text += buf;
    if (!out.warnings.empty()) {
        std::snprintf(buf, sizeof buf, "  %zu warning%s (on standard error and in summary.json)\n", out.warnings.size(),
                      out.warnings.size() == 1 ? "" : "s");
        text += buf;
    }
    return text;
}

}  // namespace hes
