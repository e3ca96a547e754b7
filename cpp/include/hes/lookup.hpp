// Table lookups used in the hot loop, one header each under hes/lookup/: 1-D curves, row maps and
// triangulated maps. Each lookup takes a caller-owned cursor holding the last bracket; the tables
// themselves are immutable, so one prepared vehicle can be simulated from several threads at once.
#pragma once

#include "hes/lookup/bracket.hpp"
#include "hes/lookup/curve.hpp"
#include "hes/lookup/row_map.hpp"
#include "hes/lookup/triangulated_map.hpp"
