// Distance-based cycles (.vdri) and acceleration limits (.vacc): parsing, validation and VECTO's
// preprocessing (vecto-model-notes 1.10, 1.11).
#include "hes/distance_cycle.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include "hes/error.hpp"

namespace hes {

namespace {

constexpr double kMaxSpeedKmh = 200.0;
constexpr double kMaxGradePercent = 40.0;
constexpr double kMaxLimitSpeedKmh = 150.0;  // acceleration limits must hold (extrapolated) up to here
constexpr double kMinAccelerationMps2 = 0.01;  // a .vacc acceleration below it never gets a truck going

std::string trim(const std::string& s) {
    const auto b = s.find_first_not_of(" \t\r");
    if (b == std::string::npos) return "";
    return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

std::string lower(std::string s) {
    for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

// VECTO's header key: everything in [...] and the characters < > removed, then trimmed.
std::string header_key(const std::string& cell) {
    std::string out;
    int depth = 0;
    for (char c : cell) {
        if (c == '[') ++depth;
        else if (c == ']') depth = std::max(0, depth - 1);
        else if (depth == 0 && c != '<' && c != '>') out += c;
    }
    return trim(out);
}

// A header key in a message: the shared rule (hes/error.hpp), cut at 40 bytes.
std::string shown_key(const std::string& s) { return hes::printable(s, 40); }

// A CSV text as header keys and numeric rows; '#' comments, blank lines skipped.
struct Table {
    std::vector<std::string> keys;
    std::vector<std::vector<double>> columns;
    std::vector<std::size_t> lines;
};

Table read_table(const std::string& text, const std::string& source) {
    std::istringstream in(text);
    std::string line;
    Table t;
    std::size_t line_no = 0;
    while (std::getline(in, line)) {
        ++line_no;
        if (line_no == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line = line.substr(3);
        const auto hash = line.find('#');
        if (hash != std::string::npos) line = line.substr(0, hash);
        if (trim(line).empty()) continue;
        std::vector<std::string> cells;
        std::string cell;
        std::istringstream ss(line);
        while (std::getline(ss, cell, ',')) cells.push_back(trim(cell));
        if (!line.empty() && line.back() == ',') cells.push_back("");
        const std::string at = ", line " + std::to_string(line_no);
        if (t.keys.empty()) {
            for (const auto& c : cells) t.keys.push_back(header_key(c));
            t.columns.resize(t.keys.size());
            continue;
        }
        if (cells.size() != t.keys.size())
            throw InputError(source, "row has " + std::to_string(cells.size()) + " fields, header has " +
                                         std::to_string(t.keys.size()) + at);
        for (std::size_t k = 0; k < cells.size(); ++k) {
            const std::string& s = cells[k];
            char* end = nullptr;
            errno = 0;
            const double v = std::strtod(s.c_str(), &end);
            if (s.empty() || end != s.c_str() + s.size() || errno == ERANGE || !std::isfinite(v))
                throw InputError(source + "." + shown_key(t.keys[k]), "not a number: \"" + printable(s) + "\"" + at);
            t.columns[k].push_back(v);
        }
        t.lines.push_back(line_no);
    }
    if (t.keys.empty()) throw InputError(source, "no header line");
    return t;
}

}  // namespace

// ------------------------------------------------------------------------ acceleration limits

double AccelerationLimits::at(const std::vector<double>& y, double v) const {
    const std::vector<double>& x = speed_mps;
    std::size_t i = 1;
    while (i + 1 < x.size() && v > x[i]) ++i;
    const double f = (v - x[i - 1]) / (x[i] - x[i - 1]);
    return y[i - 1] + f * (y[i] - y[i - 1]);
}

// Integral of v / |y(v)| dv from v_lo to v_hi, segment by segment (y linear and of one sign on
// each, extrapolated beyond the ends).
double AccelerationLimits::distance(const std::vector<double>& y, double v_lo, double v_hi) const {
    if (!(v_hi > v_lo)) return 0.0;
    const std::vector<double>& x = speed_mps;
    const std::size_t n = x.size();
    double s = 0, a = v_lo;
    while (a < v_hi) {
        std::size_t i = 1;  // the segment [x[i-1], x[i]] whose line holds at a
        while (i + 1 < n && a >= x[i]) ++i;
        const double b = (i + 1 < n) ? std::min(v_hi, x[i]) : v_hi;
        const double k = (std::abs(y[i]) - std::abs(y[i - 1])) / (x[i] - x[i - 1]);
        const double d = std::abs(y[i - 1]) - k * x[i - 1];  // |y|(v) = k v + d on this segment
        if (std::abs(k) < 1e-12) {
            s += (b * b - a * a) / (2 * d);
        } else {
            s += (b - a) / k - d / (k * k) * std::log((k * b + d) / (k * a + d));
        }
        a = b;
    }
    return s;
}

double AccelerationLimits::braking_distance(double v_from, double v_to) const {
    return distance(dec_mps2, std::max(0.0, v_to), v_from);
}

double AccelerationLimits::acceleration_distance(double v_from, double v_to) const {
    return distance(acc_mps2, std::max(0.0, v_from), v_to);
}

AccelerationLimits build_acceleration_limits(const std::vector<double>& speed_kmh, const std::vector<double>& acc,
                                             const std::vector<double>& dec, const std::string& source) {
    const std::size_t n = speed_kmh.size();
    if (n < 2) throw InputError(source + ".v", "needs at least 2 points, has " + std::to_string(n));
    if (acc.size() != n) throw InputError(source + ".acc", "length differs from v");
    if (dec.size() != n) throw InputError(source + ".dec", "length differs from v");
    AccelerationLimits a;
    a.source = source;
    for (std::size_t i = 0; i < n; ++i) {
        const std::string row = ", point " + std::to_string(i + 1);
        if (!std::isfinite(speed_kmh[i]) || speed_kmh[i] < 0 || speed_kmh[i] > kMaxSpeedKmh)
            throw InputError(source + ".v", "must be finite and within [0, 200] km/h" + row);
        if (i > 0 && !(speed_kmh[i] > speed_kmh[i - 1])) throw InputError(source + ".v", "must increase strictly" + row);
        // Not merely > 0: an acceleration of 1e-300 m/s2 drove a 3 km cycle in 7.7e151 s
        // (CO2 2.8e151 g/km) without a warning.
        if (!(std::isfinite(acc[i]) && acc[i] >= kMinAccelerationMps2 && acc[i] <= 10))
            throw InputError(source + ".acc", "must be an acceleration in [0.01, 10] m/s2" + row);
        if (!(std::isfinite(dec[i]) && dec[i] < 0 && dec[i] >= -10))
            throw InputError(source + ".dec", "must be a negative deceleration down to -10 m/s2" + row);
        a.speed_mps.push_back(speed_kmh[i] / 3.6);
        a.acc_mps2.push_back(acc[i]);
        a.dec_mps2.push_back(dec[i]);
    }
    // Extrapolated beyond the ends, a limit must keep its sign from 0 up to 150 km/h.
    for (double v : {0.0, kMaxLimitSpeedKmh / 3.6}) {
        if (!(a.acc(v) >= kMinAccelerationMps2))
            throw InputError(source + ".acc", "extrapolates to an acceleration below 0.01 m/s2 within 0-150 km/h");
        if (!(a.dec(v) < 0)) throw InputError(source + ".dec", "extrapolates to a non-negative deceleration within 0-150 km/h");
    }
    return a;
}

const AccelerationLimits& declaration_truck_acceleration() {
    static const AccelerationLimits a = build_acceleration_limits({0, 25, 50, 60, 120}, {1.0, 1.0, 0.642857143, 0.5, 0.5},
                                                                  {-1.0, -1.0, -1.0, -0.5, -0.5}, "declaration:Truck.vacc");
    return a;
}

AccelerationLimits parse_vacc_csv(const std::string& text, const std::string& source) {
    const Table t = read_table(text, source);
    int cv = -1, ca = -1, cd = -1;
    for (std::size_t k = 0; k < t.keys.size(); ++k) {
        const std::string key = lower(t.keys[k]);
        int* slot = key == "v" ? &cv : key == "acc" ? &ca : key == "dec" ? &cd : nullptr;
        if (!slot) throw InputError(source + "." + shown_key(t.keys[k]), "unknown acceleration-limit column (v, acc, dec)");
        if (*slot >= 0) throw InputError(source + "." + shown_key(t.keys[k]), "column appears twice");
        *slot = static_cast<int>(k);
    }
    if (cv < 0) throw InputError(source + ".v", "column missing");
    if (ca < 0) throw InputError(source + ".acc", "column missing");
    if (cd < 0) throw InputError(source + ".dec", "column missing");
    return build_acceleration_limits(t.columns[cv], t.columns[ca], t.columns[cd], source);
}

// ------------------------------------------------------------------------------ distance cycle

double DistanceCycle::altitude_at(double s, std::size_t& hint) const {
    const std::size_t n = distance_m.size();
    if (n == 1 || s <= distance_m[0]) return altitude_m[0];
    if (s >= distance_m[n - 1]) return altitude_m[n - 1];
    std::size_t i = std::min(hint, n - 2);
    while (i > 0 && s < distance_m[i]) --i;
    while (i + 2 < n && s >= distance_m[i + 1]) ++i;
    hint = i;
    const double ds = distance_m[i + 1] - distance_m[i];
    if (ds <= 0) return altitude_m[i + 1];
    return altitude_m[i] + (s - distance_m[i]) / ds * (altitude_m[i + 1] - altitude_m[i]);
}

DistanceCycle build_distance_cycle(const DistanceCycleColumns& c, const std::string& source) {
    const std::size_t n = c.distance_m.size();
    auto err = [&](const std::string& column, const std::string& reason) { return InputError(source + "." + column, reason); };
    if (n < 2) throw err("s", "needs at least 2 rows, has " + std::to_string(n));
    if (c.speed_kmh.size() != n) throw err("v", "length differs from s");
    if (!c.grade_percent.empty() && !c.altitude_m.empty()) throw err("alt", "give grad or alt, not both");
    if (!c.grade_percent.empty() && c.grade_percent.size() != n) throw err("grad", "length differs from s");
    if (!c.altitude_m.empty() && c.altitude_m.size() != n) throw err("alt", "length differs from s");
    if (!c.stop_s.empty() && c.stop_s.size() != n) throw err("stop", "length differs from s");
    if (!c.padd_kw.empty() && c.padd_kw.size() != n) throw err("Padd", "length differs from s");
    for (std::size_t i = 0; i < n; ++i) {
        const std::string row = ", row " + std::to_string(i + 1);
        if (!std::isfinite(c.distance_m[i]) || c.distance_m[i] < 0) throw err("s", "must be finite and >= 0" + row);
        if (i > 0 && !(c.distance_m[i] > c.distance_m[i - 1])) throw err("s", "must increase strictly" + row);
        const double v = c.speed_kmh[i];
        if (!std::isfinite(v) || v < 0 || v > kMaxSpeedKmh) throw err("v", "must be finite and within [0, 200] km/h" + row);
        const double stop = c.stop_s.empty() ? 0.0 : c.stop_s[i];
        if (!std::isfinite(stop) || stop < 0 || stop > 86400) throw err("stop", "must be finite and within [0, 86400] s" + row);
        if (stop > 0 && v != 0) throw err("stop", "a stop needs v = 0 on its row" + row);
        if (v == 0 && stop == 0 && i + 1 < n) throw err("v", "0 without a stop time: the vehicle would never drive on" + row);
        if (!c.grade_percent.empty() && (!std::isfinite(c.grade_percent[i]) || std::abs(c.grade_percent[i]) > kMaxGradePercent))
            throw err("grad", "must be finite and within +-40 %" + row);
        if (!c.altitude_m.empty() && !std::isfinite(c.altitude_m[i])) throw err("alt", "not finite" + row);
        if (!c.padd_kw.empty() && !std::isfinite(c.padd_kw[i])) throw err("Padd", "not a finite number" + row);
        if (!c.padd_kw.empty() && c.padd_kw[i] != 0)
            throw err("Padd", "extra auxiliary power per row is not modelled yet (only 0 is accepted)" + row);
    }

    // Altitude at each row: given, or integrated from the left row's gradient (h_0 = 0).
    std::vector<double> h(n, 0.0);
    for (std::size_t i = 1; i < n; ++i) {
        if (!c.altitude_m.empty()) h[i] = c.altitude_m[i] - c.altitude_m[0];
        else if (!c.grade_percent.empty()) h[i] = h[i - 1] + (c.distance_m[i] - c.distance_m[i - 1]) * c.grade_percent[i - 1] / 100;
    }
    if (!c.altitude_m.empty())
        for (std::size_t i = 0; i + 1 < n; ++i) {
            const double g = (h[i + 1] - h[i]) / (c.distance_m[i + 1] - c.distance_m[i]);
            if (std::abs(g) * 100 > kMaxGradePercent)
                throw err("alt", "implies a grade of " + std::to_string(g * 100) + " % between rows " + std::to_string(i + 1) +
                                     " and " + std::to_string(i + 2));
        }
    auto slope = [&](std::size_t i) {  // the row's gradient angle, holding until the next row
        if (i + 1 >= n) return 0.0;
        return std::atan((h[i + 1] - h[i]) / (c.distance_m[i + 1] - c.distance_m[i]));
    };

    DistanceCycle d;
    d.source = source;
    for (std::size_t i = 0; i < n; ++i) {
        const double stop = c.stop_s.empty() ? 0.0 : c.stop_s[i];
        const double p = c.padd_kw.empty() ? 0.0 : c.padd_kw[i];
        const std::size_t last = d.rows() - 1;
        // A row that changes nothing (same target, same gradient, no stop, same Padd) is merged
        // into the row before; the last row is always kept.
        if (i > 0 && i + 1 < n && stop == 0 && d.stop_s[last] == 0 && c.speed_kmh[i] == c.speed_kmh[i - 1] &&
            std::abs(slope(i) - slope(i - 1)) < 1e-12 && p == (c.padd_kw.empty() ? 0.0 : c.padd_kw[i - 1]))
            continue;
        d.distance_m.push_back(c.distance_m[i]);
        d.approach_mps.push_back(c.speed_kmh[i] / 3.6);
        // A stop row drives off towards the next row's target (VECTO duplicates the row).
        d.speed_mps.push_back(stop > 0 && i + 1 < n ? c.speed_kmh[i + 1] / 3.6 : c.speed_kmh[i] / 3.6);
        d.stop_s.push_back(stop);
        d.altitude_m.push_back(h[i]);
    }
    return d;
}

DistanceCycle parse_vdri_csv(const std::string& text, const std::string& source) {
    const Table t = read_table(text, source);
    int cs = -1, cv = -1, cg = -1, ch = -1, cstop = -1, cp = -1;
    for (std::size_t k = 0; k < t.keys.size(); ++k) {
        const std::string key = lower(t.keys[k]);
        const std::string shown = shown_key(t.keys[k]);
        if (key.rfind("aux_", 0) == 0 || key == "n" || key == "gear") continue;  // read, not used (as VECTO's declaration driver)
        if (key == "vair_res" || key == "vair_beta")
            throw InputError(source + "." + shown, "side wind per row (engineering mode) is not modelled by HES");
        if (key == "t") throw InputError(source + ".t", "a distance-based cycle has no time column (VECTO: not allowed)");
        int* slot = key == "s" ? &cs : key == "v" ? &cv : key == "grad" ? &cg : (key == "alt" || key == "altitude") ? &ch
                  : key == "stop" ? &cstop : key == "padd" ? &cp : nullptr;
        if (!slot)
            throw InputError(source + "." + shown,
                             "unknown driving-cycle column (known: s, v, grad or alt, stop, Padd, n, gear, Aux_<ID>)");
        if (*slot >= 0) throw InputError(source + "." + shown, "column appears twice");
        *slot = static_cast<int>(k);
    }
    if (cs < 0) throw InputError(source + ".s", "column missing (a distance-based cycle needs s, v, stop)");
    if (cv < 0) throw InputError(source + ".v", "column missing");
    if (cstop < 0) throw InputError(source + ".stop", "column missing");
    if (cg >= 0 && ch >= 0) throw InputError(source + ".alt", "give grad or alt, not both");
    DistanceCycleColumns c;
    c.distance_m = t.columns[cs];
    c.speed_kmh = t.columns[cv];
    c.stop_s = t.columns[cstop];
    if (cg >= 0) c.grade_percent = t.columns[cg];
    if (ch >= 0) c.altitude_m = t.columns[ch];
    if (cp >= 0) c.padd_kw = t.columns[cp];
    return build_distance_cycle(c, source);
}

}  // namespace hes
