"""K-WHVC phase weighting (paper Table 2): the factor set of a vehicle type, and the weighted
figures of a run from its per-phase results.

Weighted g/km = sum_p(w_p * E_p) / sum_p(w_p) over the urban, rural and motorway phases. The same
weighting applies to every per-km quantity that is linear in the phase's fuel (fuel g/km, CO2
g/km, L/100 km, kg/100 km, Nm3/100 km); the economies in km per unit are the reciprocals of the
weighted consumption, never a weighted mean of reciprocals.

Table 2 names two bus rows, "city bus" and "ordinary bus". Korea's registration statistics (Table
4) split buses into city, inter-city, express and ordinary buses; inter-city and express buses
run on inter-urban roads and motorways, which is the profile of the "ordinary bus" row (1:2:7),
not of the city bus (9:1:0), so they take the ordinary-bus factors. That mapping is our reading;
`factor_set_for` records it in the factor set's `rule`.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Mapping

PHASES = ("urban", "rural", "motorway")

# Per-km quantities weighted as they are, and the economies derived from the weighted consumption.
_LINEAR = ("fuel_g_per_km", "fuel_kg_per_100km", "fuel_l_per_100km", "fuel_nm3_per_100km", "co2_g_per_km")


@dataclass(frozen=True)
class FactorSet:
    """Weights of the urban, rural and motorway phases and where they come from."""

    name: str   # e.g. "truck_5_to_25t"
    label: str  # e.g. "truck or tractor, 5 t < payload capacity <= 25 t"
    urban: float
    rural: float
    motorway: float
    source: str  # "Table 2" or "user"
    rule: str    # why this set applies to the vehicle

    def weights(self) -> dict[str, float]:
        return {"urban": self.urban, "rural": self.rural, "motorway": self.motorway}

    def ratio(self) -> str:
        return ":".join(f"{w:g}" for w in (self.urban, self.rural, self.motorway))

    def as_dict(self) -> dict:
        return asdict(self)


TABLE_2 = {
    "truck_up_to_5t": ("truck or tractor, payload capacity <= 5 t", (2.0, 4.0, 4.0)),
    "truck_5_to_25t": ("truck or tractor, 5 t < payload capacity <= 25 t", (1.5, 3.5, 5.0)),
    "truck_over_25t": ("truck or tractor, payload capacity > 25 t", (1.0, 3.0, 6.0)),
    "city_bus": ("city bus", (9.0, 1.0, 0.0)),
    "ordinary_bus": ("ordinary bus", (1.0, 2.0, 7.0)),
}


def _table(name: str, rule: str) -> FactorSet:
    label, (u, r, m) = TABLE_2[name]
    return FactorSet(name, label, u, r, m, "Table 2", rule)


class WeightingError(ValueError):
    """A factor set or a weighting that cannot be formed; `field` names the input."""

    def __init__(self, field: str, reason: str):
        super().__init__(f"{field}: {reason}")
        self.field, self.reason = field, reason


def factor_set_for(category: str, max_payload_kg: float, bus_service: str = "") -> FactorSet:
    """The Table 2 factor set of a vehicle: trucks and tractors by payload capacity, buses by
    service (inter-city and express buses take the ordinary-bus row; see the module text)."""
    if category in ("rigid_truck", "tractor"):
        t = max_payload_kg / 1000.0
        if t <= 5:
            return _table("truck_up_to_5t", f"{category}, payload capacity {t:g} t <= 5 t")
        if t <= 25:
            return _table("truck_5_to_25t", f"{category}, payload capacity 5 t < {t:g} t <= 25 t")
        return _table("truck_over_25t", f"{category}, payload capacity {t:g} t > 25 t")
    if category == "bus":
        if bus_service == "city":
            return _table("city_bus", "bus, service city")
        if bus_service == "ordinary":
            return _table("ordinary_bus", "bus, service ordinary")
        if bus_service in ("inter_city", "express"):
            return _table("ordinary_bus", f"bus, service {bus_service}: Table 2 has no row for it; "
                                          "it takes the ordinary-bus row (inter-urban and motorway driving)")
        raise WeightingError("vehicle.bus_service", "a bus needs its service (city, inter_city, express or ordinary) "
                                                    "to choose its Table 2 weighting factors")
    raise WeightingError("vehicle.category", f"no Table 2 weighting factors for category \"{category}\"")


MIN_FACTOR, MAX_FACTOR = 1e-6, 1e6  # a user's weight is 0 or in this range


def user_factor_set(text_or_weights) -> FactorSet:
    """A user's factor set: "U:R:M" (e.g. "1.5:3.5:5"), a sequence of three numbers, or a name
    of Table 2 (truck_up_to_5t, truck_5_to_25t, truck_over_25t, city_bus, ordinary_bus)."""
    if isinstance(text_or_weights, str) and text_or_weights in TABLE_2:
        return _table(text_or_weights, "chosen by the user")
    parts = text_or_weights.split(":") if isinstance(text_or_weights, str) else list(text_or_weights)
    if len(parts) != 3:
        raise WeightingError("factors", f"needs three weights urban:rural:motorway or a Table 2 name "
                                        f"({', '.join(TABLE_2)}), got {text_or_weights!r}")
    try:
        w = [float(p) for p in parts]
    except (TypeError, ValueError):
        raise WeightingError("factors", f"weights must be numbers, got {text_or_weights!r}") from None
    if not all(math.isfinite(x) and x >= 0 for x in w) or sum(w) <= 0:
        raise WeightingError("factors", "weights must be finite, >= 0, and not all 0")
    # Weights are ratios (Table 2: 1 to 9): within these bounds sum(w * E) / sum(w) neither
    # overflows (1e308:1e308:1e308 gave NaN, 1e306 each inf) nor loses digits in subnormal
    # numbers (5e-324:0:0 gave 501.00 for a phase of 500.82 g/km).
    for name, x in zip(("urban", "rural", "motorway"), w):
        if x != 0 and not MIN_FACTOR <= x <= MAX_FACTOR:
            raise WeightingError("factors", f"the {name} weight must be 0 or lie in [{MIN_FACTOR:g}, {MAX_FACTOR:g}], got {x:g}")
    return FactorSet("user", "given by the user", w[0], w[1], w[2], "user", "chosen by the user")


def _phase_key(phases: Mapping[str, Mapping], name: str):
    for key in phases:
        if key.lower() == name:
            return key
    return None


def weighted(phases: Mapping[str, Mapping], factors: FactorSet, fuel: str = "diesel") -> dict:
    """Weighted per-km figures from per-phase summaries (as in summary.json's "phases").

    Every phase with a weight above 0 must be present (names match in any case). Economies are
    the reciprocals of the weighted consumption.
    """
    w = factors.weights()
    keys = {}
    for p in PHASES:
        keys[p] = _phase_key(phases, p)
        if keys[p] is None and w[p] > 0:
            raise WeightingError("cycle.phase", f"the {p} phase is missing, and the factor set "
                                                f"{factors.ratio()} weights it (phases found: {', '.join(phases) or 'none'})")
    total = sum(w[p] for p in PHASES if keys[p] is not None)
    out = {}
    for q in _LINEAR:
        values = [(w[p], phases[keys[p]].get(q)) for p in PHASES if keys[p] is not None and w[p] > 0]
        if any(v is None or not math.isfinite(v) for _, v in values):
            out[q] = None  # e.g. litres for CNG
            continue
        out[q] = sum(wp * v for wp, v in values) / total
    if fuel == "diesel" and out["fuel_l_per_100km"]:
        out["fuel_economy_km_per_l"] = 100.0 / out["fuel_l_per_100km"]
    else:
        out["fuel_economy_km_per_l"] = None
    if fuel == "cng" and out["fuel_nm3_per_100km"]:
        out["fuel_economy_km_per_nm3"] = 100.0 / out["fuel_nm3_per_100km"]
    else:
        out["fuel_economy_km_per_nm3"] = None
    out["weights"] = {p: w[p] / total for p in PHASES}  # normalised, as applied
    return out


# Section 2.4.1: the standard loading for certification is half the maximum payload, passengers
# at 65 kg each. A bus's payload capacity is its passenger capacity x 65 kg (max_payload_kg in
# the vehicle file), so half of it is the same rule; extra passengers are the user's override.
STANDARD_PAYLOAD_FRACTION = 0.5
PASSENGER_MASS_KG = 65.0
