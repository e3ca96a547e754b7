"""Fleet inventory (eq. 21) over the paper's Tables 3 and 4: the tables as printed, the type
mapping, eq. 21 by hand for one year, and one-line errors for bad fleet and statistics files."""
import subprocess

import pandas as pd
import pytest

import hes
from hes import fleet

from conftest import REPO

DEMO = REPO / "examples" / "fleet" / "korea_demo_fleet.csv"
PRINTED_TOTALS = {2015: 847616, 2016: 865972, 2017: 882830, 2018: 890648, 2019: 890973, 2020: 891667}


def test_table_4_as_printed_and_its_2020_total():
    stats = fleet.statistics()
    totals = stats.groupby("year")["vehicles"].sum().to_dict()
    for year in range(2015, 2020):
        assert totals[year] == PRINTED_TOTALS[year]
    # The printed 2020 column sums to 892,667; the paper's total row says 891,667 (1,000 less).
    assert totals[2020] == PRINTED_TOTALS[2020] + 1000


def test_table_4_types_map_onto_table_3_distances():
    s = fleet.statistics().set_index(["year", "type"])
    assert s.loc[(2020, "city_bus"), "vkt_km_per_day"] == 173.9          # heavy-duty bus
    assert s.loc[(2020, "inter_city_express_bus"), "vkt_km_per_day"] == 173.9
    assert s.loc[(2020, "heavy_duty_ordinary_bus"), "vkt_km_per_day"] == 173.9
    assert s.loc[(2020, "medium_duty_ordinary_bus"), "vkt_km_per_day"] == 40.2  # medium-duty bus
    assert s.loc[(2015, "tractor"), "vkt_km_per_day"] == 216.7


@pytest.fixture(scope="module")
def demo_inventory():
    return fleet.fleet(DEMO)


def test_eq_21_by_hand_for_2015(demo_inventory):
    f = demo_inventory.factors.set_index("vehicle")
    e = {k: f.loc[str((DEMO.parent / v).resolve()), "co2_g_per_km"] for k, v in {
        "light": "../../vehicles/fleet/light_medium_truck_3p9l.json",
        "medium": "../../vehicles/generic_medium_truck_6p3l.json",
        "tractor": "../../vehicles/fleet/tractor_12p7l.json"}.items()}
    inv = demo_inventory.inventory.set_index(["year", "type", "fuel"])
    # Medium-duty trucks: two vehicles at half the type each.
    by_hand = 416128 * 51.4 * 365 * (0.5 * e["light"] + 0.5 * e["medium"]) / 1e12
    assert inv.loc[(2015, "medium_duty_truck", "diesel"), "co2_mt"] == pytest.approx(by_hand, rel=1e-12)
    assert inv.loc[(2015, "tractor", "diesel"), "co2_mt"] == pytest.approx(36068 * 216.7 * 365 * e["tractor"] / 1e12, rel=1e-12)
    total = demo_inventory.by_year().set_index("year")["co2_mt"]
    assert total[2015] == pytest.approx(inv.loc[2015]["co2_mt"].sum(), rel=1e-12)


def test_emission_factor_is_the_certified_weighted_figure(demo_inventory):
    path = str((REPO / "vehicles" / "generic_medium_truck_6p3l.json").resolve())
    r = hes.simulate(path, payload_fraction=0.5, record_steps=False)
    by_hand = (2 * r.phases["urban"]["co2_g_per_km"] + 4 * r.phases["rural"]["co2_g_per_km"]
               + 4 * r.phases["motorway"]["co2_g_per_km"]) / 10  # payload capacity 5 t: 2:4:4
    row = demo_inventory.factors.set_index("vehicle").loc[path]
    assert row["factors"] == "2:4:4"
    assert row["co2_g_per_km"] == pytest.approx(by_hand, rel=1e-12)


def test_cng_share_is_the_city_bus_cng_part(demo_inventory):
    inv = demo_inventory.inventory
    y = inv[inv["year"] == 2020]
    cng = y[y["fuel"] == "cng"]
    assert list(cng["type"]) == ["city_bus"]
    assert cng["vehicles_of_fuel"].iloc[0] == pytest.approx(0.76 * 42182)
    assert 0 < demo_inventory.shares("fuel").loc[2020, "cng"] < 0.2


def test_user_statistics_with_own_types_and_years(tmp_path):
    (tmp_path / "reg.csv").write_text("year,type,vehicles,vkt_type\n2030,delivery,1000,van_like\n")
    (tmp_path / "vkt.csv").write_text("# made up\nyear,vkt_type,vkt_km_per_day\n2030,van_like,100\n")
    (tmp_path / "fleet.csv").write_text(f"type,vehicle,share\ndelivery,{REPO / 'vehicles' / 'generic_medium_truck_6p3l.json'},1\n")
    inv = fleet.fleet(tmp_path / "fleet.csv", vkt=tmp_path / "vkt.csv", registrations=tmp_path / "reg.csv")
    e = inv.factors["co2_g_per_km"].iloc[0]
    assert inv.by_year()["co2_mt"].iloc[0] == pytest.approx(1000 * 100 * 365 * e / 1e12, rel=1e-12)


@pytest.mark.parametrize("content,field", [
    ("type,vehicle,share\nvan,{v},1\n", "not in the registration statistics"),
    ("type,vehicle,share\nmedium_duty_truck,missing.json,1\n", "row 2: vehicle"),
    ("type,vehicle,share\nmedium_duty_truck,{v},0\n", "row 2: share"),
    ("type,vehicle,share\nmedium_duty_truck,,1\n", "row 2: vehicle: empty path"),  # was the file's folder, "Is a directory"
    ("type,vehicle,share\nmedium_duty_truck,{v},x\n", "share"),
    ("type,vehicle,share,fuel\nmedium_duty_truck,{v},1,cng\n", "row 2: fuel"),
    ("type,vehicle\nmedium_duty_truck,{v}\n", "share: column missing"),
    ("type,vehicle,share\nmedium_duty_truck,{v},1\n", "no vehicles for the types"),
])
def test_bad_fleet_files_give_one_line(tmp_path, content, field):
    path = tmp_path / "fleet.csv"
    path.write_text(content.format(v=REPO / "vehicles" / "generic_medium_truck_6p3l.json"))
    with pytest.raises(hes.InputError) as e:
        fleet.fleet(path)
    assert field in str(e.value) and "\n" not in str(e.value)


def test_hes_fleet_command(tmp_path, hes_command):
    out = subprocess.run([hes_command, "fleet", str(DEMO), "--years", "2015", "2020", "--out", str(tmp_path)],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "2015" in out.stdout and "Mt" in out.stdout
    table = pd.read_parquet(tmp_path / "fleet_inventory.parquet")
    assert sorted(table["year"].unique()) == [2015, 2020]
    assert (tmp_path / "fleet_by_type.png").stat().st_size > 10000 and (tmp_path / "fleet.md").exists()
    bad = subprocess.run([hes_command, "fleet", str(tmp_path / "none.csv")], capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "Traceback" not in bad.stderr
