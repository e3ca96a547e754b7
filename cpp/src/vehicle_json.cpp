// Native vehicle file (JSON, format version 1) -> validated Vehicle. This is the one place where
// vehicle input is checked; Python and both command lines come through here.
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>

#include "hes/error.hpp"
#include "hes/units.hpp"
#include "hes/vehicle.hpp"
#include "hes/vehicle_document.hpp"

namespace hes {

using json = nlohmann::json;

namespace {

constexpr int kFormatVersion = 1;

// Physical ranges of the vehicle file's numbers (docs/vehicle-format.md): wide enough for any road
// vehicle, narrow enough that no product of them overflows a double in the simulation.
constexpr double kMaxMassKg = 200000.0;             // 200 t: road trains included
constexpr double kMaxShaftSpeedRpm = 10000.0;       // engine, gearbox and retarder shafts
constexpr double kMaxEngineTorqueNm = 20000.0;      // crankshaft (the largest truck engines: ~3,500 Nm)
constexpr double kMaxDrivelineTorqueNm = 1e6;       // gear and axle input torques (engine torque x ratios)
constexpr double kMaxFuelGPerH = 1e6;               // 1 t/h: a 4 MW engine
constexpr double kMinRatio = 0.1, kMaxRatio = 50.0;  // a gear, the final drive, the retarder's step-up
constexpr double kMinEfficiency = 0.5;              // a gear or axle stage losing more than half is no driveline

std::string shortest(double x) { return number_text(x); }

std::string join(const std::string& path, const std::string& key) { return path.empty() ? key : path + "." + key; }

void check_keys(const json& obj, const std::string& path, std::initializer_list<const char*> allowed) {
    for (auto it = obj.begin(); it != obj.end(); ++it) {
        bool known = false;
        for (const char* a : allowed) known = known || it.key() == a;
        if (!known && it.key().empty())  // "" as the field would name no field at all (a fuzz finding)
            throw InputError(join(path, "\"\""), "unknown field (an empty key)");
        if (!known) throw InputError(join(path, it.key()), "unknown field");
    }
}

const json& object(const json& parent, const std::string& path, const char* key) {
    const std::string p = join(path, key);
    if (!parent.contains(key)) throw InputError(p, "missing");
    const json& j = parent.at(key);
    if (!j.is_object()) throw InputError(p, "must be an object");
    return j;
}

double number(const json& parent, const std::string& path, const char* key) {
    const std::string p = join(path, key);
    if (!parent.contains(key)) throw InputError(p, "missing");
    const json& j = parent.at(key);
    if (!j.is_number()) throw InputError(p, "must be a number");
    const double v = j.get<double>();
    if (!std::isfinite(v)) throw InputError(p, "must be finite");
    return v;
}

double number_or(const json& parent, const std::string& path, const char* key, double fallback) {
    return parent.contains(key) ? number(parent, path, key) : fallback;
}

double positive(const json& parent, const std::string& path, const char* key) {
    const double v = number(parent, path, key);
    if (!(v > 0)) throw InputError(join(path, key), "must be positive, got " + shortest(v));
    return v;
}

void check_range(double v, const std::string& p, double lo, double hi) {
    if (!(v >= lo && v <= hi)) throw InputError(p, "must lie in [" + shortest(lo) + ", " + shortest(hi) + "], got " + shortest(v));
}

// A number within the field's physical range (docs/vehicle-format.md states each range).
double bounded(const json& parent, const std::string& path, const char* key, double lo, double hi) {
    const double v = number(parent, path, key);
    check_range(v, join(path, key), lo, hi);
    return v;
}
double bounded_or(const json& parent, const std::string& path, const char* key, double lo, double hi, double fallback) {
    return parent.contains(key) ? bounded(parent, path, key, lo, hi) : fallback;
}

std::string text(const json& parent, const std::string& path, const char* key) {
    const std::string p = join(path, key);
    if (!parent.contains(key)) throw InputError(p, "missing");
    const json& j = parent.at(key);
    if (!j.is_string()) throw InputError(p, "must be a string");
    return j.get<std::string>();
}

std::vector<double> numbers(const json& parent, const std::string& path, const char* key, double scale = 1.0,
                            double lo = -std::numeric_limits<double>::infinity(),
                            double hi = std::numeric_limits<double>::infinity()) {
    const std::string p = join(path, key);
    if (!parent.contains(key)) throw InputError(p, "missing");
    const json& j = parent.at(key);
    if (!j.is_array()) throw InputError(p, "must be an array of numbers");
    std::vector<double> out;
    out.reserve(j.size());
    for (std::size_t i = 0; i < j.size(); ++i) {
        if (!j[i].is_number()) throw InputError(p, "must be an array of numbers, item " + number_text(i));
        const double v = j[i].get<double>();
        if (!std::isfinite(v)) throw InputError(p, "value is not finite, item " + number_text(i));
        if (!(v >= lo && v <= hi))
            throw InputError(p, "must lie in [" + shortest(lo) + ", " + shortest(hi) + "], got " + shortest(v) + " at item " +
                                    number_text(i));
        out.push_back(v * scale);
    }
    return out;
}

// An optional free-text field (a component's model name): a string when given.
void optional_text(const json& j, const std::string& path, const char* key) {
    if (j.contains(key) && !j.at(key).is_string()) throw InputError(join(path, key), "must be a string");
}

// Maximum of T(w)*w over a piecewise-linear full-load curve, exactly (vertices and the interior
// stationary point of each segment).
void rated_point(const Curve1D& fl, double& speed, double& power) {
    const auto& w = fl.x();
    const auto& t = fl.y();
    speed = w[0];
    power = w[0] * t[0];
    for (std::size_t i = 0; i + 1 < w.size(); ++i) {
        const double s = (t[i + 1] - t[i]) / (w[i + 1] - w[i]);
        double cand[2] = {w[i + 1], std::numeric_limits<double>::quiet_NaN()};
        if (s < 0) cand[1] = (s * w[i] - t[i]) / (2 * s);
        for (double c : cand) {
            if (!(c >= w[i] && c <= w[i + 1])) continue;
            const double p = c * (t[i] + s * (c - w[i]));
            if (p > power) power = p, speed = c;
        }
    }
}

// "coverage": "partial" marks a map imported from a tool that accepts maps not covering the
// engine's range (VECTO); the range checks are then skipped and lookups extrapolate (bilinear) or
// report the point as outside (triangulated).
bool partial_coverage(const json& m, const std::string& path) {
    if (!m.contains("coverage")) return false;
    const json& c = m.at("coverage");
    if (!c.is_string() || (c.get<std::string>() != "full" && c.get<std::string>() != "partial"))
        throw InputError(join(path, "coverage"), "must be \"full\" or \"partial\"");
    return c.get<std::string>() == "partial";
}

GearStage parse_stage(const json& j, const std::string& path, double ratio, double min_input_torque,
                      double max_input_torque) {
    const bool has_eff = j.contains("efficiency");
    const bool has_map = j.contains("loss_map");
    if (has_eff == has_map) throw InputError(path, "give exactly one of efficiency or loss_map");
    if (has_eff) {
        const double eff = bounded(j, path, "efficiency", kMinEfficiency, 1.0);
        return GearStage::with_efficiency(ratio, eff);
    }
    const std::string mp = join(path, "loss_map");
    const json& m = object(j, path, "loss_map");
    check_keys(m, mp, {"input_speed_rpm", "input_torque_nm", "torque_loss_nm", "coverage"});
    const bool partial = partial_coverage(m, mp);
    const auto speed = numbers(m, mp, "input_speed_rpm", kRpmToRadps, 0.0, kMaxShaftSpeedRpm);
    const auto torque = numbers(m, mp, "input_torque_nm", 1.0, -kMaxDrivelineTorqueNm, kMaxDrivelineTorqueNm);
    const auto loss = numbers(m, mp, "torque_loss_nm", 1.0, -kMaxDrivelineTorqueNm, kMaxDrivelineTorqueNm);
    for (std::size_t i = 0; i < loss.size(); ++i)
        if (loss[i] < 0) throw InputError(join(mp, "torque_loss_nm"), "must not be negative, item " + number_text(i));
    for (std::size_t i = 0; i < speed.size(); ++i)
        if (speed[i] < 0) throw InputError(join(mp, "input_speed_rpm"), "must not be negative, item " + number_text(i));
    GearStage stage = GearStage::with_loss_map(ratio, speed, torque, loss, mp);
    const RowMap& map = stage.loss_map();
    for (std::size_t r = 0; r < map.rows(); ++r) {
        const double lo = map.x()[map.row_begin(r)];
        const double hi = map.x()[map.row_begin(r) + map.row_size(r) - 1];
        const std::string row = " at " + number_text(map.row_s(r) / kRpmToRadps) + " rpm";
        if (!partial && (lo > min_input_torque + 1e-6 || hi < max_input_torque - 1e-6))
            throw InputError(join(mp, "input_torque_nm"),
                             "must cover the driveline torque range [" + number_text(min_input_torque) + ", " +
                                 number_text(max_input_torque) + "] Nm" + row + ", covers [" + number_text(lo) +
                                 ", " + number_text(hi) + "]");
    }
    return stage;
}

Engine parse_engine(const json& j, const std::string& path) {
    check_keys(j, path, {"fuel", "displacement_cm3", "idle_speed_rpm", "inertia_kgm2", "full_load_curve", "fuel_map",
                         "whtc_correction", "model_name"});
    optional_text(j, path, "model_name");
    Engine e;
    const std::string fuel = text(j, path, "fuel");
    if (fuel == "diesel") e.fuel = FuelType::Diesel, e.co2_per_fuel = kCo2PerDiesel;
    else if (fuel == "cng") e.fuel = FuelType::Cng, e.co2_per_fuel = kCo2PerCng;
    else throw InputError(join(path, "fuel"), "must be \"diesel\" or \"cng\", got \"" + fuel + "\"");
    const double displacement_cm3 = positive(j, path, "displacement_cm3");  // the sign first, with its own message
    check_range(displacement_cm3, join(path, "displacement_cm3"), 100.0, 50000.0);
    e.displacement_m3 = displacement_cm3 * 1e-6;
    const double idle_rpm = positive(j, path, "idle_speed_rpm");
    check_range(idle_rpm, join(path, "idle_speed_rpm"), 200.0, 2000.0);
    e.idle_speed = idle_rpm * kRpmToRadps;
    // Default inertia: VECTO's declaration rule (1.3 + 0.41 + 0.27 V[l] kg m2), since the
    // displacement table of the paper (Supplementary Table A.5) is not published with it.
    e.inertia_kgm2 = bounded_or(j, path, "inertia_kgm2", 0.0, 100.0, 1.3 + 0.41 + 0.27 * e.displacement_m3 * 1e3);

    const std::string fp = join(path, "full_load_curve");
    const json& fl = object(j, path, "full_load_curve");
    check_keys(fl, fp, {"speed_rpm", "full_load_torque_nm", "drag_torque_nm", "pt1_s"});
    auto fl_speed = numbers(fl, fp, "speed_rpm", kRpmToRadps, 0.0, kMaxShaftSpeedRpm);
    // The sign rules (full load >= 0, drag <= 0) first with their own messages, then the ranges.
    auto fl_torque = numbers(fl, fp, "full_load_torque_nm");
    auto drag = numbers(fl, fp, "drag_torque_nm");
    e.full_load_torque = Curve1D(fl_speed, fl_torque, join(fp, "full_load_torque_nm"));
    e.drag_torque = Curve1D(fl_speed, drag, join(fp, "drag_torque_nm"));
    for (std::size_t i = 0; i < fl_torque.size(); ++i) {
        if (fl_torque[i] < 0) throw InputError(join(fp, "full_load_torque_nm"), "must not be negative, item " + number_text(i));
        if (drag[i] > 0) throw InputError(join(fp, "drag_torque_nm"), "must not be positive, item " + number_text(i));
        if (fl_torque[i] > kMaxEngineTorqueNm)
            throw InputError(join(fp, "full_load_torque_nm"), "must lie in [0, " + shortest(kMaxEngineTorqueNm) + "], got " +
                                                                  shortest(fl_torque[i]) + " at item " + number_text(i));
        if (drag[i] < -kMaxEngineTorqueNm)
            throw InputError(join(fp, "drag_torque_nm"), "must lie in [" + shortest(-kMaxEngineTorqueNm) + ", 0], got " +
                                                             shortest(drag[i]) + " at item " + number_text(i));
        if (fl_speed[i] <= 0) throw InputError(join(fp, "speed_rpm"), "must be positive, item " + number_text(i));
    }
    if (fl_speed.front() > e.idle_speed + 1e-9)
        throw InputError(join(fp, "speed_rpm"), "must start at or below the idle speed");
    if (fl.contains("pt1_s")) {  // VECTO's PT1 column (used by VECTO's shift strategy only)
        const auto pt1 = numbers(fl, fp, "pt1_s");
        if (pt1.size() != fl_speed.size()) throw InputError(join(fp, "pt1_s"), "must have one value per speed_rpm");
        for (std::size_t i = 0; i < pt1.size(); ++i)
            if (!(pt1[i] > 0 && pt1[i] <= 10)) throw InputError(join(fp, "pt1_s"), "must lie in (0, 10] s, item " + std::to_string(i));
        e.pt1_s = Curve1D(fl_speed, pt1, join(fp, "pt1_s"));
    }
    e.max_speed = fl_speed.back();
    rated_point(e.full_load_torque, e.rated_speed, e.max_power_w);
    if (e.rated_speed <= e.idle_speed) throw InputError(fp, "maximum power must lie above the idle speed");

    const std::string mp = join(path, "fuel_map");
    const json& fm = object(j, path, "fuel_map");
    check_keys(fm, mp, {"speed_rpm", "torque_nm", "fuel_g_per_h", "coverage"});
    const bool partial = partial_coverage(fm, mp);
    const auto m_speed = numbers(fm, mp, "speed_rpm", kRpmToRadps, 0.0, kMaxShaftSpeedRpm);
    const auto m_torque = numbers(fm, mp, "torque_nm", 1.0, -kMaxEngineTorqueNm, kMaxEngineTorqueNm);
    const auto m_fuel = numbers(fm, mp, "fuel_g_per_h", 1.0 / 3.6e6, -kMaxFuelGPerH, kMaxFuelGPerH);  // g/h -> kg/s
    for (std::size_t i = 0; i < m_fuel.size(); ++i)
        if (m_fuel[i] < 0) throw InputError(join(mp, "fuel_g_per_h"), "must not be negative, item " + number_text(i));
    e.fuel_map = RowMap(m_speed, m_torque, m_fuel, mp, true);
    const RowMap& map = e.fuel_map;
    if (!partial) {
        if (map.row_s(0) > e.idle_speed + 1e-9 || map.row_s(map.rows() - 1) < e.max_speed - 1e-9)
            throw InputError(join(mp, "speed_rpm"), "must cover the full-load curve's speeds from idle to " +
                                                        number_text(e.max_speed / kRpmToRadps) + " rpm");
        for (std::size_t r = 0; r < map.rows(); ++r) {
            const double w = map.row_s(r);
            const double lo = map.x()[map.row_begin(r)];
            const double hi = map.x()[map.row_begin(r) + map.row_size(r) - 1];
            const double tf = e.full_load_torque(w), td = e.drag_torque(w);
            const std::string at = " at " + number_text(w / kRpmToRadps) + " rpm";
            if (hi < tf - 1e-6 * std::abs(tf) - 1e-6)
                throw InputError(join(mp, "torque_nm"), "must reach the full-load torque " + number_text(tf) + " Nm" + at +
                                                            ", reaches " + number_text(hi));
            if (lo > td + 1e-6 * std::abs(td) + 1e-6)
                throw InputError(join(mp, "torque_nm"), "must reach down to the drag torque " + number_text(td) + " Nm" +
                                                            at + ", starts at " + number_text(lo));
        }
    }

    const std::string wp = join(path, "whtc_correction");
    if (j.contains("whtc_correction")) {
        const json& w = object(j, path, "whtc_correction");
        check_keys(w, wp, {"urban", "rural", "motorway"});
        e.whtc_urban = positive(w, wp, "urban");
        e.whtc_rural = positive(w, wp, "rural");
        e.whtc_motorway = positive(w, wp, "motorway");
        check_range(e.whtc_urban, join(wp, "urban"), 0.5, 2.0);
        check_range(e.whtc_rural, join(wp, "rural"), 0.5, 2.0);
        check_range(e.whtc_motorway, join(wp, "motorway"), 0.5, 2.0);
    }
    return e;
}

// Default thresholds (docs/model.md): normalised speeds n/n_rated placed at 20 % (down) and 55 %
// (up) of the idle-to-rated band, then spread so that an upshift never lands below the next
// gear's downshift threshold (no hunting).
void default_shift_thresholds(Gearbox& g, const Engine& e, std::vector<std::string>* warnings = nullptr) {
    std::vector<bool> given_down;
    for (const GearShiftParameters& s : g.shift) given_down.push_back(s.downshift_threshold >= 0);
    const double idle = e.idle_speed / e.rated_speed;
    const double down = idle + 0.20 * (1 - idle);
    const double up = idle + 0.55 * (1 - idle);
    const std::size_t n = g.gears.size();
    for (std::size_t i = 0; i < n; ++i) {
        if (g.shift[i].downshift_threshold < 0) g.shift[i].downshift_threshold = i == 0 ? 0.0 : down;
        if (g.shift[i].upshift_threshold < 0) {
            double u = up;
            if (i + 1 < n) {
                const double step = g.gears[i].ratio() / g.gears[i + 1].ratio();
                const double needed = (g.shift[i + 1].downshift_threshold < 0 ? down : g.shift[i + 1].downshift_threshold) + 0.05;
                u = std::min(0.95, std::max(up, needed * step));
            }
            g.shift[i].upshift_threshold = u;
        }
    }
    for (std::size_t i = 0; i + 1 < n; ++i) {
        const double landing = g.shift[i].upshift_threshold * g.gears[i + 1].ratio() / g.gears[i].ratio();
        if (g.shift[i + 1].downshift_threshold <= 0.95 * landing) continue;
        if (!given_down[i + 1]) {
            g.shift[i + 1].downshift_threshold = 0.95 * landing;  // a derived threshold is moved; a given one never
        } else if (warnings) {
            char buf[320];
            std::snprintf(buf, sizeof buf,
                          "gearbox.gears[%zu].downshift_threshold: %.4g lies above 95 %% of the speed %.4g at which an upshift "
                          "from gear %zu lands; kept as given, the box may shift back and forth",
                          i + 1, g.shift[i + 1].downshift_threshold, landing, i + 1);
            warnings->push_back(buf);
        }
    }
}

// A gear's given shift polygon: rising torques (at least two), a downshift speed below the upshift
// speed at each, all inside the engine's speed range.
GivenShiftPolygon parse_shift_polygon(const json& j, const std::string& p, const Engine& e) {
    if (!j.is_object()) throw InputError(p, "must be an object");
    check_keys(j, p, {"engine_torque_nm", "downshift_rpm", "upshift_rpm"});
    GivenShiftPolygon g;
    g.torque_nm = numbers(j, p, "engine_torque_nm");
    g.downshift_speed = numbers(j, p, "downshift_rpm", kRpmToRadps);
    g.upshift_speed = numbers(j, p, "upshift_rpm", kRpmToRadps);
    const std::size_t n = g.torque_nm.size();
    if (n < 2) throw InputError(join(p, "engine_torque_nm"), "needs at least 2 points");
    if (g.downshift_speed.size() != n || g.upshift_speed.size() != n)
        throw InputError(p, "engine_torque_nm, downshift_rpm and upshift_rpm differ in length");
    for (std::size_t i = 0; i < n; ++i) {
        if (i > 0 && !(g.torque_nm[i] > g.torque_nm[i - 1]))
            throw InputError(join(p, "engine_torque_nm"), "must rise strictly, item " + std::to_string(i));
        if (!(g.downshift_speed[i] > 0) || !(g.downshift_speed[i] < g.upshift_speed[i]))
            throw InputError(join(p, "downshift_rpm"), "must be positive and below upshift_rpm, item " + std::to_string(i));
        if (g.upshift_speed[i] > 1.5 * e.max_speed)
            throw InputError(join(p, "upshift_rpm"), "lies far above the engine's last full-load speed, item " + std::to_string(i));
    }
    return g;
}

Gearbox parse_gearbox(const json& j, const std::string& path, const Engine& e, std::vector<std::string>& warnings) {
    check_keys(j, path, {"gears", "torque_reserve", "skip_gear_torque_reserve", "shift_delay_s", "start_gear",
                         "start_torque_reserve", "skip_gears", "model_name", "type", "traction_interruption_s",
                         "early_upshift"});
    optional_text(j, path, "model_name");
    Gearbox g;
    const std::string gp = join(path, "gears");
    if (!j.contains("gears")) throw InputError(gp, "missing");
    const json& gears = j.at("gears");
    if (!gears.is_array() || gears.empty()) throw InputError(gp, "must be a non-empty array");
    double tmax = 0, tdrag = 0;
    for (double t : e.full_load_torque.y()) tmax = std::max(tmax, t);
    for (double t : e.drag_torque.y()) tdrag = std::min(tdrag, t);
    for (std::size_t i = 0; i < gears.size(); ++i) {
        const std::string p = gp + "[" + number_text(i) + "]";
        const json& gj = gears[i];
        if (!gj.is_object()) throw InputError(p, "must be an object");
        check_keys(gj, p, {"ratio", "efficiency", "loss_map", "upshift_threshold", "downshift_threshold", "torque_reserve",
                           "skip_gear_torque_reserve", "shift_delay_s", "shift_polygon"});
        const double ratio = bounded(gj, p, "ratio", kMinRatio, kMaxRatio);
        if (i > 0 && !(ratio < g.gears.back().ratio()))
            throw InputError(join(p, "ratio"), "gear ratios must decrease from gear 1 upwards");
        g.gears.push_back(parse_stage(gj, p, ratio, tdrag, tmax));
        GearShiftParameters s;
        s.upshift_threshold = number_or(gj, p, "upshift_threshold", -1);
        s.downshift_threshold = number_or(gj, p, "downshift_threshold", -1);
        s.torque_reserve = number_or(gj, p, "torque_reserve", -1);
        s.skip_gear_torque_reserve = number_or(gj, p, "skip_gear_torque_reserve", -1);
        s.shift_delay_s = number_or(gj, p, "shift_delay_s", -1);
        if (gj.contains("torque_reserve")) check_range(s.torque_reserve, join(p, "torque_reserve"), 0.0, 0.9);
        if (gj.contains("skip_gear_torque_reserve")) check_range(s.skip_gear_torque_reserve, join(p, "skip_gear_torque_reserve"), 0.0, 0.95);
        if (gj.contains("shift_delay_s")) check_range(s.shift_delay_s, join(p, "shift_delay_s"), 0.0, 60.0);
        if (gj.contains("upshift_threshold")) check_range(s.upshift_threshold, join(p, "upshift_threshold"), 0.0, 1.5);
        if (gj.contains("downshift_threshold")) check_range(s.downshift_threshold, join(p, "downshift_threshold"), 0.0, 1.5);
        if (s.upshift_threshold >= 0 && s.downshift_threshold >= 0 && s.downshift_threshold >= s.upshift_threshold)
            throw InputError(join(p, "downshift_threshold"), "must be below upshift_threshold");
        g.shift.push_back(s);
        g.polygons.push_back(gj.contains("shift_polygon") ? parse_shift_polygon(gj.at("shift_polygon"), join(p, "shift_polygon"), e)
                                                          : GivenShiftPolygon{});
    }
    default_shift_thresholds(g, e, &warnings);
    if (j.contains("type")) {
        const std::string type = text(j, path, "type");
        if (type == "amt") g.type = GearboxType::Amt;
        else if (type == "mt") g.type = GearboxType::Mt;
        else throw InputError(join(path, "type"), "must be amt or mt, got \"" + type + "\"");
    }
    g.traction_interruption_s = number_or(j, path, "traction_interruption_s", g.type == GearboxType::Mt ? 2.0 : 1.0);
    check_range(g.traction_interruption_s, join(path, "traction_interruption_s"), 0.0, 5.0);
    g.early_upshift = g.type == GearboxType::Amt;
    if (j.contains("early_upshift")) {
        if (!j.at("early_upshift").is_boolean()) throw InputError(join(path, "early_upshift"), "must be true or false");
        g.early_upshift = j.at("early_upshift").get<bool>();
    }
    g.torque_reserve = number_or(j, path, "torque_reserve", 0.2);
    check_range(g.torque_reserve, join(path, "torque_reserve"), 0.0, 0.9);
    g.skip_gear_torque_reserve = number_or(j, path, "skip_gear_torque_reserve", 0.35);
    check_range(g.skip_gear_torque_reserve, join(path, "skip_gear_torque_reserve"), g.torque_reserve, 0.95);
    g.start_torque_reserve = number_or(j, path, "start_torque_reserve", 0.2);
    check_range(g.start_torque_reserve, join(path, "start_torque_reserve"), 0.0, 0.9);
    g.shift_delay_s = number_or(j, path, "shift_delay_s", 2.0);
    check_range(g.shift_delay_s, join(path, "shift_delay_s"), 0.0, 60.0);
    for (std::size_t i = 0; i < g.shift.size(); ++i) {  // per-gear values default to the box's
        GearShiftParameters& s = g.shift[i];
        if (s.torque_reserve < 0) s.torque_reserve = g.torque_reserve;
        if (s.skip_gear_torque_reserve < 0) s.skip_gear_torque_reserve = g.skip_gear_torque_reserve;
        if (s.shift_delay_s < 0) s.shift_delay_s = g.shift_delay_s;
        if (s.skip_gear_torque_reserve < s.torque_reserve)
            throw InputError(gp + "[" + number_text(i) + "].skip_gear_torque_reserve", "must not be below torque_reserve");
    }
    if (j.contains("start_gear")) {
        const json& sg = j.at("start_gear");
        if (!sg.is_number_integer() || sg.get<long>() < 0 || sg.get<long>() > static_cast<long>(g.gears.size()))
            throw InputError(join(path, "start_gear"), "must be 0 (automatic) or a gear number 1.." + number_text(g.gears.size()));
        g.start_gear = sg.get<int>();
    }
    if (j.contains("skip_gears")) {
        if (!j.at("skip_gears").is_boolean()) throw InputError(join(path, "skip_gears"), "must be true or false");
        g.skip_gears = j.at("skip_gears").get<bool>();
    }
    return g;
}

Retarder parse_retarder(const json& parent, const std::string& path) {
    Retarder r;
    if (!parent.contains("retarder")) return r;
    const std::string p = join(path, "retarder");
    const json& j = object(parent, path, "retarder");
    check_keys(j, p, {"type", "ratio", "loss_curve"});
    const std::string type = text(j, p, "type");
    if (type == "none") {
        if (j.contains("loss_curve")) throw InputError(join(p, "loss_curve"), "given for a retarder of type none");
        return r;
    }
    if (type == "gearbox_output") r.position = RetarderPosition::GearboxOutput;
    else if (type == "gearbox_input") r.position = RetarderPosition::GearboxInput;
    else throw InputError(join(p, "type"), "must be none, gearbox_output or gearbox_input, got \"" + type + "\"");
    r.ratio = bounded_or(j, p, "ratio", kMinRatio, kMaxRatio, 1.0);
    const std::string lp = join(p, "loss_curve");
    const json& lc = object(j, p, "loss_curve");
    check_keys(lc, lp, {"speed_rpm", "loss_torque_nm"});
    auto speed = numbers(lc, lp, "speed_rpm", kRpmToRadps, 0.0, kMaxShaftSpeedRpm);
    auto loss = numbers(lc, lp, "loss_torque_nm", 1.0, -kMaxEngineTorqueNm, kMaxEngineTorqueNm);
    for (std::size_t i = 0; i < loss.size(); ++i)
        if (loss[i] < 0) throw InputError(join(lp, "loss_torque_nm"), "must not be negative, item " + number_text(i));
    r.loss_torque = Curve1D(speed, loss, join(lp, "speed_rpm"));
    return r;
}

}  // namespace

Vehicle load_vehicle_json(const std::string& json_text) {
    if (json_text.size() > kMaxInputBytes)
        throw InputError("vehicle file", "larger than the input limit of " + number_text(kMaxInputBytes >> 20) + " MiB");
    check_utf8_text(json_text, "vehicle file");
    // Duplicated keys are an error (nlohmann would keep the last silently), and so is nesting
    // deeper than any vehicle file needs (a deep array would only cost memory and stack).
    constexpr int kMaxDepth = 32;
    std::vector<std::vector<std::string>> keys;  // the keys seen in each open object
    std::vector<std::string> path;               // the key path to the object being read
    json root;
    try {
        root = json::parse(
            json_text,
            [&](int depth, json::parse_event_t event, json& parsed) {
                if (depth > kMaxDepth)
                    throw InputError("vehicle file", "nested deeper than " + number_text(kMaxDepth) + " levels");
                if (event == json::parse_event_t::object_start) {
                    keys.emplace_back();
                } else if (event == json::parse_event_t::object_end) {
                    if (!keys.empty()) keys.pop_back();
                } else if (event == json::parse_event_t::key && !keys.empty()) {
                    const std::string k = parsed.get<std::string>();
                    for (const std::string& seen : keys.back())
                        if (seen == k) throw InputError("vehicle file", "key \"" + k + "\" appears twice in one object");
                    keys.back().push_back(k);
                }
                return true;
            },
            true, /*ignore_comments=*/false);
    } catch (const json::parse_error& e) {
        std::string what = e.what();
        const auto pos = what.find("parse error");
        throw InputError("vehicle file", "not valid JSON (" + (pos == std::string::npos ? what : what.substr(pos)) + ")");
    } catch (const json::exception& e) {  // a number beyond a double (1e309) and the like
        std::string what = e.what();
        const auto close = what.find("] ");
        throw InputError("vehicle file", "not a valid vehicle file (" + (close == std::string::npos ? what : what.substr(close + 2)) + ")");
    }
    return load_vehicle_document(root);
}

Vehicle load_vehicle_document(const json& root) {
    if (!root.is_object()) throw InputError("vehicle file", "must be a JSON object");
    check_keys(root, "", {"format", "format_version", "name", "description", "vehicle", "engine", "gearbox",
                          "final_drive", "retarder", "auxiliaries", "source"});
    if (text(root, "", "format") != "hes-vehicle") throw InputError("format", "must be \"hes-vehicle\"");
    const double version = number(root, "", "format_version");
    if (version != kFormatVersion)
        throw InputError("format_version", "unsupported version " + shortest(version) + ", this tool reads 1");

    // Free text: strings of bounded length, checked even though the model does not use them.
    for (const auto& [key, limit] : {std::pair<const char*, std::size_t>{"name", 200}, {"description", 10000}}) {
        if (!root.contains(key)) continue;
        if (!root.at(key).is_string()) throw InputError(key, "must be a string");
        const std::string t = root.at(key).get<std::string>();
        if (t.size() > limit) throw InputError(key, "longer than " + number_text(limit) + " bytes (" + number_text(t.size()) + ")");
        for (unsigned char c : t)
            if (c < 0x20 || c == 0x7F) throw InputError(key, "holds a control character (a newline or tab?)");
        // A C1 control (U+0080..U+009F, e.g. NEL), a line or paragraph separator (U+2028/U+2029) or a
        // bidirectional override (U+202A..U+202E, U+2066..U+2069): valid UTF-8 that breaks a line or
        // reorders the text where the name is shown (the summary, a report); printable() escapes them.
        if (printable(t, t.size() + 1) != t)
            throw InputError(key, "holds a line break or a text-direction control (" + printable(t, 80) + ")");
    }
    if (root.contains("source") && !root.at("source").is_string() && !root.at("source").is_object())
        throw InputError("source", "must be a string or an object");
    Vehicle v;
    v.name = root.contains("name") ? root["name"].get<std::string>() : "";
    const json& vj = object(root, "", "vehicle");
    check_keys(vj, "vehicle", {"category", "curb_mass_kg", "max_payload_kg", "payload_fraction", "passengers", "cda_m2",
                               "rolling_resistance_coefficient", "tyre_free_radius_m", "tyre_dynamic_radius_m",
                               "wheels_inertia_kgm2", "crosswind_correction", "axles", "frontal_area_m2",
                               "bus_service"});
    const std::string cat = text(vj, "vehicle", "category");
    if (cat == "rigid_truck") v.category = VehicleCategory::RigidTruck;
    else if (cat == "tractor") v.category = VehicleCategory::Tractor;
    else if (cat == "bus") v.category = VehicleCategory::Bus;
    else throw InputError("vehicle.category", "must be rigid_truck, tractor or bus, got \"" + cat + "\"");
    v.curb_mass_kg = bounded(vj, "vehicle", "curb_mass_kg", 100.0, kMaxMassKg);
    v.max_payload_kg = bounded(vj, "vehicle", "max_payload_kg", 0.0, kMaxMassKg);
    v.payload_fraction = number_or(vj, "vehicle", "payload_fraction", 0.5);
    check_range(v.payload_fraction, "vehicle.payload_fraction", 0.0, 1.0);
    if (vj.contains("passengers")) {
        const json& pj = vj.at("passengers");
        if (!pj.is_number_integer() || pj.get<long>() < 0 || pj.get<long>() > 1000)  // the rule of --passengers
            throw InputError("vehicle.passengers", "must be a whole number in [0, 1000], got " +
                                                       (pj.is_number() ? shortest(pj.get<double>()) : std::string(pj.type_name())));
        v.passengers = pj.get<int>();
    }
    if (vj.contains("bus_service")) {
        const std::string service = text(vj, "vehicle", "bus_service");
        if (v.category != VehicleCategory::Bus) throw InputError("vehicle.bus_service", "only for category bus");
        if (service == "city") v.bus_service = BusService::City;
        else if (service == "inter_city") v.bus_service = BusService::InterCity;
        else if (service == "express") v.bus_service = BusService::Express;
        else if (service == "ordinary") v.bus_service = BusService::Ordinary;
        else throw InputError("vehicle.bus_service", "must be city, inter_city, express or ordinary, got \"" + service + "\"");
    }
    if (vj.contains("frontal_area_m2")) {
        v.frontal_area_m2 = positive(vj, "vehicle", "frontal_area_m2");
        check_range(v.frontal_area_m2, "vehicle.frontal_area_m2", 1.0, 20.0);
    }
    v.cda_m2 = positive(vj, "vehicle", "cda_m2");
    check_range(v.cda_m2, "vehicle.cda_m2", 0.1, 30.0);
    v.rolling_resistance_coefficient = positive(vj, "vehicle", "rolling_resistance_coefficient");
    check_range(v.rolling_resistance_coefficient, "vehicle.rolling_resistance_coefficient", 1e-4, 0.1);
    if (vj.contains("tyre_dynamic_radius_m")) {
        v.wheel_radius_m = bounded(vj, "vehicle", "tyre_dynamic_radius_m", 0.1, 2.0);
        if (vj.contains("tyre_free_radius_m")) bounded(vj, "vehicle", "tyre_free_radius_m", 0.1, 2.1);
    } else if (vj.contains("tyre_free_radius_m")) {
        v.wheel_radius_m = bounded(vj, "vehicle", "tyre_free_radius_m", 0.1, 2.1) * 3.0 / 3.14159265358979323846;  // eq. 5
    } else {
        throw InputError("vehicle.tyre_dynamic_radius_m", "missing (give it or tyre_free_radius_m)");
    }
    check_range(v.wheel_radius_m, "vehicle.tyre_dynamic_radius_m", 0.1, 2.0);
    if (vj.contains("wheels_inertia_kgm2")) {
        v.wheels_inertia_kgm2 = bounded(vj, "vehicle", "wheels_inertia_kgm2", 0.0, 2000.0);
    }

    if (vj.contains("axles")) {
        const json& axles = vj.at("axles");
        if (!axles.is_array() || axles.empty()) throw InputError("vehicle.axles", "must be a non-empty array");
        double share = 0;
        for (std::size_t i = 0; i < axles.size(); ++i) {
            const std::string p = "vehicle.axles[" + number_text(i) + "]";
            if (!axles[i].is_object()) throw InputError(p, "must be an object");
            check_keys(axles[i], p, {"rrc_iso", "fz_iso_n", "tyres", "load_share"});
            Axle a;
            a.rrc_iso = positive(axles[i], p, "rrc_iso");
            check_range(a.rrc_iso, join(p, "rrc_iso"), 1e-4, 0.1);
            a.fz_iso_n = bounded(axles[i], p, "fz_iso_n", 100.0, 1e5);
            a.load_share = bounded(axles[i], p, "load_share", 1e-3, 1.0);
            const double tyres = number(axles[i], p, "tyres");
            if (tyres != 2 && tyres != 4) throw InputError(join(p, "tyres"), "must be 2 (single) or 4 (twin)");
            a.tyres = static_cast<int>(tyres);
            share += a.load_share;
            v.axles.push_back(a);
        }
        if (std::abs(share - 1.0) > 1e-6) throw InputError("vehicle.axles", "load shares must sum to 1, sum to " + number_text(share));
    }
    if (!vj.contains("wheels_inertia_kgm2")) {
        // Not given: from the tyre (docs/vehicle-format.md). Per wheel I = a (D / 1 m)^b with D the
        // tyre diameter, a power law fitted to VECTO's declaration wheel table by
        // tools/fit_wheel_inertia.py (40 tyres, rms residual 17 %); the wheels are counted from
        // the axles when given, else 6 (4x2 with twin rear tyres), 12 for a tractor with its
        // semi-trailer (3 axles of single wide tyres).
        const bool free_given = vj.contains("tyre_free_radius_m");
        const double r_free = free_given ? positive(vj, "vehicle", "tyre_free_radius_m")
                                         : v.wheel_radius_m * 3.14159265358979323846 / 3.0;  // eq. 5 inverted
        const double d = 2 * r_free;
        int wheels = 0;
        for (const Axle& a : v.axles) wheels += a.tyres;
        const bool counted = wheels > 0;
        if (!counted) wheels = v.category == VehicleCategory::Tractor ? 12 : 6;
        const double per_wheel = kWheelInertiaFitA * std::pow(d, kWheelInertiaFitB);
        v.wheels_inertia_kgm2 = wheels * per_wheel;
        std::ostringstream src;
        src.precision(4);
        src << "derived from the tyre: " << wheels << " wheels (" << (counted ? "from the axles" : "default for the category")
            << ") x " << per_wheel << " kg m2, per wheel " << kWheelInertiaFitA << " (D/m)^" << kWheelInertiaFitB << " at D = "
            << d << " m (" << (free_given ? "tyre_free_radius_m" : "tyre_dynamic_radius_m x pi/3")
            << "); fit to VECTO's declaration wheel table, docs/vehicle-format.md";
        v.wheels_inertia_source = src.str();
    }
    v.crosswind_model = "vecto_declaration";
    if (vj.contains("crosswind_correction")) {
        const json& cw = vj.at("crosswind_correction");
        if (cw.is_string()) {
            v.crosswind_model = cw.get<std::string>();
            if (v.crosswind_model != "vecto_declaration" && v.crosswind_model != "none")
                throw InputError("vehicle.crosswind_correction", "must be \"vecto_declaration\", \"none\" or a table");
        } else if (cw.is_object()) {
            check_keys(cw, "vehicle.crosswind_correction", {"speed_kmh", "factor"});
            auto s = numbers(cw, "vehicle.crosswind_correction", "speed_kmh", 1.0 / 3.6, 0.0, 300.0);
            auto f = numbers(cw, "vehicle.crosswind_correction", "factor", 1.0, 0.5, 3.0);
            v.crosswind_factor = Curve1D(s, f, "vehicle.crosswind_correction.speed_kmh");
            v.crosswind_model = "table";
        } else {
            throw InputError("vehicle.crosswind_correction", "must be \"vecto_declaration\", \"none\" or a table");
        }
    }
    if (v.crosswind_model == "vecto_declaration") v.crosswind_factor = vecto_crosswind_factor(v.category, v.cda_m2);
    if (v.crosswind_model == "none") v.crosswind_factor = Curve1D({0.0, 1.0}, {1.0, 1.0}, "crosswind");

    v.engine = parse_engine(object(root, "", "engine"), "engine");
    v.gearbox = parse_gearbox(object(root, "", "gearbox"), "gearbox", v.engine, v.warnings);

    const json& fd = object(root, "", "final_drive");
    check_keys(fd, "final_drive", {"ratio", "efficiency", "loss_map", "model_name"});
    optional_text(fd, "final_drive", "model_name");
    double tmax = 0, tdrag = 0;
    for (double t : v.engine.full_load_torque.y()) tmax = std::max(tmax, t);
    for (double t : v.engine.drag_torque.y()) tdrag = std::min(tdrag, t);
    const double r1 = v.gearbox.gears.front().ratio();
    v.final_drive = parse_stage(fd, "final_drive", bounded(fd, "final_drive", "ratio", kMinRatio, kMaxRatio), tdrag * r1, tmax * r1);
    v.retarder = parse_retarder(root, "");

    if (root.contains("auxiliaries")) {
        const json& aj = object(root, "", "auxiliaries");
        check_keys(aj, "auxiliaries", {"power_w"});
        v.aux_power_w = number(aj, "auxiliaries", "power_w");
        check_range(v.aux_power_w, "auxiliaries.power_w", 0.0, 0.5 * v.engine.max_power_w);
    }
    apply_loading(v, {});
    return v;
}

void check_loading(const LoadingOverride& o) {
    if (o.payload_fraction && !(*o.payload_fraction >= 0 && *o.payload_fraction <= 1))
        throw InputError("payload_fraction", "must lie in [0, 1], got " + shortest(*o.payload_fraction));
    if (o.passengers) {
        const double p = *o.passengers;
        if (!(p >= 0 && p <= 1000 && p == std::floor(p)))
            throw InputError("passengers", "must be a whole number in [0, 1000], got " + shortest(p));
    }
}

void apply_loading(Vehicle& v, const LoadingOverride& o) {
    check_loading(o);
    if (o.payload_fraction) v.payload_fraction = *o.payload_fraction;
    if (o.passengers) v.passengers = static_cast<int>(*o.passengers);
    v.payload_kg = v.max_payload_kg * v.payload_fraction + kPassengerMassKg * v.passengers;
    v.mass_kg = v.curb_mass_kg + v.payload_kg;
}

Vehicle load_vehicle_file(const std::string& path) {
    return load_vehicle_json(read_input_file(path, "vehicle"));
}

const char* to_string(VehicleCategory c) {
    switch (c) {
        case VehicleCategory::RigidTruck: return "rigid_truck";
        case VehicleCategory::Tractor: return "tractor";
        case VehicleCategory::Bus: return "bus";
    }
    return "?";
}
const char* to_string(BusService s) {
    switch (s) {
        case BusService::None: return "";
        case BusService::City: return "city";
        case BusService::InterCity: return "inter_city";
        case BusService::Express: return "express";
        case BusService::Ordinary: return "ordinary";
    }
    return "?";
}
const char* to_string(FuelType f) { return f == FuelType::Diesel ? "diesel" : "cng"; }
const char* to_string(RetarderPosition p) {
    switch (p) {
        case RetarderPosition::None: return "none";
        case RetarderPosition::GearboxOutput: return "gearbox_output";
        case RetarderPosition::GearboxInput: return "gearbox_input";
    }
    return "?";
}

}  // namespace hes
