"""Table 2 factor sets and the weighted per-km figures, checked against hand arithmetic."""
import pytest

from hes.weighting import WeightingError, factor_set_for, user_factor_set, weighted


@pytest.mark.parametrize("category,payload_kg,service,name,ratio", [
    ("rigid_truck", 5000, "", "truck_up_to_5t", "2:4:4"),       # exactly 5 t is "<= 5 t"
    ("rigid_truck", 5001, "", "truck_5_to_25t", "1.5:3.5:5"),
    ("tractor", 25000, "", "truck_5_to_25t", "1.5:3.5:5"),
    ("tractor", 25400, "", "truck_over_25t", "1:3:6"),
    ("bus", 0, "city", "city_bus", "9:1:0"),
    ("bus", 0, "ordinary", "ordinary_bus", "1:2:7"),
    ("bus", 0, "express", "ordinary_bus", "1:2:7"),
    ("bus", 0, "inter_city", "ordinary_bus", "1:2:7"),
])
def test_table_2_factor_sets(category, payload_kg, service, name, ratio):
    f = factor_set_for(category, payload_kg, service)
    assert (f.name, f.ratio(), f.source) == (name, ratio, "Table 2")


def test_a_bus_without_service_has_no_factor_set():
    with pytest.raises(WeightingError, match="bus_service"):
        factor_set_for("bus", 0, "")


def test_weighted_figure_is_the_weighted_mean_of_the_phases():
    phases = {"urban": {"co2_g_per_km": 600.0, "fuel_g_per_km": 190.0, "fuel_l_per_100km": 22.0},
              "rural": {"co2_g_per_km": 500.0, "fuel_g_per_km": 160.0, "fuel_l_per_100km": 19.0},
              "motorway": {"co2_g_per_km": 550.0, "fuel_g_per_km": 175.0, "fuel_l_per_100km": 20.5}}
    w = weighted(phases, factor_set_for("tractor", 30000))  # 1:3:6
    assert w["co2_g_per_km"] == pytest.approx((600 + 3 * 500 + 6 * 550) / 10)
    assert w["fuel_l_per_100km"] == pytest.approx((22 + 3 * 19 + 6 * 20.5) / 10)
    assert w["fuel_economy_km_per_l"] == pytest.approx(100 / ((22 + 3 * 19 + 6 * 20.5) / 10))
    # A zero weight needs no phase: the city bus ignores the motorway.
    del phases["motorway"]
    assert weighted(phases, factor_set_for("bus", 0, "city"))["co2_g_per_km"] == pytest.approx((9 * 600 + 500) / 10)
    with pytest.raises(WeightingError, match="motorway phase is missing"):
        weighted(phases, factor_set_for("tractor", 30000))


def test_user_factor_sets():
    assert user_factor_set("1:1:2").weights() == {"urban": 1, "rural": 1, "motorway": 2}
    assert user_factor_set("city_bus").ratio() == "9:1:0"
    for bad in ("1:2", "a:b:c", "0:0:0", "-1:1:1"):
        with pytest.raises(WeightingError, match="factors"):
            user_factor_set(bad)
