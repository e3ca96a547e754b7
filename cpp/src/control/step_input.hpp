// What control knows about the step it decides: its index, start time, start speed, length and
// road angle.
#pragma once

#include <cstddef>

#include "../powertrain/operating_point.hpp"

namespace hes {

struct StepInput {
    std::size_t k = 0;
    double t0 = 0, v0 = 0, dt = 1;
    const Slope* grade = nullptr;
};

}  // namespace hes
