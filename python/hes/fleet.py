"""National fleet CO2 inventory (paper section 2.4, eq. 21):

    annual CO2 [g] = sum over types i of E_i [g/km] x VKT_i [km/day] x 365 x N_i

E_i is the certified (K-WHVC-weighted, standard loading) CO2 of the type's vehicles, averaged
with the fleet file's shares; VKT_i and N_i come from Tables 3 and 4 of the paper (package data,
2015-2020) or from the user's statistics files.

Table 4 counts seven types; Table 3 gives distances for five. The mapping (ours, from the
paper's definitions in section 2.4.2): city, inter-city/express and heavy-duty ordinary buses
drive the heavy-duty bus distance; the medium-duty ordinary bus drives the medium-duty bus
distance; trucks and tractors map one to one.
"""
from __future__ import annotations

import csv
import io
import math
import os
import pathlib
from dataclasses import dataclass, field
from importlib import resources

import pandas as pd

from . import _core
from .api import _read  # size-limited, FIFO-safe, worded as the other readers
from .weighting import STANDARD_PAYLOAD_FRACTION, WeightingError, factor_set_for, weighted

DAYS_PER_YEAR = 365  # eq. 21 as the paper applies it (VKT per day x 365)

# Table 4 type -> Table 3 distance type.
VKT_TYPE = {
    "medium_duty_truck": "medium_duty_truck",
    "heavy_duty_truck": "heavy_duty_truck",
    "tractor": "tractor",
    "city_bus": "heavy_duty_bus",
    "inter_city_express_bus": "heavy_duty_bus",
    "heavy_duty_ordinary_bus": "heavy_duty_bus",
    "medium_duty_ordinary_bus": "medium_duty_bus",
}


def _input_error(field_name: str, reason: str):
    _core.raise_input_error(field_name, reason)


def _read_table(source, role: str, columns: tuple[str, ...], numeric: tuple[str, ...]) -> pd.DataFrame:
    """A statistics CSV (package data or a user file) with the given columns; '#' comments."""
    if source is None:
        name = {"vkt": "korea_vkt_km_per_day.csv", "registrations": "korea_registrations.csv"}[role]
        text = resources.files("hes").joinpath("data", name).read_text()
        label = f"package data {name}"
    else:
        label = os.fspath(source)
        try:
            text = _read(source, role).decode("utf-8-sig")  # a byte-order mark (Excel's "CSV UTF-8") allowed
        except UnicodeDecodeError:
            _input_error(f"{role} file", f'"{label}" is not UTF-8 text')
    rows = [r for r in csv.reader(io.StringIO(text)) if r and not r[0].lstrip().startswith("#")]
    if not rows:
        _input_error(f"{label}", "no header row")
    header = [h.strip() for h in rows[0]]
    for i, h in enumerate(header):
        if h in header[:i]:  # which of the two would be the row's value?
            _input_error(f"{label}: {h}", "column appears twice in the header")
    for c in columns:
        if c not in header:
            _input_error(f"{label}: {c}", f"column missing (the file needs {', '.join(columns)})")
    out = {c: [] for c in header}
    for i, r in enumerate(rows[1:], start=2):
        if len(r) != len(header):
            _input_error(f"{label}: row {i}", f"has {len(r)} cells, the header {len(header)}")
        for c, v in zip(header, r):
            out[c].append(v.strip())
    df = pd.DataFrame(out)
    for c in numeric:
        try:
            df[c] = [float(v) for v in df[c]]
        except ValueError:
            bad = next(v for v in df[c] if not _is_number(v))
            _input_error(f"{label}: {c}", f'"{bad}" is not a number')
        if not all(math.isfinite(v) and v >= 0 for v in df[c]):
            _input_error(f"{label}: {c}", "values must be finite and >= 0")
    if "year" in df:
        if not all(float(y).is_integer() for y in df["year"]):
            _input_error(f"{label}: year", "years must be whole numbers")
        df["year"] = df["year"].astype(int)
    df.attrs["source"] = label
    return df


def _is_number(v: str) -> bool:
    try:
        float(v)
        return True
    except ValueError:
        return False


