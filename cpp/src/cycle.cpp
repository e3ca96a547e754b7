#include "hes/cycle.hpp"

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

std::string trim(const std::string& s) {
    const auto b = s.find_first_not_of(" \t\r");
    if (b == std::string::npos) return "";
    return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

std::vector<std::string> split(const std::string& line) {
    std::vector<std::string> out;
    std::string cell;
    std::istringstream ss(line);
    while (std::getline(ss, cell, ',')) out.push_back(trim(cell));
    if (!line.empty() && line.back() == ',') out.push_back("");
    return out;
}

// A header cell as our column name. Besides the native names, the common "name [unit]" form of
// measured logs and other tools is read when the unit is the one we expect ("v [km/h]",
// "time [s]", "grad [%]", "altitude [m]"); any other unit is an error, not a silent rescale.
std::string column_name(const std::string& cell, const std::string& source, const std::string& at) {
    const auto open = cell.find('[');
    if (open == std::string::npos) return cell;
    const auto close = cell.find(']', open);
    std::string name = trim(cell.substr(0, open));
    const std::string unit = close == std::string::npos ? "" : trim(cell.substr(open + 1, close - open - 1));
    for (auto& ch : name) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    struct Alias {
        const char* names[5];
        const char* unit;
        const char* column;
    };
    static const Alias aliases[] = {{{"time", "t", nullptr}, "s", "time_s"},
                                    {{"speed", "v", "velocity", "vehicle speed", nullptr}, "km/h", "speed_kmh"},
                                    {{"grade", "grad", "slope", "gradient", nullptr}, "%", "grade_percent"},
                                    {{"altitude", "alt", "elevation", "height", nullptr}, "m", "altitude_m"},
                                    {{"gear", nullptr}, "-", "gear"}};
    for (const Alias& a : aliases)
        for (const char* const* n = a.names; *n; ++n)
            if (name == *n) {
                if (unit != a.unit)
                    throw InputError(source + "." + a.column, "column \"" + cell + "\" has unit \"" + unit + "\", expected \"" +
                                                                  a.unit + "\"" + at);
                return a.column;
            }
    return cell;
}

}  // namespace

Cycle build_cycle(const CycleColumns& c, const std::string& source) {
    const std::size_t n = c.time_s.size();
    auto err = [&](const std::string& column, const std::string& reason) { return InputError(source + "." + column, reason); };
    if (n < 2) throw err("time_s", "needs at least 2 samples, has " + std::to_string(n));
    if (c.speed_kmh.size() != n) throw err("speed_kmh", "has " + std::to_string(c.speed_kmh.size()) + " values, time_s has " + std::to_string(n));
    if (!c.grade_percent.empty() && !c.altitude_m.empty()) throw err("altitude_m", "give grade_percent or altitude_m, not both");
    if (!c.grade_percent.empty() && c.grade_percent.size() != n) throw err("grade_percent", "length differs from time_s");
    if (!c.altitude_m.empty() && c.altitude_m.size() != n) throw err("altitude_m", "length differs from time_s");
    if (!c.phase.empty() && c.phase.size() != n) throw err("phase", "length differs from time_s");
    if (!c.gear.empty() && c.gear.size() != n) throw err("gear", "length differs from time_s");

    Cycle cy;
    cy.time_s = c.time_s;
    cy.speed_mps.resize(n);
    cy.grade.assign(n, 0.0);
    cy.phase.assign(n, -1);
    for (std::size_t i = 0; i < n; ++i) {
        const std::string row = ", row " + std::to_string(i + 1);
        if (!std::isfinite(c.time_s[i])) throw err("time_s", "not finite" + row);
        if (i > 0 && !(c.time_s[i] > c.time_s[i - 1])) throw err("time_s", "must increase strictly" + row);
        const double v = c.speed_kmh[i];
        if (!std::isfinite(v) || v < 0 || v > kMaxSpeedKmh)
            throw err("speed_kmh", "must be finite and within [0, " + std::to_string(int(kMaxSpeedKmh)) + "]" + row);
        cy.speed_mps[i] = v / 3.6;
        if (!c.grade_percent.empty()) {
            const double g = c.grade_percent[i];
            if (!std::isfinite(g) || std::abs(g) > kMaxGradePercent)
                throw err("grade_percent", "must be finite and within +-" + std::to_string(int(kMaxGradePercent)) + row);
            cy.grade[i] = g / 100.0;
        }
        if (!c.altitude_m.empty() && !std::isfinite(c.altitude_m[i])) throw err("altitude_m", "not finite" + row);
        if (!c.gear.empty()) {
            const double g = c.gear[i];
            if (!(g >= 0 && g <= 32 && g == std::floor(g))) throw err("gear", "must be a whole number in [0, 32]" + row);
            cy.gear.push_back(static_cast<int>(g));
        }
        if (!c.phase.empty()) {
            const std::string& p = c.phase[i];
            if (p.empty()) throw err("phase", "empty label" + row);
            // Labels become summary.json keys: text, one line of valid UTF-8 (a stray byte made the
            // JSON writer fail, exit 3; a fuzz finding).
            if (printable(p) != p) throw err("phase", "label is not text (a control character or invalid UTF-8: " + printable(p) + ")" + row);
            int idx = -1;
            for (std::size_t k = 0; k < cy.phase_names.size(); ++k)
                if (cy.phase_names[k] == p) idx = static_cast<int>(k);
            if (idx < 0) {
                idx = static_cast<int>(cy.phase_names.size());
                cy.phase_names.push_back(p);
            }
            cy.phase[i] = idx;
        }
    }
    if (!c.altitude_m.empty()) {
        // Grade of each step from the altitude change over the distance of the target trace; a
        // step without motion gets the flat road.
        cy.grade_from_altitude = true;
        for (std::size_t i = 0; i + 1 < n; ++i) {
            const double ds = 0.5 * (cy.speed_mps[i] + cy.speed_mps[i + 1]) * (c.time_s[i + 1] - c.time_s[i]);
            const double g = ds > 1e-9 ? (c.altitude_m[i + 1] - c.altitude_m[i]) / ds : 0.0;
            if (std::abs(g) * 100 > kMaxGradePercent)
                throw err("altitude_m", "implies a grade of " + std::to_string(g * 100) + " % between rows " +
                                            std::to_string(i + 1) + " and " + std::to_string(i + 2) +
                                            " (smooth a measured altitude: hes certify --real-road, hes.cycles.real_road_cycle)");
            cy.grade[i] = g;
        }
        cy.grade[n - 1] = cy.grade[n - 2];
    }
    return cy;
}

