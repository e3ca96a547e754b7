// The bracket search shared by every table lookup: a caller-owned hint (the last bracket) is tried
// first, because consecutive steps are close in speed and torque.
#pragma once

#include <algorithm>
#include <cstddef>

namespace hes {

// Index i with a[i] <= x < a[i+1], clamped to [0, n-2]; tries the hint and its neighbours first.
// Inline: it runs several times per simulation step.
inline std::size_t find_bracket(const double* a, std::size_t n, double x, std::size_t& hint) {
    const std::size_t last = n - 2;
    const std::size_t i = hint > last ? last : hint;
    if (a[i] <= x && x < a[i + 1]) return hint = i;
    if (i < last && a[i + 1] <= x && x < a[i + 2]) return hint = i + 1;
    if (i > 0 && a[i - 1] <= x && x < a[i]) return hint = i - 1;
    if (x < a[1]) return hint = 0;
    if (x >= a[last]) return hint = last;
    const double* p = std::upper_bound(a + 1, a + last + 1, x);  // a[1] <= x < a[last]
    return hint = static_cast<std::size_t>(p - a) - 1;
}

}  // namespace hes
