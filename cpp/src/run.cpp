#include "hes/run.hpp"

#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "hes/error.hpp"
#include "hes/units.hpp"

namespace hes {

using json = nlohmann::ordered_json;

namespace {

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

// The flattened names of a summary's numbers ("co2_g_per_km", "energy_kwh.air_drag"), each
// after `prefix`; `total`: the whole cycle's (with its TotalOnly fields) or a phase's.
void summary_column_names(bool total, const std::string& prefix, std::vector<std::string>& names) {
    Summary s;
    if (!total) s.phase = "phase";
    visit_summary(s, FuelType::Diesel, 0.0, [&](const char* key, const char* term, const auto&) {
        names.push_back(term ? prefix + key + "." + term : prefix + key);
    });
}

RunOutput run_loaded(Vehicle vehicle, const Cycle& cycle, std::vector<InputRecord> inputs, const LoadingOverride& loading,
                     const Options& options) {
    apply_loading(vehicle, loading);
    RunOutput out;
    out.result = simulate(vehicle, cycle, options);
    out.vehicle = std::move(vehicle);
    out.phase_names = cycle.phase_names;
    out.inputs = std::move(inputs);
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
        if (!variants.empty()) o.vehicle = apply_variant(*prepared.vehicle, variants[variants.size() == 1 ? 0 : i]);
        o.result = std::move(results[i]);
        o.phase_names = cycles[c]->phase_names;
        o.inputs = {vehicle_input, cycle_inputs[c]};
        out[i] = summary_json(o);
    }
    return out;
}

SummaryTable summary_table_many(const PreparedVehicle& prepared, const std::vector<const Cycle*>& cycles,
                                const std::vector<Variant>& variants, unsigned threads, bool record_steps) {
    std::vector<Result> results = simulate_many(prepared, cycles, variants, threads, record_steps);
    SummaryTable table;
    summary_column_names(true, "", table.columns);
    const std::size_t total_columns = table.columns.size();
    std::vector<std::string> phase_columns;  // a phase's names without the prefix
    summary_column_names(false, "", phase_columns);
    // The phases of all the cycles, in order of first appearance; per cycle, each of its phases'
    // first column.
    std::vector<std::string> phases;
    std::vector<std::vector<std::size_t>> offsets(cycles.size());
    for (std::size_t c = 0; c < cycles.size(); ++c) {
        for (const std::string& name : cycles[c]->phase_names) {
            std::size_t p = 0;
            while (p < phases.size() && phases[p] != name) ++p;
            if (p == phases.size()) {
                phases.push_back(name);
                for (const std::string& column : phase_columns) table.columns.push_back(name + "." + column);
            }
            offsets[c].push_back(total_columns + p * phase_columns.size());
        }
    }
    const std::size_t vehicle_columns = table.columns.size();
    table.columns.push_back("mass_kg");
    table.columns.push_back("payload_kg");
    const std::size_t k = table.columns.size();
    table.rows = results.size();
    table.values.assign(table.rows * k, std::numeric_limits<double>::quiet_NaN());
    for (std::size_t i = 0; i < results.size(); ++i) {
        const Result& r = results[i];
        const std::vector<std::size_t>& at = offsets[cycles.size() == 1 ? 0 : i];
        if (r.phases.size() != at.size()) throw std::logic_error("summary table: phases and cycle disagree");
        double* row = table.values.data() + i * k;
        put_summary_numbers(r.total, r.fuel, r.payload_kg, row);
        for (std::size_t p = 0; p < r.phases.size(); ++p) put_summary_numbers(r.phases[p], r.fuel, r.payload_kg, row + at[p]);
        row[vehicle_columns] = r.mass_kg;
        row[vehicle_columns + 1] = r.payload_kg;
    }
    return table;
}

RunOutput run(const RunRequest& rq) {
    std::vector<InputRecord> inputs;
    const std::string vehicle_text = rq.vehicle_path.empty() ? default_vehicle_json() : read_input_file(rq.vehicle_path, "vehicle");
    inputs.push_back({"vehicle", rq.vehicle_path.empty() ? std::string("embedded:") + default_vehicle_name() : rq.vehicle_path,
                      sha256_hex(vehicle_text)});
    const std::string cycle_text = rq.cycle_path.empty() ? default_cycle_csv() : read_input_file(rq.cycle_path, "cycle");
    inputs.push_back({"cycle", rq.cycle_path.empty() ? std::string("embedded:") + default_cycle_name() : rq.cycle_path,
                      sha256_hex(cycle_text)});
    Vehicle vehicle = load_vehicle_json(vehicle_text);
    const Cycle cycle = parse_cycle_csv(cycle_text, "cycle");
    return run_loaded(std::move(vehicle), cycle, std::move(inputs), rq.loading, rq.options);
}

std::string summary_json(const RunOutput& out) {
    const Vehicle& v = out.vehicle;
    const Result& r = out.result;
    json j;
    j["tool"] = {{"name", "hes"}, {"version", version()}};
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
    return j.dump(2) + "\n";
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

void write_outputs(const std::string& dir, const RunOutput& out) {
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) throw InputError("out", "cannot create directory \"" + dir + "\": " + ec.message());
    auto write = [&](const std::string& name, const std::string& text) {
        const std::string path = (std::filesystem::path(dir) / name).string();
        std::ofstream f(path, std::ios::binary);
        if (!f) throw InputError("out", "cannot write \"" + path + "\"");
        f << text;
    };
    write("summary.json", summary_json(out));
    if (out.result.options.record_steps) write("steps.csv", steps_csv(out));
}

std::string summary_text(const RunOutput& out) {
    const Summary& s = out.result.total;
    const double km = s.distance_km;
    char buf[1024];
    std::string text;
    std::snprintf(buf, sizeof buf, "HES %s  vehicle: %s  (%s, %s, %.0f kg incl. %.0f kg payload)\n", version(),
                  out.vehicle.name.c_str(), to_string(out.vehicle.category), to_string(out.vehicle.engine.fuel),
                  out.vehicle.mass_kg, out.vehicle.payload_kg);
    text += buf;
    for (const auto& in : out.inputs) {
        std::snprintf(buf, sizeof buf, "  %-7s %s  sha256 %.16s...\n", in.role.c_str(), in.source.c_str(), in.sha256.c_str());
        text += buf;
    }
    auto line = [&](const Summary& p, const char* label) {
        const double d = p.distance_km;
        std::snprintf(buf, sizeof buf, "  %-9s %8.1f s %8.3f km %6.1f km/h  fuel %7.2f g/km  CO2 %7.2f g/km  reduced-speed %5.1f s\n",
                      label, p.duration_s, d, p.mean_speed_kmh, d > 0 ? p.fuel_g / d : 0.0, d > 0 ? p.co2_g / d : 0.0,
                      p.reduced_speed_time_s);
        text += buf;
    };
    line(s, "cycle");
    for (const auto& p : out.result.phases) line(p, p.phase.c_str());
    if (out.vehicle.engine.fuel == FuelType::Diesel && km > 0) {
        const double km_per_l = diesel_km_per_l(s.fuel_g / km);
        std::snprintf(buf, sizeof buf, "  fuel economy %.3f km/L (%.2f L/100 km)\n", km_per_l, 100.0 / km_per_l);
        text += buf;
    }
    std::snprintf(buf, sizeof buf, "  engine %.3f kWh (positive %.3f), ledger residual %.3g kWh\n", s.engine_kwh,
                  s.engine_positive_kwh, s.ledger_residual_kwh());
    text += buf;
    return text;
}

}  // namespace hes