def statistics(vkt=None, registrations=None) -> pd.DataFrame:
    """One row per (year, type): vehicles, the distance type and its km/day. Defaults: the
    paper's Tables 3 and 4. A registrations file may carry a `vkt_type` column for types that
    are not in the built-in mapping."""
    reg = _read_table(registrations, "registrations", ("year", "type", "vehicles"), ("year", "vehicles"))
    dist = _read_table(vkt, "vkt", ("year", "vkt_type", "vkt_km_per_day"), ("year", "vkt_km_per_day"))
    if "vkt_type" not in reg:
        unknown = sorted(set(reg["type"]) - set(VKT_TYPE))
        if unknown:
            _input_error(f"{reg.attrs['source']}: type", f"no distance type known for {', '.join(unknown)}; "
                                                         "add a vkt_type column")
        reg["vkt_type"] = reg["type"].map(VKT_TYPE)
    if reg.duplicated(["year", "type"]).any():
        _input_error(f"{reg.attrs['source']}", "a (year, type) pair appears twice")
    merged = reg.merge(dist, on=["year", "vkt_type"], how="left")
    missing = merged[merged["vkt_km_per_day"].isna()]
    if len(missing):
        r = missing.iloc[0]
        _input_error(f"{dist.attrs['source']}", f"no distance for {r['vkt_type']} in {r['year']}")
    merged.attrs["sources"] = {"registrations": reg.attrs["source"], "vkt": dist.attrs["source"]}
    return merged[["year", "type", "vehicles", "vkt_type", "vkt_km_per_day"]]


def read_fleet(path) -> pd.DataFrame:
    """A fleet file (CSV, '#' comments): type, vehicle (path relative to the file), share
    (e.g. the sales or registration share within the type; normalised per type), optional fuel
    (checked against the vehicle file)."""
    path = pathlib.Path(path)
    df = _read_table(path, "fleet", ("type", "vehicle", "share"), ("share",))
    base = path.parent
    label = df.attrs["source"]
    for i, v in enumerate(df["vehicle"]):  # an empty cell is no path (it resolved to the file's folder)
        if not str(v).strip():
            _input_error(f"{label}: row {i + 2}: vehicle", "empty path")
    df["vehicle"] = [str((base / v).resolve()) if not os.path.isabs(v) else v for v in df["vehicle"]]
    for i, r in df.iterrows():
        if r["share"] <= 0:
            _input_error(f"{label}: row {i + 2}: share", "must be > 0")
        if not os.path.exists(r["vehicle"]):
            _input_error(f"{label}: row {i + 2}: vehicle", f'file "{r["vehicle"]}" not found')
    if "fuel" not in df:
        df["fuel"] = ""
    df.attrs["source"] = label
    return df


def _phases_of(row) -> dict:
    """Per-phase summaries of a batch result row (flattened columns "urban.co2_g_per_km", ...)."""
    phases = {}
    for name, value in row.items():
        phase, dot, quantity = str(name).partition(".")
        if dot and phase.lower() in ("urban", "rural", "motorway") and "." not in quantity:
            phases.setdefault(phase, {})[quantity] = value
    return phases


def emission_factors(fleet: pd.DataFrame, cycle=None, model: str = "paper", workers=None) -> pd.DataFrame:
    """Per fleet row: the vehicle's certified CO2 g/km (E of eq. 21 before the share average):
    standard loading, the cycle's phases weighted with the vehicle's Table 2 factor set. The
    runs go through hes.batch (each distinct vehicle prepared once, runs in parallel)."""
    from . import api
    from .batch_runs import batch

    label = fleet.attrs.get("source", "fleet")
    vehicles = {}
    for i, r in fleet.iterrows():
        if r["vehicle"] not in vehicles:
            v, _ = api.load_vehicle(r["vehicle"])
            try:
                factors = factor_set_for(v.category, v.max_payload_kg, v.bus_service)
            except WeightingError as e:
                _input_error(f"{label}: row {i + 2}: {r['vehicle']}: {e.field}", e.reason)
            vehicles[r["vehicle"]] = (v, factors)
        if r["fuel"] and r["fuel"] != vehicles[r["vehicle"]][0].fuel:
            _input_error(f"{label}: row {i + 2}: fuel", f'says {r["fuel"]}, the vehicle file says {vehicles[r["vehicle"]][0].fuel}')
    paths = list(vehicles)
    runs = [{"vehicle": path, "cycle": None if cycle is None else os.fspath(cycle),
             "payload_fraction": STANDARD_PAYLOAD_FRACTION, "model": model} for path in paths]
    results = batch(runs, workers=workers, progress=False)
    certified = {}
    for path, (_, row) in zip(paths, results.iterrows()):
        if row["status"] != "ok":
            _input_error(f"{label}: {path}", str(row["error"]))
        v, factors = vehicles[path]
        try:
            w = weighted(_phases_of(row), factors, v.fuel)
        except WeightingError as e:
            _input_error(f"{e.field}", f"{e.reason} (certification cycle of the fleet)")
        certified[path] = {"fuel_type": v.fuel, "factor_set": factors.name, "factors": factors.ratio(),
                           "co2_g_per_km": w["co2_g_per_km"], "vehicle_name": v.name}
    out = pd.DataFrame([{"type": r["type"], "vehicle": r["vehicle"], "share": r["share"], **certified[r["vehicle"]]}
                        for _, r in fleet.iterrows()])
    out["share_in_type"] = out["share"] / out.groupby("type")["share"].transform("sum")
    return out


