"""Readers for VECTO 3.0.1 files as VECTO (2.2 GUI or 3.0.1) writes them.

Model notes (docs/vecto-model-notes.md) section 1 describes the formats. Every malformed input
raises hes.InputError with the file named; nothing else escapes. Rows in messages are line
numbers of the file (the header is line 1).
"""
from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, NoReturn, Optional, Tuple

import numpy as np
import pandas as pd

from .. import _core, json_text

# no nan/inf/1_000/hex; unambiguous, so a long cell is matched in linear time
_NUMBER_TEXT = r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"
_NUMBER = re.compile(_NUMBER_TEXT + r"\Z")
_NO_FILE = {"", "-", "<nofile>"}
# 3.0.1 accepts only these JSON file versions (notes 1.1)
FILE_VERSIONS = {"job": 2, "vehicle": 7, "engine": 3, "gearbox": 5}
RETARDER_TYPES = ("Primary", "Secondary", "LossesIncludedInTransmission")
# .vdri column keys 3.0.1 knows, plus Aux_<ID> (notes 1.10); anything else is an error there
VDRI_KEYS = ("s", "t", "v", "grad", "stop", "n", "gear", "Padd", "vair_res", "vair_beta", "Me", "Pe")


# Messages are one line of printable ASCII: user text is escaped and cut (a 5 MB cell must not
# become a 5 MB error line). Input files are limited in size (the largest VECTO file HES reads,
# a Long Haul .vmod of 3.0.1, is about 4 MB).
FIELD_LIMIT, REASON_LIMIT, SHOW_LIMIT = 200, 300, 60
MAX_FILE_BYTES = 64 * 1024 * 1024


def _one_line(text: str, limit: int) -> str:
    text = "".join(c if c.isprintable() and c.isascii() else ascii(c)[1:-1] for c in str(text))
    return text if len(text) <= limit else text[:limit - 3] + "..."


def show(value, limit: int = SHOW_LIMIT) -> str:
    """User text quoted for a message: escaped to ASCII and cut to `limit` characters."""
    full = str(value)
    text = _one_line(full[:2 * limit], 10 * limit)
    return f"'{text}'" if len(text) <= limit else f"'{text[:limit]}...' ({len(full)} characters)"


def fail(field_name: str, reason: str) -> NoReturn:
    """Raise hes.InputError (the one error type of HES): one line, ASCII, cut."""
    _core.raise_input_error(_one_line(field_name, FIELD_LIMIT), _one_line(reason, REASON_LIMIT))
    raise AssertionError("unreachable")  # raise_input_error always raises


def file_name(path) -> str:
    return _one_line(Path(path).name, 120)


_BOMS = ((b"\xef\xbb\xbf", "utf-8"), (b"\xff\xfe\x00\x00", "utf-32-le"), (b"\x00\x00\xfe\xff", "utf-32-be"),
         (b"\xff\xfe", "utf-16-le"), (b"\xfe\xff", "utf-16-be"))


def _read_text(path, ansi: bool = True) -> str:
    """A VECTO file as text: UTF-8 (with or without BOM), UTF-16/32 with a BOM; with `ansi`
    (CSV tables), text that is not UTF-8 is read as Latin-1, as VECTO's ANSI tables are
    (VACC/Truck.vacc writes "m/s\u00b2" so). NUL bytes mark a binary file: refused."""
    name = file_name(path)
    p = Path(path)
    # Outside the try: hes.InputError is a ValueError, which the except below would wrap again.
    if not p.is_file():
        fail(name, "not a regular file" if p.exists() else "file not found")
    try:
        with open(p, "rb") as f:
            raw = f.read(MAX_FILE_BYTES + 1)
    except (OSError, ValueError) as e:  # ValueError: NUL in the name
        fail(name, f"cannot read file ({getattr(e, 'strerror', None) or e})")
    if len(raw) > MAX_FILE_BYTES:
        fail(name, f"larger than {MAX_FILE_BYTES // (1024 * 1024)} MB: not a VECTO file HES reads")
    for bom, encoding in _BOMS:
        if raw.startswith(bom):
            try:
                text = raw[len(bom):].decode(encoding)
            except UnicodeDecodeError as e:
                at = e.start + len(bom)
                fail(name, f"not {encoding.upper()} text (byte 0x{raw[at]:02X} at offset {at}), though it starts with "
                           f"a {encoding.upper()} byte-order mark")
            break
    else:
        nul = raw.find(b"\0")
        if nul >= 0:
            fail(name, f"binary data (a NUL byte at offset {nul}), not a text file (UTF-16 needs a byte-order mark)")
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as e:
            if not ansi:
                fail(name, f"not UTF-8 text (byte 0x{raw[e.start]:02X} at offset {e.start})")
            text = raw.decode("latin-1")
    if "\0" in text:
        fail(name, "binary data (a NUL character), not a text file")
    return text


