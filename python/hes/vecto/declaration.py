"""VECTO 3.0.1 declaration tables, read from a folder laid out like VectoCore/Resources/Declaration.

Model notes sections 2 (segments, loadings), 3.2 (rolling resistance), 3.5 (rdyn, wheel
inertia), 4.6 (auxiliaries) and 4.9 (WHTC weights). All input errors are hes.InputError.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple, Union

from .files import fail, file_name, read_csv_cells, read_table, read_vacc, _NUMBER

G = 9.81  # m/s², notes 2.2
RRC_BETA = 0.9  # RRC load exponent, notes 2.2
TRAILER_RRC, TRAILER_FZ_ISO_N, TRAILER_WHEEL_INERTIA_KGM2 = 0.00555, 37500.0, 19.2  # notes 2.1, 3.5
AUX_IDS = ("FAN", "STP", "AC", "ES", "PS")  # notes 1.2
ES_BASELINE = "Baseline electric power consumption"


def _key(text: str) -> str:
    """Mission key shared by all tables: "Long haul", "LongHaul" -> "longhaul"."""
    return re.sub(r"\s+", "", str(text)).casefold()


def mission_name(column: str) -> str:
    """3.0.1 mission name from a table column: "Regional delivery" -> "RegionalDelivery"."""
    return "".join(word[:1].upper() + word[1:] for word in column.split())


def _positive(value, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0 or not math.isfinite(value):
        fail(where, f"must be a positive number, got {value!r}")
    return float(value)


def _number(cell: str, where: str) -> float:
    if not _NUMBER.match(cell):
        fail(where, f"not a number: {cell!r}")
    return float(cell)


@dataclass(frozen=True)
class Mission:
    name: str  # "LongHaul", "RegionalDelivery", ...
    cycle_path: Path
    extra_mass_kg: float  # body or trailer mass (MassExtra)
    reference_payload: Union[float, str]  # kg, or "f" for the GVW formula
    truck_axle_shares: Tuple[float, ...]  # fractions, one per truck axle
    trailer_axle_share: float  # fraction of the mass on the trailer (all its axles), 0 without trailer
    trailer_axle_count: int
    crosswind_set: str  # as the segment table names it (3.0.1 picks by category instead, notes 3.3)

    @property
    def trailer(self) -> Optional[Tuple[float, int]]:
        return (self.trailer_axle_share, self.trailer_axle_count) if self.trailer_axle_count else None

    def loadings(self, curb_mass_kg: float, gvw_kg: float, cap_reference_at_full: bool = False) -> Dict[str, float]:
        """Payloads [kg] of the three 3.0.1 runs (notes 2.1). 3.0.1 caps the "f" reference only
        at the GVW; cap_reference_at_full=True caps it at the full payload as 2.2 does."""
        full = _positive(gvw_kg, "vehicle: MassMax") - self.extra_mass_kg - _positive(curb_mass_kg, "vehicle: CurbWeight")
        if full < 0:
            fail("vehicle: CurbWeight", f"curb {curb_mass_kg:g} kg + body/trailer {self.extra_mass_kg:g} kg exceed the GVW {gvw_kg:g} kg")
        if self.reference_payload == "f":  # Segments.CalculateRefLoad
            formula = 0.5882 * gvw_kg - 2511.8 if self.name == "LongHaul" else 0.3941 * gvw_kg - 1705.9
            reference = min(formula, gvw_kg)
        else:
            reference = float(self.reference_payload)
        if cap_reference_at_full:
            reference = min(reference, full)
        return {"empty": 0.0, "reference": reference, "full": full}


@dataclass(frozen=True)
class Segment:
    hdv_class: Union[int, str]
    vehicle_category: str
    axle_config: str
    vacc_file: str
    missions: Tuple[Mission, ...]

    def mission(self, name: str) -> Mission:
        for mission in self.missions:
            if _key(mission.name) == _key(name):
                return mission
        fail("mission", f"class {self.hdv_class} has no mission {name!r} (has {', '.join(m.name for m in self.missions)})")


def rolling_resistance(axles: Sequence[dict], shares: Sequence[float], trailer: Optional[Tuple[float, int]],
                       mass_kg: float) -> float:
    """Total RRC (notes 3.2): sum of s·RRC_ISO·(s·m·g/(w·Fz_ISO))^(β−1) over truck and trailer
    axles; w = 4 tyres with twin tyres, else 2. axles: .vveh AxleConfig.Axles; shares: fractions
    from the segment; trailer: (total share, axle count) or None (single tyres, notes 2.1)."""
    _positive(mass_kg, "rolling resistance: mass")
    if not isinstance(axles, (list, tuple)) or not isinstance(shares, (list, tuple)):
        fail("vehicle: AxleConfig.Axles", "axles and shares must be lists")
    if len(axles) != len(shares):
        fail("vehicle: AxleConfig.Axles", f"{len(axles)} axles, the segment table gives shares for {len(shares)}")
    terms = []
    for i, (axle, share) in enumerate(zip(axles, shares)):
        where = f"vehicle: AxleConfig.Axles[{i}]"
        if isinstance(share, bool) or not isinstance(share, (int, float)) or not 0 <= share <= 1:
            fail(f"segment: axle share {i}", f"must be a fraction, got {share!r}")
        if not isinstance(axle, dict) or not isinstance(axle.get("TwinTyres"), bool):
            fail(where, "needs RRCISO, FzISO (numbers) and TwinTyres (bool)")
        rrc, fz = _positive(axle.get("RRCISO"), f"{where}.RRCISO"), _positive(axle.get("FzISO"), f"{where}.FzISO")
        terms.append((share, rrc, fz, 4 if axle["TwinTyres"] else 2))
    if trailer:
        share, count = trailer if isinstance(trailer, tuple) and len(trailer) == 2 else (None, None)
        if not (isinstance(count, int) and count >= 1 and isinstance(share, (int, float)) and 0 <= share <= 1):
            fail("segment: trailer axles", f"needs (share, axle count), got {trailer!r}")
        terms += [(share / count, TRAILER_RRC, TRAILER_FZ_ISO_N, 2)] * count
    return sum(s * rrc * (s * mass_kg * G / (w * fz)) ** (RRC_BETA - 1) for s, rrc, fz, w in terms if s > 0)


def aux_technologies(job: dict) -> Dict[str, Union[str, List[str]]]:
    """Aux id -> technology from a .vecto Body; for ES its TechList (3.0.1 reads only that, notes 1.2)."""
    techs: Dict[str, Union[str, List[str]]] = {}
    auxiliaries = job.get("Aux", []) if isinstance(job, dict) else None  # no Aux: all defaults
    if not isinstance(auxiliaries, list):
        fail("job: Aux", "must be a list of {ID, Technology}")
    for i, aux in enumerate(auxiliaries):
        aux_id = aux.get("ID") if isinstance(aux, dict) else None
        if aux_id not in AUX_IDS:
            fail(f"job: Aux[{i}].ID", f"must be one of {', '.join(AUX_IDS)}")
        value = (aux.get("TechList") or []) if aux_id == "ES" else (aux.get("Technology") or "")
        if not (isinstance(value, str) or (isinstance(value, list) and all(isinstance(t, str) for t in value))):
            fail(f"job: Aux[{i}]", "technology must be text (TechList a list of text)")
        techs[aux_id] = value
    return techs


class _KeyedTable:
    """Declaration CSV whose first column is a row key (technology or class) and whose other
    columns are missions or factors; cells are looked up by (row, column key)."""

    def __init__(self, path: Path):
        header, rows = read_csv_cells(path)
        self.path, self.name = path, f"{path.parent.name}/{path.name}"
        self.columns = [_key(h) for h in header[1:]]
        self.rows = {cells[0]: (line, cells[1:]) for line, cells in reversed(rows)}  # first wins
        self.first = rows[0][1][0]

    def row_key(self, text: str) -> Optional[str]:
        """Exact row key after trimming (VECTO matches technology strings exactly, notes 4.6)."""
        text = text.strip()
        return text if text in self.rows else None

    def cell(self, row: str, column: str) -> Tuple[str, str]:
        line, cells = self.rows[row]
        if _key(column) not in self.columns:
            fail(self.name, f"no column {column!r}")
        return cells[self.columns.index(_key(column))], f"{self.name}: row {line}, column {column}"

    def number(self, row: str, column: str) -> float:
        return _number(*self.cell(row, column))


class Declaration:
    """The declaration tables of a folder laid out like ../shared/reference/vecto/declaration."""

    def __init__(self, folder):
        self.folder = Path(folder)
        if not self.folder.is_dir():
            fail(str(folder), "declaration folder not found")
        self._segment_header, self._segment_rows = read_csv_cells(self.folder / "SegmentTable.csv")
        self._segment_header = [h.strip().casefold() for h in self._segment_header]
        self._wheels = _by_name(self.folder / "Wheels.csv", 4)  # Wheel, Inertia, d, Size-Class
        self._rims = _by_name(self.folder / "Rims.csv", 3)  # rims, F(a), F(b)
        vaux = self.folder / "VAUX"
        self._fan, self._sp_table, self._sp_tech, self._hvac, self._ps, self._es, self._alt = (
            _KeyedTable(vaux / name) for name in ("Fan-Tech.csv", "SP-Table.csv", "SP-Tech.csv", "HVAC-Table.csv",
                                                  "PS-Table.csv", "ES-Tech.csv", "ALT-Tech.csv"))
        self._whtc = _KeyedTable(self.folder / "WHTC-Weighting-Factors.csv")
        self._vacc = read_vacc(self.folder / "VACC" / "Truck.vacc")
        pt1 = read_table(self.folder / "PT1.csv")
        self._pt1 = {"speed_rpm": pt1.complete("rpm", 0), "pt1_s": pt1.complete("PT1", 1)}
        cycles = self.folder / "MissionCycles"
        self.cycles = {p.stem: p for p in sorted(cycles.glob("*.vdri"))} if cycles.is_dir() else {}

    # ------------------------------------------------------------------ segment, missions

    def segment(self, vehicle_category: str, axle_config: str, gvw_t: float) -> Segment:
        """First row with Valid = 1, matching category and axle configuration and
        GVW_min <= gvw_t < GVW_max (notes 2.1)."""
        if not isinstance(gvw_t, (int, float)) or isinstance(gvw_t, bool) or not math.isfinite(gvw_t):
            fail("vehicle: MassMax", f"must be a number, got {gvw_t!r}")
        for line, cells in self._segment_rows:
            row = dict(zip(self._segment_header, cells))
            where = f"SegmentTable.csv: row {line}"
            keys = tuple(_get(row, column, where) for column in ("valid", "vehicle category", "axle conf."))
            if keys != ("1", vehicle_category, axle_config):
                continue
            if _number(_get(row, "gvw_min", where), where) <= gvw_t < _number(_get(row, "gvw_max", where), where):
                return self._segment(row, where)
        fail("SegmentTable.csv", f"no valid VECTO 3.0.1 class for {vehicle_category} {axle_config} with GVW {gvw_t:g} t")

    def _segment(self, row: Dict[str, str], where: str) -> Segment:
        if not {"long haul", "coach"} <= set(self._segment_header):
            fail("SegmentTable.csv", "needs the mission columns Long haul ... Coach")
        first, last = self._segment_header.index("long haul"), self._segment_header.index("coach")
        missions = []
        for column in self._segment_header[first:last + 1]:
            if row[column] != "1":
                continue
            name = mission_name(column)
            kind = "long haul" if name == "LongHaul" else "other"
            trailer = _get(row, f"trailer axles - {kind}", where)
            parts = [0.0, 0.0] if trailer == "-" else _shares(trailer, where)  # "55/3": 55 % on 3 axles
            if len(parts) != 2 or (trailer != "-" and not parts[1] == int(parts[1]) >= 1):
                fail(f"{where}, column Trailer Axles", f"{trailer!r} must be share/axle count")
            trailer_share, trailer_count = parts
            payload = _get(row, f"payload - {column}", where)
            if name not in self.cycles:
                fail("MissionCycles", f"{name}.vdri not found in {self.folder / 'MissionCycles'}")
            missions.append(Mission(
                name=name, cycle_path=self.cycles[name],
                extra_mass_kg=_number(_get(row, f"mass extra - {column}", where), f"{where}, column Mass Extra - {column}"),
                reference_payload="f" if payload == "f" else _number(payload, f"{where}, column Payload - {column}"),
                truck_axle_shares=tuple(s / 100 for s in _shares(_get(row, f"truck axles - {kind}", where), where)),
                trailer_axle_share=trailer_share / 100, trailer_axle_count=int(trailer_count),
                crosswind_set=_get(row, f"cross wind correction - {kind}", where)))
        hdv_class = _get(row, "hdv class", where)
        return Segment(int(hdv_class) if hdv_class.isdigit() else hdv_class, row["vehicle category"],
                       row["axle conf."], _get(row, ".vacc file", where), tuple(missions))

    # ------------------------------------------------------------------ wheels

    def _wheel(self, tyre: str) -> Tuple[float, float, str]:
        if not isinstance(tyre, str) or _compact(tyre) not in self._wheels:
            fail("vehicle: Wheels", f"tyre {tyre!r} is not in Wheels.csv")
        line, row = self._wheels[_compact(tyre)]
        where = f"Wheels.csv: row {line}"
        return _number(row[1], where), _number(row[2], where), row[3]

    def wheel_inertia_kgm2(self, tyre: str) -> float:
        return self._wheel(tyre)[0]

    def dynamic_radius_m(self, tyre: str, rim: str) -> float:
        """r_dyn = d·F/(2π), F = F(a) for size class a tyres else F(b) (notes 3.5); pass the tyre
        of axle index 1, the powered axle."""
        _, diameter_mm, size_class = self._wheel(tyre)
        if not isinstance(rim, str) or _compact(rim) not in self._rims:
            fail("vehicle: Rim", f"rim {rim!r} is not in Rims.csv")
        line, row = self._rims[_compact(rim)]
        factor = _number(row[1] if size_class.strip().casefold() == "a" else row[2], f"Rims.csv: row {line}")
        return diameter_mm * factor / (2 * math.pi) / 1000

    def reduced_mass_kg(self, axles: Sequence[dict], rdyn_m: float, trailer_axles: int = 0) -> float:
        """Σ wheels·I_wheel/r_dyn² over truck axles (4 wheels with twin tyres, else 2) and trailer
        axles (2 wheels of 19.2 kg m² each) (notes 3.5)."""
        _positive(rdyn_m, "vehicle: rdyn")
        if not isinstance(axles, (list, tuple)) or isinstance(trailer_axles, bool) or not isinstance(trailer_axles, int) or trailer_axles < 0:
            fail("vehicle: AxleConfig.Axles", "axles must be a list and trailer_axles a count")
        total = 0.0
        for i, axle in enumerate(axles):
            if not isinstance(axle, dict) or not isinstance(axle.get("TwinTyres"), bool):
                fail(f"vehicle: AxleConfig.Axles[{i}]", "needs Wheels (text) and TwinTyres (bool)")
            total += (4 if axle["TwinTyres"] else 2) * self.wheel_inertia_kgm2(axle.get("Wheels"))
        total += trailer_axles * 2 * TRAILER_WHEEL_INERTIA_KGM2
        return total / rdyn_m / rdyn_m

    # ------------------------------------------------------------------ auxiliaries, WHTC, tables

    def aux_power_w(self, hdv_class, mission, technologies: Dict[str, Union[str, List[str]]]) -> Dict[str, float]:
        """Constant mechanical aux power [W] per aux id and "total" (notes 4.6). technologies:
        id -> technology string (empty: the table's first row); ES takes its TechList (a list)."""
        name = mission.name if isinstance(mission, Mission) else str(mission)
        if not isinstance(technologies, dict):
            fail("Aux", "technologies must be a dict id -> technology")
        unknown = set(technologies) - set(AUX_IDS)
        if unknown:
            fail("Aux", f"unknown aux id {sorted(map(str, unknown))[0]!r} (3.0.1 knows {', '.join(AUX_IDS)})")
        cls = str(hdv_class)

        def technology(table: _KeyedTable, aux_id: str) -> str:
            text = technologies.get(aux_id) or ""
            if not isinstance(text, str):
                fail(f"Aux {aux_id}", "technology must be text")
            found = table.row_key(text) if text.strip() else table.first
            if found is None:
                fail(f"Aux {aux_id}", f"technology {text!r} is not a row of {table.name}")
            return found

        def by_class(table: _KeyedTable) -> str:
            if cls not in table.rows:
                fail(table.name, f"no row for HDV class {cls}")
            return cls

        power = {"FAN": self._fan.number(technology(self._fan, "FAN"), name)}
        shares_cell, where = self._sp_table.cell(by_class(self._sp_table), name)
        shares = [0.0] * 4 if shares_cell == "0" else _shares(shares_cell, where)
        factors_row = technology(self._sp_tech, "STP")
        factors = [self._sp_tech.number(factors_row, f) for f in ("U", "F", "B", "S")]
        if len(shares) != 4:
            fail(where, "needs four shares U/F/B/S")
        power["STP"] = sum(s * f for s, f in zip(shares, factors))
        power["AC"] = self._hvac.number(by_class(self._hvac), name)  # technology ignored in 3.0.1
        tech_list = technologies.get("ES") or []
        tech_list = [] if isinstance(tech_list, str) else tech_list  # 3.0.1 reads only the TechList
        electric = self._es.number(ES_BASELINE if ES_BASELINE in self._es.rows else self._es.first, name)
        for tech in tech_list:
            found = self._es.row_key(tech) if isinstance(tech, str) else None
            if found is None:
                fail("Aux ES", f"technology {tech!r} is not a row of {self._es.name}")
            electric += self._es.number(found, name)
        power["ES"] = electric / self._alt.number(self._alt.first, name)  # alternator efficiency
        power["PS"] = self._ps.number(by_class(self._ps), name)
        power["total"] = sum(power[a] for a in AUX_IDS)
        return power

    def whtc_weights(self, mission) -> Tuple[float, float, float]:
        """(urban, rural, motorway) fractions as the CSV gives them (3.0.1 swaps U/R, notes 4.9)."""
        name = mission.name if isinstance(mission, Mission) else str(mission)
        parts = []
        for part in ("Urban", "Rural", "Motorway"):
            if part not in self._whtc.rows:
                fail(self._whtc.name, f"no row {part}")
            parts.append(self._whtc.number(part, name))
        return tuple(parts)

    def acceleration_limits(self) -> Dict[str, List[float]]:
        """VACC/Truck.vacc: speed_kmh, acc_mps2, dec_mps2 (notes 1.11)."""
        return {k: list(v) for k, v in self._vacc.items()}

    def pt1(self) -> Dict[str, List[float]]:
        """PT1.csv: speed_rpm, pt1_s (notes 1.5)."""
        return {k: list(v) for k, v in self._pt1.items()}


def _get(row: Dict[str, str], column: str, where: str) -> str:
    if column not in row:
        fail(where.split(":")[0], f"no column {column!r}")
    return row[column]


def _by_name(path: Path, width: int) -> Dict[str, Tuple[int, List[str]]]:
    header, rows = read_csv_cells(path)
    if len(header) < width:
        fail(file_name(path), f"needs {width} columns, has {len(header)}")
    return {_compact(cells[0]): (line, cells) for line, cells in reversed(rows)}  # first row wins


def _compact(text: str) -> str:
    """Tyre and rim names compared without spaces and case ("385/65 R 22.5" = "385/65 R22.5")."""
    return re.sub(r"\s+", "", text).casefold()


def _shares(cell: str, where: str) -> List[float]:
    """"20/25" -> [20, 25]; "55/3" -> [55, 3] (trailer: share %, axle count)."""
    return [_number(part.strip(), f"{where}: {cell!r}") for part in cell.split("/")]
