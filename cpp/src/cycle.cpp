#include "hes/cycle.hpp"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <charconv>
#include <cstdlib>
#include <sstream>

#include "hes/error.hpp"

namespace hes {

namespace {

constexpr double kMaxSpeedKmh = 200.0;
constexpr double kMaxGradePercent = 40.0;
// The cycle format's other ranges (docs/cycle-format.md): a trace lasts at most 1e7 s (116
// days) from a start in [0, 1e7] s, with steps of 1 us to 3600 s (VECTO's own traces split steps
// below 1 ms near stops; 1 us at 1e7 s still leaves 1e-13 of relative precision); altitudes lie
// between the Dead Sea shore and above any road (-500 .. 9000 m); a phase label is at most 100
// bytes of printable text.
constexpr double kMaxTimeS = 1e7;
constexpr double kMinStepS = 1e-6, kMaxStepS = 3600.0;
constexpr double kMinAltitudeM = -500.0, kMaxAltitudeM = 9000.0;
constexpr std::size_t kMaxPhaseLabelBytes = 100;
constexpr std::size_t kMaxNumberChars = 40;

std::string shortest(double x) { return number_text(x); }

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
    if (n < 2) throw err("time_s", "needs at least 2 samples, has " + number_text(n));
    if (c.speed_kmh.size() != n) throw err("speed_kmh", "has " + number_text(c.speed_kmh.size()) + " values, time_s has " + number_text(n));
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
        const std::string row = ", row " + number_text(i + 1);
        if (!std::isfinite(c.time_s[i])) throw err("time_s", "not finite" + row);
        if (!(c.time_s[i] >= 0 && c.time_s[i] <= kMaxTimeS))
            throw err("time_s", "must lie in [0, " + shortest(kMaxTimeS) + "] s, got " + shortest(c.time_s[i]) + row);
        if (i > 0 && !(c.time_s[i] > c.time_s[i - 1])) throw err("time_s", "must increase strictly" + row);
        if (i > 0 && !(c.time_s[i] - c.time_s[i - 1] >= kMinStepS * (1 - 1e-9) && c.time_s[i] - c.time_s[i - 1] <= kMaxStepS))
            throw err("time_s", "steps must last " + shortest(kMinStepS) + " to " + shortest(kMaxStepS) + " s, got " +
                                    shortest(c.time_s[i] - c.time_s[i - 1]) + " s" + row);
        const double v = c.speed_kmh[i];
        if (!(v >= 0 && v <= kMaxSpeedKmh))
            throw err("speed_kmh", "must lie in [0, " + shortest(kMaxSpeedKmh) + "] km/h, got " + shortest(v) + row);
        cy.speed_mps[i] = v / 3.6;
        if (!c.grade_percent.empty()) {
            const double g = c.grade_percent[i];
            if (!(std::abs(g) <= kMaxGradePercent))
                throw err("grade_percent", "must lie in [-" + shortest(kMaxGradePercent) + ", " + shortest(kMaxGradePercent) +
                                               "] %, got " + shortest(g) + row);
            cy.grade[i] = g / 100.0;
        }
        if (!c.altitude_m.empty() && !std::isfinite(c.altitude_m[i])) throw err("altitude_m", "not finite" + row);
        if (!c.altitude_m.empty() && !(c.altitude_m[i] >= kMinAltitudeM && c.altitude_m[i] <= kMaxAltitudeM))
            throw err("altitude_m", "must lie in [" + shortest(kMinAltitudeM) + ", " + shortest(kMaxAltitudeM) + "] m, got " +
                                        shortest(c.altitude_m[i]) + row);
        if (!c.gear.empty()) {
            const double g = c.gear[i];
            if (!(g >= 0 && g <= 32 && g == std::floor(g))) throw err("gear", "must be a whole number in [0, 32]" + row);
            cy.gear.push_back(static_cast<int>(g));
        }
        if (!c.phase.empty()) {
            const std::string& p = c.phase[i];
            if (p.empty()) throw err("phase", "empty label" + row);
            if (p.size() > kMaxPhaseLabelBytes)
                throw err("phase", "label longer than " + number_text(kMaxPhaseLabelBytes) + " bytes" + row);
            for (unsigned char ch : p)
                if (ch < 0x20 || ch == 0x7F) throw err("phase", "label holds a control character" + row);
            // Labels become summary.json keys: text, one line of valid UTF-8 (a stray byte made the
            // JSON writer fail, exit 3; a fuzz finding).
            if (printable(p) != p) throw err("phase", "label is not text (a control character, a line break or text-direction control, or invalid UTF-8: " + printable(p) + ")" + row);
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
                throw err("altitude_m", "implies a grade of " + number_text(g * 100) + " % between rows " +
                                            number_text(i + 1) + " and " + number_text(i + 2) +
                                            " (smooth a measured altitude: hes certify --real-road, hes.cycles.real_road_cycle)");
            cy.grade[i] = g;
        }
        cy.grade[n - 1] = cy.grade[n - 2];
    }
    return cy;
}

Cycle parse_cycle_csv(const std::string& text, const std::string& source) {
    if (text.size() > kMaxInputBytes)
        throw InputError(source + " file", "larger than the input limit of " + number_text(kMaxInputBytes >> 20) + " MiB");
    check_utf8_text(text, source + " file");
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
        const std::string at = ", line " + number_text(line_no);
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
            throw InputError(source, "row has " + number_text(cells.size()) + " fields, header has " +
                                         number_text(header.size()) + at);
        auto num = [&](int col) {
            const std::string& s = cells[col];
            const std::string field = source + "." + header[col];
            if (s.size() > kMaxNumberChars)
                throw InputError(field, "not a number: a cell of " + number_text(s.size()) + " characters" + at);
            if (!is_decimal(s)) throw InputError(field, "not a decimal number: \"" + s + "\"" + at);
            char* end = nullptr;
            errno = 0;
            const double v = std::strtod(s.c_str(), &end);
            if (errno == ERANGE && !(std::abs(v) < 1))  // overflow; an underflow reads as the nearest double
                throw InputError(field, "number out of range: \"" + s + "\"" + at);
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
    return parse_cycle_text(read_input_file(path, "cycle"), path, "cycle");
}

Cycle distance_cycle(DistanceCycle d) {
    Cycle c;
    c.distance = std::make_shared<const DistanceCycle>(std::move(d));
    return c;
}

Cycle parse_cycle_text(const std::string& text, const std::string& path, const std::string& source) {
    std::string ext = path.size() >= 5 ? path.substr(path.size() - 5) : "";
    for (auto& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (ext == ".vdri") {  // errors name the file; the same size and encoding rules as our CSV
        if (text.size() > kMaxInputBytes)
            throw InputError(path, "larger than the input limit of " + number_text(kMaxInputBytes >> 20) + " MiB");
        check_utf8_text(text, path);
        return distance_cycle(parse_vdri_csv(text, path));
    }
    return parse_cycle_csv(text, source);
}

}  // namespace hes