def check_out_dir(out) -> Path:
    """An output folder: refused (hes.InputError) when it names an existing file."""
    out = Path(out)
    if str(out) == "":
        fail("--out", "empty path")
    if out.exists() and not out.is_dir():
        fail("--out", f"{show(out, 200)} is an existing file, not a folder")
    return out


def check_not_input(path: Path, inputs) -> None:
    """Refused when an output would replace one of `inputs` (no output is an input of its run)."""
    try:
        target = Path(path).resolve()
        clash = any(target == Path(p).resolve() for p in inputs)
    except (OSError, RuntimeError):
        clash = False
    if clash:
        fail("--out", f"{show(path, 200)} is an input of this run; choose another output folder")


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


# ---------------------------------------------------------------------------------- JSON files

def read_json(path) -> dict:
    """The whole JSON object of a .vecto/.vveh/.veng/.vgbx file (BOM tolerated)."""
    text = _read_text(path, ansi=False)
    try:
        doc = json_text.loads(text)
    except json_text.DuplicateKey as e:
        fail(f"{file_name(path)}: {e.key}", "appears twice in the same object")
    except json.JSONDecodeError as e:
        fail(file_name(path), f"not valid JSON ({e.msg} at line {e.lineno}, column {e.colno})")
    except (RecursionError, ValueError) as e:
        fail(file_name(path), f"not valid JSON ({e})")
    if not isinstance(doc, dict):
        fail(file_name(path), "not a JSON object")
    _check_finite(doc, path, "")
    return doc


