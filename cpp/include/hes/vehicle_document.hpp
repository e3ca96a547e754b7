// The vehicle file as an already-parsed JSON document (e.g. converted from a Python dict without
// writing JSON text); validated exactly as load_vehicle_json validates text.
#pragma once

#include <nlohmann/json.hpp>

#include "hes/vehicle.hpp"

namespace hes {

Vehicle load_vehicle_document(const nlohmann::json& root);

}  // namespace hes