@dataclass
class FleetInventory:
    """Annual CO2 by year, type and fuel (eq. 21), with the per-vehicle emission factors."""

    factors: pd.DataFrame      # per fleet vehicle: certified g/km, share in its type
    inventory: pd.DataFrame    # per year x type x fuel: vehicles, km, g/km, Mt, shares
    sources: dict = field(default_factory=dict)

    def by_year(self) -> pd.DataFrame:
        return self.inventory.groupby("year", as_index=False)["co2_mt"].sum()

    def by(self, column: str) -> pd.DataFrame:
        t = self.inventory.pivot_table(index="year", columns=column, values="co2_mt", aggfunc="sum", fill_value=0.0)
        return t

    def shares(self, column: str) -> pd.DataFrame:
        t = self.by(column)
        return t.div(t.sum(axis=1), axis=0)

    def summary_text(self) -> str:
        lines = ["HES fleet inventory (eq. 21): annual CO2 in million tonnes"]
        fuel = self.shares("fuel")
        for _, r in self.by_year().iterrows():
            y = int(r["year"])
            fuels = ", ".join(f"{f} {fuel.loc[y, f] * 100:.1f} %" for f in fuel.columns)
            lines.append(f"  {y}  {r['co2_mt']:7.2f} Mt   ({fuels})")
        return "\n".join(lines) + "\n"

    def write(self, out_dir) -> list[pathlib.Path]:
        out = pathlib.Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        written = []
        self.inventory.to_csv(out / "fleet_inventory.csv", index=False)
        self.factors.to_csv(out / "fleet_emission_factors.csv", index=False)
        written += [out / "fleet_inventory.csv", out / "fleet_emission_factors.csv"]
        self.inventory.to_parquet(out / "fleet_inventory.parquet", index=False)
        written.append(out / "fleet_inventory.parquet")
        written += self.plot(out)
        (out / "fleet.md").write_text(self.markdown())
        written.append(out / "fleet.md")
        return written

    def markdown(self) -> str:
        by_type = self.by("type")
        lines = ["# Fleet CO2 inventory (eq. 21)", "",
                 f"Statistics: {self.sources.get('registrations', '?')}; {self.sources.get('vkt', '?')}. "
                 f"Cycle: {self.sources.get('cycle', '?')}.", "",
                 "| year | " + " | ".join(by_type.columns) + " | total Mt |",
                 "|---|" + "---|" * (len(by_type.columns) + 1)]
        for y, row in by_type.iterrows():
            lines.append(f"| {y} | " + " | ".join(f"{v:.3f}" for v in row) + f" | {row.sum():.3f} |")
        lines += ["", "Emission factors (certified weighted CO2, standard loading):", "",
                  "| type | vehicle | fuel | factors | share in type | CO2 g/km |", "|---|---|---|---|---|---|"]
        for _, r in self.factors.iterrows():
            lines.append(f"| {r['type']} | {pathlib.Path(r['vehicle']).name} | {r['fuel_type']} | {r['factors']} | "
                         f"{r['share_in_type']:.3f} | {r['co2_g_per_km']:.1f} |")
        return "\n".join(lines) + "\n"

    def plot(self, out: pathlib.Path) -> list[pathlib.Path]:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        paths = []
        for column, name, title in (("type", "fleet_by_type.png", "Annual HDV CO2 by vehicle type (cf. paper Fig. 15)"),
                                    ("fuel", "fleet_by_fuel.png", "Annual HDV CO2 by fuel (cf. paper Fig. 16)")):
            t = self.by(column)
            fig, ax = plt.subplots(figsize=(9.5, 4.5))
            bottom = None
            for c in t.columns:
                ax.bar(t.index.astype(str), t[c], bottom=bottom, label=c)
                bottom = t[c] if bottom is None else bottom + t[c]
            for x, total in zip(t.index.astype(str), t.sum(axis=1)):
                ax.annotate(f"{total:.1f}", (x, total), ha="center", va="bottom", fontsize=8)
            ax.set_ylabel("CO2 [million t / year]")
            ax.set_title(title)
            ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
            fig.tight_layout()
            fig.savefig(out / name, dpi=110)
            plt.close(fig)
            paths.append(out / name)
        return paths


