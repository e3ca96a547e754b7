// libFuzzer harness: arbitrary bytes as a cycle CSV (hes::parse_cycle_csv). Allowed outcomes: a
// cycle whose columns agree in length with finite, increasing times, or hes::InputError naming a
// field; anything else (another exception, a crash, UB, a leak) is a finding.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "hes/cycle.hpp"
#include "hes/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    try {
        const hes::Cycle c = hes::parse_cycle_csv(text, "cycle");
        const std::size_t n = c.samples();
        if (c.speed_mps.size() != n || c.grade.size() != n || c.phase.size() != n) std::abort();
        if (!c.gear.empty() && c.gear.size() != n) std::abort();
        for (std::size_t i = 0; i < n; ++i) {
            if (!std::isfinite(c.time_s[i]) || !std::isfinite(c.speed_mps[i]) || !std::isfinite(c.grade[i])) std::abort();
            if (i && !(c.time_s[i] > c.time_s[i - 1])) std::abort();
            if (c.phase[i] >= static_cast<int>(c.phase_names.size())) std::abort();
        }
        for (const std::string& name : c.phase_names)
            if (hes::printable(name) != name) std::abort();  // labels are summary.json keys: valid UTF-8
    } catch (const hes::InputError& e) {
        // The message names a field and a reason and is one line of valid UTF-8 (hes::printable).
        if (e.field().empty() || e.reason().empty() || hes::printable(e.what(), std::string(e.what()).size() + 1) != e.what()) std::abort();
    }
    return 0;
}
