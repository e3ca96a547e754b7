#pragma once
// summary.json as a JSON value (for the bindings, which hand it to Python without text between).
#include <nlohmann/json.hpp>

#include "hes/run.hpp"

namespace hes {

// Everything summary.json holds, in its order; summary_json(out) is this value's text.
nlohmann::ordered_json summary_document(const RunOutput& out);

}  // namespace hes
