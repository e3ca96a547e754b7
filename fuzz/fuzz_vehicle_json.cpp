// libFuzzer harness: arbitrary bytes as a native vehicle file (hes::load_vehicle_json, the parser
// and validator every front end calls). The only allowed outcome besides a vehicle is
// hes::InputError (one line naming the field); any other exception, a crash, a leak or undefined
// behaviour is a finding. A vehicle that loads must have finite derived figures.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "hes/error.hpp"
#include "hes/vehicle.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    try {
        const hes::Vehicle v = hes::load_vehicle_json(text);
        if (!std::isfinite(v.mass_kg) || !std::isfinite(v.payload_kg) || !(v.mass_kg > 0)) std::abort();
    } catch (const hes::InputError& e) {
        // The message names a field and a reason and is one line of valid UTF-8 (hes::printable).
        if (e.field().empty() || e.reason().empty() || hes::printable(e.what(), std::string(e.what()).size() + 1) != e.what()) std::abort();  // the message must name a field and a reason
    }
    return 0;
}