def inventory(factors: pd.DataFrame, stats: pd.DataFrame, years=None) -> pd.DataFrame:
    """Eq. 21 per year, type and fuel: N x share x VKT x 365 x E."""
    if years is not None:
        stats = stats[stats["year"].isin(list(years))]
        if stats.empty:
            _input_error("years", f"none of {list(years)} is in the statistics")
    extra = sorted(set(factors["type"]) - set(stats["type"]))
    if extra:
        _input_error("fleet file: type", f"{', '.join(extra)} not in the registration statistics "
                                         f"(types: {', '.join(sorted(set(stats['type'])))})")
    uncovered = sorted(set(stats["type"]) - set(factors["type"]))
    if uncovered:
        _input_error("fleet file", f"no vehicles for the types {', '.join(uncovered)} of the registration statistics")
    # Per type and fuel: the share-weighted g/km and the share of the type's vehicles.
    per_fuel = factors.assign(weighted_g=factors["co2_g_per_km"] * factors["share_in_type"]).groupby(
        ["type", "fuel_type"], as_index=False).agg(share=("share_in_type", "sum"), weighted_g=("weighted_g", "sum"))
    per_fuel["co2_g_per_km"] = per_fuel["weighted_g"] / per_fuel["share"]
    rows = stats.merge(per_fuel.rename(columns={"fuel_type": "fuel"}), on="type")
    rows["vehicles_of_fuel"] = rows["vehicles"] * rows["share"]
    rows["km_per_year"] = rows["vehicles_of_fuel"] * rows["vkt_km_per_day"] * DAYS_PER_YEAR
    rows["co2_mt"] = rows["km_per_year"] * rows["co2_g_per_km"] * 1e-12
    rows["share_of_year"] = rows["co2_mt"] / rows.groupby("year")["co2_mt"].transform("sum")
    cols = ["year", "type", "fuel", "vehicles", "share", "vehicles_of_fuel", "vkt_type", "vkt_km_per_day",
            "km_per_year", "co2_g_per_km", "co2_mt", "share_of_year"]
    return rows[cols].sort_values(["year", "type", "fuel"]).reset_index(drop=True)


def fleet(fleet_file, cycle=None, *, vkt=None, registrations=None, years=None, model: str = "paper",
          workers=None) -> FleetInventory:
    """The inventory of a fleet file over the statistics' years (default: the paper's 2015-2020)."""
    stats = statistics(vkt, registrations)
    f = read_fleet(fleet_file)
    factors = emission_factors(f, cycle, model, workers)
    inv = inventory(factors, stats, years)
    sources = dict(stats.attrs.get("sources", {}))
    sources["cycle"] = os.fspath(cycle) if cycle is not None else "embedded demonstration cycle (synthetic, not the K-WHVC)"
    sources["fleet"] = os.fspath(fleet_file)
    return FleetInventory(factors, inv, sources)


# ---- the `hes fleet` command ----------------------------------------------------------------

def add_parser(subparsers) -> None:
    p = subparsers.add_parser("fleet", help="national fleet CO2 inventory (eq. 21) from a fleet file")
    p.add_argument("fleet_file", help="fleet CSV: type, vehicle, share[, fuel] (e.g. examples/fleet/korea_demo_fleet.csv)")
    p.add_argument("--cycle", default=None, help="certification cycle with urban/rural/motorway phases "
                                                 "(default: the embedded synthetic demonstration cycle)")
    p.add_argument("--vkt", default=None, help="distance statistics CSV: year, vkt_type, vkt_km_per_day (default: Table 3)")
    p.add_argument("--registrations", default=None,
                   help="registration statistics CSV: year, type, vehicles[, vkt_type] (default: Table 4)")
    p.add_argument("--years", type=int, nargs="+", default=None, help="only these years")
    p.add_argument("--model", default="paper", help="model preset: paper (default) or vecto")
    p.add_argument("--out", default="", help="directory for fleet_inventory.csv/.parquet, plots and fleet.md")
    p.add_argument("--quiet", action="store_true")


def main(args) -> int:
    inv = fleet(args.fleet_file, args.cycle, vkt=args.vkt, registrations=args.registrations, years=args.years,
                model=args.model)
    if args.out:
        inv.write(args.out)
    if not args.quiet:
        import sys

        sys.stdout.write(inv.summary_text())
    return 0