Cycle parse_cycle_csv(const std::string& text, const std::string& source) {
    std::istringstream in(text);
    std::string line;
    std::vector<std::string> header;
    CycleColumns c;
    int col_t = -1, col_v = -1, col_g = -1, col_h = -1, col_p = -1, col_gear = -1;
    std::size_t line_no = 0;
    while (std::getline(in, line)) {
        ++line_no;
        if (line_no == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line = line.substr(3);  // UTF-8 BOM
        const auto hash = line.find('#');
        if (hash != std::string::npos) line = line.substr(0, hash);
        if (trim(line).empty()) continue;
        auto cells = split(line);
        const std::string at = ", line " + std::to_string(line_no);
        if (header.empty()) {
            header = cells;
            for (std::size_t k = 0; k < header.size(); ++k) {
                const std::string h = column_name(header[k], source, at);
                int* slot = h == "time_s" ? &col_t : h == "speed_kmh" ? &col_v : h == "grade_percent" ? &col_g
                          : h == "altitude_m" ? &col_h : h == "phase" ? &col_p : h == "gear" ? &col_gear : nullptr;
                if (!slot)
                    throw InputError(source, "unknown column \"" + h +
                                                 "\" (accepted: time_s, speed_kmh, grade_percent or altitude_m, phase, gear)" + at);
                if (*slot >= 0) throw InputError(source + "." + h, "column appears twice" + at);
                *slot = static_cast<int>(k);
            }
            if (col_t < 0) throw InputError(source + ".time_s", "column missing");
            if (col_v < 0) throw InputError(source + ".speed_kmh", "column missing");
            if (col_g >= 0 && col_h >= 0) throw InputError(source + ".altitude_m", "give grade_percent or altitude_m, not both");
            continue;
        }
        if (cells.size() != header.size())
            throw InputError(source, "row has " + std::to_string(cells.size()) + " fields, header has " +
                                         std::to_string(header.size()) + at);
        auto num = [&](int col) {
            const std::string& s = cells[col];
            char* end = nullptr;
            errno = 0;
            const double v = std::strtod(s.c_str(), &end);
            if (s.empty() || end != s.c_str() + s.size() || errno == ERANGE)
                throw InputError(source + "." + header[col], "not a number: \"" + s + "\"" + at);
            return v;
        };
        c.time_s.push_back(num(col_t));
        c.speed_kmh.push_back(num(col_v));
        if (col_g >= 0) c.grade_percent.push_back(num(col_g));
        if (col_h >= 0) c.altitude_m.push_back(num(col_h));
        if (col_p >= 0) c.phase.push_back(cells[col_p]);
        if (col_gear >= 0) c.gear.push_back(num(col_gear));
    }
    if (header.empty()) throw InputError(source, "no header line (expected time_s,speed_kmh,...)");
    return build_cycle(c, source);
}

Cycle load_cycle_file(const std::string& path) {
    return parse_cycle_csv(read_input_file(path, "cycle"), "cycle");
}

}  // namespace hes