def _check_finite(value, path, where: str) -> None:
    """NaN, Infinity and numbers beyond a double (1e400), which Python's JSON reader accepts,
    are refused wherever they stand, naming their JSON path."""
    if isinstance(value, float) and not math.isfinite(value):
        fail(f"{file_name(path)}: {where or '(top)'}", f"must be a finite number, got {value}")
    if isinstance(value, dict):
        for k, v in value.items():
            _check_finite(v, path, f"{where}.{k}" if where else str(k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _check_finite(v, path, f"{where}[{i}]")


def body(doc: dict, path) -> dict:
    value = doc.get("Body")
    if not isinstance(value, dict):
        fail(f"{file_name(path)}: Body", "missing (VECTO files are {\"Header\":{...},\"Body\":{...}})")
    return value


def header_version(doc: dict, path) -> int:
    header = doc.get("Header")
    version = header.get("FileVersion") if isinstance(header, dict) else None
    if not _is_number(version) or version != int(version):
        fail(f"{file_name(path)}: Header.FileVersion", "missing or not an integer")
    return int(version)


def json_value(obj: dict, key: str, path, where: str, kind: str = "number", default: Any = None) -> Any:
    """obj[key] checked to be a number / string / bool / list / object; `where` is its JSON path."""
    label = f"{file_name(path)}: {where}.{key}" if where else f"{file_name(path)}: {key}"
    if key not in obj or obj[key] is None:
        if default is not None:
            return default
        fail(label, "missing")
    value = obj[key]
    ok = {"number": _is_number(value), "string": isinstance(value, str), "bool": isinstance(value, bool),
          "list": isinstance(value, list), "object": isinstance(value, dict)}[kind]
    if not ok:
        fail(label, f"must be a {kind}, got {show(json.dumps(value), 40)}")
    return float(value) if kind == "number" else value


# ------------------------------------------------------------------------------------ CSV core

def normalise_header(text: str) -> str:
    """3.0.1 column name: text in [...] removed, '<' '>' removed, trimmed (notes 1.1)."""
    return re.sub(r"\[[^\]]*\]", "", text).replace("<", "").replace(">", "").strip()


def read_csv_cells(path, comments: bool = True, header: bool = True,
                   pad_short: bool = False) -> Tuple[List[str], List[Tuple[int, List[str]]]]:
    """Header cells and (line number, cells) rows, cells trimmed, each row as long as the header.

    '#' starts a comment to the end of the line (notes 1.1); blank lines are skipped. Surplus
    cells are allowed only when empty (VECTO writes trailing commas, e.g. 12t 'Direct Gear.vtlm').
    With pad_short, short rows get empty cells, as 3.0.1 accepts them (12t 'Axle.vtlm' has a
    4-column header over 3-value rows).
    """
    rows = []
    for number, line in enumerate(re.split(r"\r\n|\r|\n", _read_text(path)), 1):
        if comments:
            line = line.split("#", 1)[0]
        if line.strip():
            rows.append((number, [cell.strip() for cell in line.split(",")]))
    if not rows:
        fail(file_name(path), "no data (the file is empty or only comments)")
    head = rows.pop(0)[1] if header else []
    if header and not rows:
        fail(file_name(path), "no data rows below the header")
    width = len(head) if header else len(rows[0][1])
    for number, cells in rows:
        while len(cells) > width and cells[-1] == "":
            cells.pop()
        if pad_short:
            cells.extend([""] * (width - len(cells)))
        if len(cells) != width:
            fail(f"{file_name(path)}: row {number}", f"{len(cells)} values, expected {width} (one per column)")
    return head, rows


@dataclass
class Table:
    """A numeric VECTO CSV table; empty cells are NaN. lines[i] is the file line of data row i."""
    path: Path
    columns: List[str]
    data: np.ndarray
    lines: List[int] = field(default_factory=list)

    def index(self, name: str, position: Optional[int] = None) -> int:
        """Column index by normalised name (case-insensitive), else by position (the 3.0.1 fallback)."""
        key = name.casefold()
        for j, column in enumerate(self.columns):
            if column.casefold() == key:
                return j
        if position is not None and position < len(self.columns):
            return position
        fail(file_name(self.path), f"no column '{name}'" + ("" if position is None else f" and no column {position + 1}"))

    def col(self, name: str, position: Optional[int] = None) -> np.ndarray:
        return self.data[:, self.index(name, position)]

    def complete(self, name: str, position: Optional[int] = None) -> List[float]:
        """The column as a list; an empty cell is an error naming its row."""
        j = self.index(name, position)
        missing = np.flatnonzero(np.isnan(self.data[:, j]))
        if missing.size:
            fail(f"{file_name(self.path)}: row {self.lines[missing[0]]}, column {self.columns[j] or j + 1}", "empty or missing value")
        return self.data[:, j].tolist()


def read_table(path) -> Table:
    """Numeric CSV the VECTO way: BOM, '#' comments, blank lines, and an all-number first line
    taken as data with columns named "0","1",... (notes 1.1)."""
    path = Path(path)
    _, rows = read_csv_cells(path, header=False, pad_short=True)
    first = rows[0][1]
    if all(_NUMBER.match(cell) for cell in first):
        columns = [str(j) for j in range(len(first))]
    else:
        columns = [normalise_header(cell) for cell in first]
        rows = rows[1:]
        if not rows:
            fail(file_name(path), "no data rows below the header")
    data = np.full((len(rows), len(columns)), np.nan)
    for i, (number, cells) in enumerate(rows):  # row lengths already checked
        for j, cell in enumerate(cells):
            if cell:
                if not _NUMBER.match(cell):
                    fail(f"{file_name(path)}: row {number}, column {columns[j] or j + 1}", f"not a number: {show(cell)}")
                value = float(cell)
                if not math.isfinite(value):
                    fail(f"{file_name(path)}: row {number}, column {columns[j] or j + 1}", f"number out of range: {show(cell)}")
                data[i, j] = value
    return Table(path, columns, data, [number for number, _ in rows])


def _table(path, min_rows: int, min_columns: int) -> Table:
    table = read_table(path)
    if len(table.columns) < min_columns:
        fail(file_name(path), f"needs at least {min_columns} columns, has {len(table.columns)}")
    if len(table.lines) < min_rows:
        fail(file_name(path), f"needs at least {min_rows} data rows, has {len(table.lines)}")
    return table


# ---------------------------------------------------------------------------- typed readers

def read_vfld(path) -> dict:
    """Full-load, drag and PT1 curve; by column position as 3.0.1 falls back to (notes 1.5)."""
    table = _table(path, 2, 3)
    curve = {"speed_rpm": table.complete("0", 0), "full_load_torque_nm": table.complete("1", 1),
             "drag_torque_nm": table.complete("2", 2)}
    if len(table.columns) >= 4:
        curve["pt1_s"] = table.complete("3", 3)
    return curve


def read_vmap(path) -> dict:
    """Fuel map, columns matched by name with position fallback; >= 4 rows, FC >= 0 (notes 1.6)."""
    table = _table(path, 4, 3)
    fuel = table.complete("fuel consumption", 2)
    if min(fuel) < 0:
        fail(f"{file_name(path)}: row {table.lines[int(np.argmin(fuel))]}, column fuel consumption", "negative fuel consumption")
    return {"speed_rpm": table.complete("engine speed", 0), "torque_nm": table.complete("torque", 1), "fuel_g_per_h": fuel}


def read_vtlm(path) -> dict:
    """Transmission loss map by position 0..2; the optional Eff column is ignored (notes 1.8)."""
    table = _table(path, 4, 3)
    return {"input_speed_rpm": table.complete("0", 0), "input_torque_nm": table.complete("1", 1),
            "torque_loss_nm": table.complete("2", 2)}


def read_vgbs(path) -> dict:
    """A gear's shift polygon (.vgbs): engine torque [Nm], downshift and upshift speed [rpm], by
    position; the native vehicle file checks the values (gearbox.gears[i].shift_polygon)."""
    table = _table(path, 2, 3)
    return {"engine_torque_nm": table.complete("engine torque", 0), "downshift_rpm": table.complete("downshift rpm", 1),
            "upshift_rpm": table.complete("upshift rpm", 2)}


def read_vrlm(path) -> dict:
    table = _table(path, 2, 2)
    return {"speed_rpm": table.complete("Retarder Speed", 0), "loss_torque_nm": table.complete("Loss Torque", 1)}


def read_vacc(path) -> dict:
    table = _table(path, 2, 3)
    return {"speed_kmh": table.complete("v", 0), "acc_mps2": table.complete("acc", 1), "dec_mps2": table.complete("dec", 2)}


def read_vdri(path) -> dict:
    """Driving cycle: normalised column key (s, v, grad, stop, ...) -> values (notes 1.10)."""
    table = _table(path, 1, 1)
    known = {key.casefold(): key for key in VDRI_KEYS}
    cycle = {}
    for j, column in enumerate(table.columns):
        key = known.get(column.casefold()) or (column if column.casefold().startswith("aux_") else None)
        if key is None:
            fail(f"{file_name(path)}: column {column or j + 1}", "unknown driving-cycle column (3.0.1 knows " + ", ".join(VDRI_KEYS) + ", Aux_<ID>)")
        if key in cycle:
            fail(f"{file_name(path)}: column {column}", "appears twice")
        cycle[key] = table.complete(column, j)
    return cycle


def _cell_value(cell: str):
    if cell == "":
        return None
    return float(cell) if _NUMBER.match(cell) else cell


def read_vsum(path) -> List[dict]:
    """Summary rows keyed by the header text as written ("CO2 [g/km]"); numbers as float, empty
    cells None, other text (e.g. "-", "Success", "0-1") as str."""
    header, rows = read_csv_cells(path, comments=False)
    _unique_columns(header, path)
    return [dict(zip(header, map(_cell_value, cells))) for _, cells in rows]


def _unique_columns(header: List[str], path) -> None:
    """A column named twice is refused: which would be the run's value? (a .vmod's gave an
    internal error, a .vsum's took the last silently)."""
    seen = set()
    for cell in header:
        if cell in seen:
            fail(f"{file_name(path)}: column {show(cell)}", "appears twice in the header")
        seen.add(cell)


def read_vmod(path) -> pd.DataFrame:
    """Modal output as a numeric DataFrame, columns = header texts. Empty cells and the "-" that
    2.2 writes for unused columns are NaN; any other text is an error naming its row."""
    header, rows = read_csv_cells(path, comments=False)
    _unique_columns(header, path)
    raw = pd.DataFrame([cells for _, cells in rows], columns=range(len(header)))
    frame = pd.DataFrame(index=raw.index)
    for j, name in enumerate(header):
        given = ~raw[j].isin(["", "-"]).to_numpy()
        numeric = raw[j].str.fullmatch(_NUMBER_TEXT).fillna(False).to_numpy(dtype=bool)
        values = pd.to_numeric(raw[j].where(given & numeric), errors="coerce")
        bad = np.flatnonzero(given & ~(numeric & np.isfinite(values.to_numpy(dtype=float, na_value=np.nan))))
        if bad.size:
            fail(f"{file_name(path)}: row {rows[bad[0]][0]}, column {name}", f"not a number: {show(raw[j].iloc[bad[0]])}")
        frame[j] = values.astype(float)
    frame.columns = header
    frame.attrs["lines"] = [number for number, _ in rows]  # file line of each row, for messages
    return frame


# ---------------------------------------------------------------------------- references, job

def is_no_file(ref) -> bool:
    return isinstance(ref, str) and ref.strip().casefold() in _NO_FILE


def resolve(ref, relative_to, field_name: str = "file reference", roots=None) -> Path:
    """A file named inside `relative_to`: Windows '\\' -> '/', relative to that file's folder.
    Windows file names are case-insensitive, so a case-only mismatch is accepted. With `roots`
    (folders), a reference whose file (symbolic links followed) lies outside all of them is
    refused before it is opened."""
    label = f"{file_name(relative_to)}: {field_name}"
    if not isinstance(ref, str) or is_no_file(ref):
        fail(label, f"no file given ({json.dumps(ref)[:40]})")
    if "\0" in ref:
        fail(label, f"NUL character in the file name {show(ref)}")
    path = Path(ref.strip().replace("\\", "/"))
    if not path.is_absolute():
        path = Path(relative_to).parent / path

    def inside(p: Path) -> None:
        if roots is None:
            return
        try:
            real = p.resolve()
        except (OSError, RuntimeError, ValueError):
            fail(label, f"cannot resolve the referenced path {show(ref)}")
        if not any(real == root or real.is_relative_to(root) for root in roots):
            fail(label, f"reference {show(ref)} leads outside the job's folder"
                        f"{' and the declaration folder' if len(roots) > 1 else ''} (pass --allow-outside-refs, "
                        f"Python allow_outside_refs=True, to follow it)")

    inside(path)
    try:
        is_file, exists = path.is_file(), path.exists()
    except (OSError, ValueError):  # e.g. a name too long for the file system
        is_file = exists = False
    if is_file:
        return path
    if exists:
        fail(label, f"{show(ref)} is not a regular file")
    found = None
    try:
        if path.parent.is_dir():
            found = next((c for c in sorted(path.parent.iterdir())
                          if c.name.casefold() == path.name.casefold() and c.is_file()), None)
    except (OSError, ValueError):  # e.g. a name too long for the file system
        pass
    if found is None:
        fail(label, f"referenced file not found: {show(ref)}")
    inside(found)  # a link that leads outside
    return found


def reference_roots(job_path, declaration_dir=None, allow_outside_refs: bool = False):
    """The folders a job's references must stay in: the job's folder and the declaration
    folder; None (no limit) with allow_outside_refs."""
    if allow_outside_refs:
        return None
    roots = []
    for folder in (Path(job_path).parent, declaration_dir):
        if folder is None:
            continue
        try:
            roots.append(Path(folder).resolve())
        except (OSError, RuntimeError, ValueError):
            fail(str(folder), "cannot resolve the folder")
    return roots


@dataclass
class VectoJob:
    """A declaration job with everything it references. gear_* lists are per gear 1..N; a loss
    map given as a plain number (2.2 efficiency variant) is {"efficiency": x} (notes 1.8)."""
    path: Path
    job: dict
    vehicle: dict
    engine: dict
    gearbox: dict
    full_load: dict
    fuel_map: dict
    gear_ratios: List[float]
    gear_loss_maps: List[dict]
    gear_full_loads: List[Optional[dict]]
    gear_shift_polygons: List[Optional[dict]]  # .vgbs per gear, None where not given
    axle_ratio: float
    axle_loss_map: dict
    retarder: Optional[dict]
    files: Dict[str, Path]  # role -> file read, e.g. "vehicle", "gear 3 loss map"

    @property
    def gear_count(self) -> int:
        return len(self.gear_ratios)

    def all_files(self) -> List[Path]:
        """Distinct files read, in reading order (for input digests)."""
        return list(dict.fromkeys(self.files.values()))


def _load_body(path: Path, role: str) -> dict:
    doc = read_json(path)
    version = header_version(doc, path)
    if version != FILE_VERSIONS[role]:
        fail(f"{file_name(path)}: Header.FileVersion", f"VECTO 3.0.1 reads {role} files of version {FILE_VERSIONS[role]} only, got {version}")
    return body(doc, path)


def _efficiency(value) -> Optional[float]:
    if _is_number(value):
        return float(value)
    if isinstance(value, str) and _NUMBER.match(value.strip()):
        return float(value)
    return None


def _check_vehicle(vehicle: dict, path: Path) -> None:
    """Fields the declaration setup uses (notes 1.3), so later steps can index them safely."""
    for key in ("CurbWeight", "MassMax", "CdA"):
        json_value(vehicle, key, path, "Body")
    json_value(vehicle, "VehCat", path, "Body", "string")
    json_value(vehicle, "Rim", path, "Body", "string")
    axle_config = json_value(vehicle, "AxleConfig", path, "Body", "object")
    json_value(axle_config, "Type", path, "Body.AxleConfig", "string")
    axles = json_value(axle_config, "Axles", path, "Body.AxleConfig", "list")
    if len(axles) < 2:
        fail(f"{file_name(path)}: Body.AxleConfig.Axles", "needs at least 2 axles")
    for i, axle in enumerate(axles):
        where = f"Body.AxleConfig.Axles[{i}]"
        if not isinstance(axle, dict):
            fail(f"{file_name(path)}: {where}", "must be an object")
        json_value(axle, "Wheels", path, where, "string")
        json_value(axle, "TwinTyres", path, where, "bool")
        for key in ("RRCISO", "FzISO"):
            if json_value(axle, key, path, where) <= 0:
                fail(f"{file_name(path)}: {where}.{key}", "must be > 0")
        # The core's range for a tyre's coefficient (vehicle.axles[].rrc_iso), checked here so that
        # the message names this axle and the value written, not the load-weighted coefficient.
        rrc = axle["RRCISO"]
        if not 1e-4 <= rrc <= 0.1:
            fail(f"{file_name(path)}: {where}.RRCISO", f"{rrc:g} is outside [0.0001, 0.1] (a coefficient, e.g. 0.0055, not kg/t)")


def _retarder(vehicle: dict, path: Path, files: Dict[str, Path], roots=None) -> Optional[dict]:
    spec = vehicle.get("Retarder")
    if spec is None:
        return None
    if not isinstance(spec, dict):
        fail(f"{file_name(path)}: Body.Retarder", "must be an object")
    kind = spec.get("Type", "None")  # the 12t example has no Type: no retarder
    if kind in ("None", "", None):
        return None
    if kind not in RETARDER_TYPES:
        fail(f"{file_name(path)}: Body.Retarder.Type", f"unknown type {json.dumps(kind)[:40]} (None, {', '.join(RETARDER_TYPES)})")
    ratio = json_value(spec, "Ratio", path, "Body.Retarder", default=1.0)
    loss_map = None
    if kind != "LossesIncludedInTransmission":
        files["retarder loss map"] = resolve(spec.get("File"), path, "Body.Retarder.File", roots)
        loss_map = read_vrlm(files["retarder loss map"])
    return {"type": kind, "ratio": ratio, "loss_map": loss_map}


def read_job(path, *, allow_outside_refs: bool = False, declaration_dir=None) -> VectoJob:
    """Read a .vecto job and everything it references (notes 1.2-1.9). References must stay in
    the job's folder (or `declaration_dir`) unless allow_outside_refs."""
    path = Path(path)
    roots = reference_roots(path, declaration_dir, allow_outside_refs)
    files = {"job": path}
    job = _load_body(path, "job")
    for key in ("SavedInDeclMode", "EngineOnlyMode"):  # read as flags: "no" is not false, nor "true" true
        json_value(job, key, path, "Body", "bool", default=False)
    parts = {}
    for role, key in (("vehicle", "VehicleFile"), ("engine", "EngineFile"), ("gearbox", "GearboxFile")):
        files[role] = resolve(json_value(job, key, path, "Body", "string"), path, f"Body.{key}", roots)
        parts[role] = _load_body(files[role], role)
    vehicle, engine, gearbox = parts["vehicle"], parts["engine"], parts["gearbox"]
    _check_vehicle(vehicle, files["vehicle"])

    for key in ("Displacement", "IdlingSpeed", "WHTC-Urban", "WHTC-Rural", "WHTC-Motorway"):
        json_value(engine, key, files["engine"], "Body")
    for role, key, reader in (("full load", "FullLoadCurve", read_vfld), ("fuel map", "FuelMap", read_vmap)):
        files[role] = resolve(json_value(engine, key, files["engine"], "Body", "string"), files["engine"], f"Body.{key}", roots)
        parts[role] = reader(files[role])

    gbx = files["gearbox"]
    json_value(gearbox, "SavedInDeclMode", gbx, "Body", "bool", default=True)  # chooses the shift fields read
    gears = json_value(gearbox, "Gears", gbx, "Body", "list")
    if len(gears) < 2:
        fail(f"{file_name(gbx)}: Body.Gears", "needs the axle (entry 0) and at least one gear")
    ratios, loss_maps, full_loads, polygons = [], [], [], []
    for i, gear in enumerate(gears):  # entry 0 is the axle (notes 1.7)
        where = f"Body.Gears[{i}]"
        if not isinstance(gear, dict):
            fail(f"{file_name(gbx)}: {where}", "must be an object")
        ratio = json_value(gear, "Ratio", gbx, where)
        if ratio <= 0:
            fail(f"{file_name(gbx)}: {where}.Ratio", "must be > 0")
        role = "axle loss map" if i == 0 else f"gear {i} loss map"
        efficiency = _efficiency(gear.get("LossMap"))
        if efficiency is not None:
            if not 0 < efficiency <= 1:
                fail(f"{file_name(gbx)}: {where}.LossMap", f"efficiency {efficiency} must be in (0, 1]")
            loss_map = {"efficiency": efficiency}
        else:
            files[role] = resolve(gear.get("LossMap"), gbx, f"{where}.LossMap", roots)
            loss_map = read_vtlm(files[role])
        curve = gear.get("FullLoadCurve")
        if i > 0 and curve is not None and not is_no_file(curve):
            files[f"gear {i} full load"] = resolve(curve, gbx, f"{where}.FullLoadCurve", roots)
            full_loads.append(read_vfld(files[f"gear {i} full load"]))
        elif i > 0:
            full_loads.append(None)
        polygon = gear.get("ShiftPolygon")
        if i > 0 and isinstance(polygon, str) and polygon.strip() not in ("", "-") and not is_no_file(polygon):
            files[f"gear {i} shift polygon"] = resolve(polygon, gbx, f"{where}.ShiftPolygon", roots)
            polygons.append(read_vgbs(files[f"gear {i} shift polygon"]))
        elif i > 0:
            polygons.append(None)
        ratios.append(ratio)
        loss_maps.append(loss_map)

    retarder = _retarder(vehicle, files["vehicle"], files, roots)
    return VectoJob(path=path, job=job, vehicle=vehicle, engine=engine, gearbox=gearbox,
                    full_load=parts["full load"], fuel_map=parts["fuel map"], gear_ratios=ratios[1:],
                    gear_loss_maps=loss_maps[1:], gear_full_loads=full_loads, gear_shift_polygons=polygons, axle_ratio=ratios[0],
                    axle_loss_map=loss_maps[0], retarder=retarder, files=files)


# ---------------------------------------------------------------------------- results folders

def find_vsum(results_dir, job_path) -> Path:
    """The results folder's .vsum: the one named after the job, else the only one."""
    results_dir, job_path = Path(results_dir), Path(job_path)
    if not results_dir.is_dir():
        fail(str(results_dir), "results folder not found")
    found = sorted(results_dir.glob("*.vsum"))
    if not found:
        fail(str(results_dir), "no .vsum file (VECTO's summary of the runs)")
    named = [p for p in found if p.stem == job_path.stem]
    if named:
        return named[0]
    if len(found) > 1:
        fail(str(results_dir), f"{len(found)} .vsum files and none named {show(job_path.stem + '.vsum')}")
    return found[0]


def vsum_version(header: list, rows: list) -> str:
    """'2.2' or '3.0.1', the VECTO version that wrote a .vsum. Its CO2 basis shows in its numbers
    (notes 4.9): 3.0.1 writes CO2 = 3.16 x FC-Map, 2.2 3.16 x FC-Final; rows where both fit
    (a WHTC factor of 1) or neither (no fuel columns) do not count. Without such a row: 2.2 writes
    its losses negative (Eair), 3.0.1 positive; without Eair, 3.0.1 writes a Status column."""
    votes = {"3.0.1": 0, "2.2": 0}
    for r in rows:
        co2, fc_map, fc_final = r.get("CO2 [g/km]"), r.get("FC-Map [g/km]"), r.get("FC-Final [g/km]")
        if not (isinstance(co2, float) and co2 > 0 and isinstance(fc_map, float) and isinstance(fc_final, float)):
            continue
        # 3e-5: the 4 decimals both versions write; 3.0.1's FC-Final can be within 1e-4 of its FC-Map.
        on_map, on_final = (abs(co2 - 3.16 * fc) <= 3e-5 * co2 for fc in (fc_map, fc_final))
        if on_map != on_final:
            votes["3.0.1" if on_map else "2.2"] += 1
    if votes["3.0.1"] != votes["2.2"]:
        return max(votes, key=votes.get)
    air = [r["Eair [kWh]"] for r in rows if isinstance(r.get("Eair [kWh]"), float) and r["Eair [kWh]"] != 0]
    if air:
        return "2.2" if any(a < 0 for a in air) else "3.0.1"
    return "3.0.1" if "Status" in header else "2.2"
