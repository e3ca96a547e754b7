"""Malformed VECTO input: each case breaks one file of a small valid synthetic job (written here,
test_vecto_files.small_job) in tmp_path and expects exit code 2 with one line naming the VECTO
file and field, through the Python API (hes.vecto.load_job, hes.InputError) and `hes vecto
import` (in-process, and a few as a real process). The declaration folder is read in place from
../shared where present (never copied into the repo); errors in the job's own files are found
before it is read, so those cases run without it."""
import json
import shutil
import subprocess

import pytest

import hes
from hes import cli
from hes.vecto import compare, files, load_job

from conftest import REPO
from test_vecto_files import LOSS_MAP, small_job, write, write_json

DECLARATION = REPO.parent / "shared" / "reference" / "vecto" / "declaration"
needs_declaration = pytest.mark.skipif(not DECLARATION.is_dir(), reason=f"VECTO declaration folder not found at {DECLARATION}")
VMAP = "parts/curves/fuel map.vmap"
VFLD = "parts/curves/full load.vfld"
VTLM = "gears/gear loss.vtlm"
VMAP_HEAD = "engine speed [rpm],torque [Nm],fuel consumption [g/h]\n"


def text(rel, content):
    return lambda folder: write(folder / rel, content)


def raw(rel, content: bytes):
    return lambda folder: (folder / rel).write_bytes(content)


def json_body(rel, version, body):
    return lambda folder: write_json(folder / rel, version, body)


def edit_json(rel, replace_from, replace_to):
    def mutate(folder):
        path = folder / rel
        path.write_text(path.read_text(encoding="utf-8-sig").replace(replace_from, replace_to, 1), encoding="utf-8")
    return mutate


def vmap_row(cell):
    return text(VMAP, VMAP_HEAD + f"600,-100,0\n600,1000,{cell}\n2000,-200,0\n2000,1500,40000\n")


# (case id, small_job keyword arguments, mutation of the written job folder, expected field, reason fragment)
CASES = [
    ("vmap-text-cell", {}, vmap_row("lots"), "fuel map.vmap: row 3, column fuel consumption", "not a number: 'lots'"),
    ("vmap-nan", {}, vmap_row("NaN"), "fuel map.vmap: row 3, column fuel consumption", "not a number: 'NaN'"),
    ("vmap-inf", {}, vmap_row("-inf"), "fuel map.vmap: row 3, column fuel consumption", "not a number: '-inf'"),
    ("vmap-hex", {}, vmap_row("0x1F"), "fuel map.vmap: row 3, column fuel consumption", "not a number: '0x1F'"),
    ("vmap-overflow", {}, vmap_row("1e309"), "fuel map.vmap: row 3, column fuel consumption", "number out of range: '1e309'"),
    ("vmap-missing-column", {}, text(VMAP, "engine speed [rpm],torque [Nm]\n600,0\n600,1\n2000,0\n2000,1\n"),
     "fuel map.vmap", "needs at least 3 columns, has 2"),
    ("vmap-extra-value", {}, text(VMAP, VMAP_HEAD + "600,-100,0,7\n"), "fuel map.vmap: row 2", "4 values, expected 3"),
    ("vmap-non-utf8-cell", {}, raw(VMAP, (VMAP_HEAD + "600,-100,0\n600,1000,\xff\n").encode("latin-1")),
     "fuel map.vmap: row 3, column fuel consumption", "not a number: '\\xff'"),
    ("vmap-huge-cell", {}, vmap_row("9" * 1_000_000 + "x"), "fuel map.vmap: row 3, column fuel consumption",
     "(1000001 characters)"),
    ("vfld-empty", {}, text(VFLD, ""), "full load.vfld", "no data (the file is empty or only comments)"),
    ("vfld-header-only", {}, text(VFLD, "n,M,Mdrag\n"), "full load.vfld", "no data rows below the header"),
    ("vfld-binary", {}, raw(VFLD, bytes(range(256)) * 4), "full load.vfld", "binary data (a NUL byte at offset 0)"),
    ("vfld-utf16-no-bom", {}, raw(VFLD, "n,M,Mdrag\n600,1000,-100\n2000,1500,-200\n".encode("utf-16-le")),
     "full load.vfld", "UTF-16 needs a byte-order mark"),
    ("vfld-bad-utf16", {}, raw(VFLD, b"\xff\xfe" + b"\x00\xd8"), "full load.vfld", "not UTF-16-LE text (byte 0x00 at offset 2)"),
    ("vfld-negative-torque", {}, text(VFLD, "n,M,Mdrag\n600,1000,-100\n2000,-1500,-200\n"), "full load.vfld",
     "must not be negative"),
    ("vtlm-inf", {}, text(VTLM, LOSS_MAP.replace("3000,100,3", "3000,100,Infinity")), "gear loss.vtlm: row 5, column Torque Loss",
     "not a number: 'Infinity'"),
    ("vtlm-directory", {}, lambda f: ((f / VTLM).unlink(), (f / VTLM).mkdir()), "box.vgbx: Body.Gears[0].LossMap", "'gears\\gear loss.vtlm' is not a regular file"),
    ("vrlm-nan", {"vehicle": {"Retarder": {"Type": "Secondary", "Ratio": 1.0, "File": "ret.vrlm"}}},
     text("ret.vrlm", "Retarder Speed [rpm],Loss Torque [Nm]\n0,10\n2000,nan\n"), "ret.vrlm: row 3, column Loss Torque",
     "not a number: 'nan'"),
    ("veng-nan-literal", {}, edit_json("parts/my engine.veng", '"Displacement": 12000.0', '"Displacement": NaN'),
     "my engine.veng: Body.Displacement", "must be a finite number, got nan"),
    ("veng-overflow", {}, edit_json("parts/my engine.veng", '"IdlingSpeed": 600.0', '"IdlingSpeed": 1e400'),
     "my engine.veng: Body.IdlingSpeed", "must be a finite number, got inf"),
    ("veng-inertia-text", {"engine": {"Inertia": "heavy"}}, None, "my engine.veng: Body.Inertia", "must be a number"),
    ("veng-non-utf8", {}, lambda f: (f / "parts/my engine.veng").write_bytes(
        (f / "parts/my engine.veng").read_bytes().replace(b'"Displacement"', b'"Displac\xe9ment"')),
     "my engine.veng", "not UTF-8 text (byte 0xE9"),
    ("veng-negative-displacement", {"engine": {"Displacement": -1.0}}, None, "my engine.veng: Body.Displacement",
     "must be positive"),
    ("vveh-duplicate-key", {}, edit_json("truck.vveh", '"CdA": 6.0', '"CdA": 6.0, "CdA": 5.0'), "truck.vveh: CdA",
     "appears twice"),
    ("vgbx-ratio-infinity", {}, edit_json("box.vgbx", '"Ratio": 3.0', '"Ratio": Infinity'),
     "box.vgbx: Body.Gears[1].Ratio", "must be a finite number"),
    ("vgbx-truncated-json", {}, text("box.vgbx", '{"Header": {"FileVersion": 5}, "Body": {"Gears": ['),
     "box.vgbx", "not valid JSON"),
    ("vgbx-deep-nesting", {}, text("box.vgbx", "[" * 100_000), "box.vgbx", "not valid JSON"),
    ("vecto-utf16-with-bom-but-bad-json", {}, raw("small job.vecto", "\ufeff{nope".encode("utf-16")),
     "small job.vecto", "not valid JSON"),
    ("ref-escapes-job-folder", {"engine": {"FuelMap": "..\\..\\..\\..\\..\\etc\\passwd"}}, None,
     "my engine.veng: Body.FuelMap", "leads outside the job's folder"),
    ("ref-absolute", {"job": {"VehicleFile": "/etc/passwd"}}, None, "small job.vecto: Body.VehicleFile",
     "leads outside the job's folder"),
    ("ref-symlink-out-of-the-folder", {}, lambda f: (shutil.move(f / "truck.vveh", f.parent / "elsewhere.vveh"),
                                                     (f / "truck.vveh").symlink_to(f.parent / "elsewhere.vveh")),
     "small job.vecto: Body.VehicleFile", "leads outside the job's folder"),
    ("ref-nul-character", {"job": {"GearboxFile": "box\u0000.vgbx"}}, None, "small job.vecto: Body.GearboxFile",
     "NUL character"),
    ("ref-long-name", {"engine": {"FullLoadCurve": "x" * 5000 + ".vfld"}}, None, "my engine.veng: Body.FullLoadCurve",
     "referenced file not found"),
    # flags given as text: "no" was taken as not engine-only, a gearbox's "false" as declaration mode
    ("vecto-engine-only-text", {"job": {"EngineOnlyMode": "no"}}, None, "small job.vecto: Body.EngineOnlyMode",
     "must be a bool"),
    ("vecto-declaration-mode-text", {"job": {"SavedInDeclMode": "true"}}, None, "small job.vecto: Body.SavedInDeclMode",
     "must be a bool"),
    ("vgbx-declaration-mode-text", {"gearbox": {"SavedInDeclMode": "false"}}, None, "box.vgbx: Body.SavedInDeclMode",
     "must be a bool"),
    ("veng-model-name-newline", {"engine": {"ModelName": "line one\nline two"}}, None, "my engine.veng: Body.ModelName",
     "holds a control character"),
    # RRCISO in kg/t (5.0) on the second axle: named with its axle and its written value, not as the
    # load-weighted coefficient of all axles
    ("vveh-rrciso-in-kg-per-t", {"vehicle": {"AxleConfig": {"Type": "4x2", "Axles": [
        {"Wheels": "315/70 R22.5", "TwinTyres": False, "RRCISO": 0.006, "FzISO": 31300.0},
        {"Wheels": "315/70 R22.5", "TwinTyres": True, "RRCISO": 5.0, "FzISO": 31300.0}]}}}, None,
     "truck.vveh: Body.AxleConfig.Axles[1].RRCISO", "5 is outside [0.0001, 0.1]"),
]


# found only when the native vehicle is built, after the declaration tables are read
AFTER_TABLES = {"vfld-negative-torque", "veng-inertia-text", "veng-negative-displacement", "veng-model-name-newline"}
PARAMS = [pytest.param(*c, id=c[0], marks=[needs_declaration] if c[0] in AFTER_TABLES else []) for c in CASES]


def broken_job(tmp_path, kwargs, mutate):
    folder = tmp_path / "job"
    job = small_job(folder, **kwargs)
    if mutate:
        mutate(folder)
    return job


def declaration_arg(tmp_path):
    return str(DECLARATION) if DECLARATION.is_dir() else str(tmp_path / "no-declaration")


def check_line(message: str, field: str, reason: str):
    assert "\n" not in message.strip() and len(message) < 700, message[:1000]
    assert message.strip().isascii() and message.strip().isprintable(), message
    assert field in message and reason in message, message


@pytest.mark.parametrize("case, kwargs, mutate, field, reason", PARAMS)
def test_python_api(case, kwargs, mutate, field, reason, tmp_path):
    job = broken_job(tmp_path, kwargs, mutate)
    with pytest.raises(hes.InputError) as caught:
        load_job(job, declaration_arg(tmp_path))
    assert caught.value.field == field, str(caught.value)
    check_line(str(caught.value), field, reason)


@pytest.mark.parametrize("case, kwargs, mutate, field, reason", PARAMS)
def test_hes_vecto_import(case, kwargs, mutate, field, reason, tmp_path, capsys):
    job = broken_job(tmp_path, kwargs, mutate)
    code = cli.main(["vecto", "import", str(job), "--declaration", declaration_arg(tmp_path), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("hes: error: ") and err.count("\n") == 1
    check_line(err, field, reason)
    assert not (tmp_path / "out").exists()  # nothing written


def test_enough_cases():
    assert len(CASES) >= 20


@pytest.mark.parametrize("case", ["vmap-nan", "vfld-binary", "ref-escapes-job-folder", "vmap-huge-cell"])
def test_as_a_real_process(case, tmp_path, hes_command):
    _, kwargs, mutate, field, reason = next(c for c in CASES if c[0] == case)
    job = broken_job(tmp_path, kwargs, mutate)
    p = subprocess.run([hes_command, "vecto", "import", str(job), "--declaration", declaration_arg(tmp_path),
                        "--out", str(tmp_path / "out")], capture_output=True, timeout=120)
    assert p.returncode == 2 and p.stdout == b""
    err = p.stderr.decode("ascii")
    assert err.count("\n") == 1 and "Traceback" not in err
    check_line(err, field, reason)


# ------------------------------------------------------------------ cases that need the declaration tables

@needs_declaration
def test_the_valid_synthetic_job_imports(tmp_path):
    assert len(load_job(small_job(tmp_path / "job"), DECLARATION)) == 6


@needs_declaration
def test_utf16_with_bom_is_read(tmp_path):
    job = small_job(tmp_path / "job")
    vfld = tmp_path / "job" / VFLD
    vfld.write_bytes(vfld.read_text(encoding="utf-8-sig").encode("utf-16"))  # BOM + UTF-16-LE
    runs = load_job(job, DECLARATION)
    assert runs[0].vehicle["engine"]["full_load_curve"]["full_load_torque_nm"] == [1000, 1500]


@needs_declaration
def test_outside_references_only_when_allowed(tmp_path, capsys):
    job = small_job(tmp_path / "job", engine={"FuelMap": "..\\..\\shared maps\\fuel map.vmap"})
    (tmp_path / "shared maps").mkdir()
    shutil.move(tmp_path / "job" / VMAP, tmp_path / "shared maps" / "fuel map.vmap")
    with pytest.raises(hes.InputError, match="leads outside"):
        load_job(job, DECLARATION)
    assert len(load_job(job, DECLARATION, allow_outside_refs=True)) == 6
    args = ["vecto", "import", str(job), "--declaration", str(DECLARATION), "--out", str(tmp_path / "out")]
    assert cli.main(args) == 2 and "--allow-outside-refs" in capsys.readouterr().err
    assert cli.main(args + ["--allow-outside-refs"]) == 0
    assert len(list((tmp_path / "out").glob("*.json"))) == 6


@needs_declaration
def test_a_declaration_vacc_with_nan(tmp_path):
    decl = tmp_path / "declaration"
    shutil.copytree(DECLARATION, decl)  # a copy at test time, mutated
    write(decl / "VACC" / "Truck.vacc", "v [km/h],acc [m/s2],dec [m/s2]\n0,1,-1\n25,nan,-1\n")
    with pytest.raises(hes.InputError) as caught:
        load_job(small_job(tmp_path / "job"), decl)
    assert caught.value.field == "Truck.vacc: row 3, column acc" and "not a number: 'nan'" in caught.value.reason


def test_a_device_is_not_read_even_when_outside_refs_are_allowed(tmp_path):
    job = small_job(tmp_path / "job", job={"VehicleFile": "/dev/zero"})
    with pytest.raises(hes.InputError) as caught:
        load_job(job, declaration_arg(tmp_path), allow_outside_refs=True)
    assert caught.value.field == "small job.vecto: Body.VehicleFile" and "is not a regular file" in caught.value.reason


def test_vdri_with_inf_and_missing_value(tmp_path):
    with pytest.raises(hes.InputError) as caught:
        files.read_vdri(write(tmp_path / "a.vdri", "<s>,<v>,<grad>\n0,0,0\n10,inf,0\n"))
    assert caught.value.field == "a.vdri: row 3, column v"
    with pytest.raises(hes.InputError) as caught:
        files.read_vdri(write(tmp_path / "b.vdri", "<s>,<v>,<grad>\n0,0,0\n10,,0\n"))
    assert caught.value.field == "b.vdri: row 3, column v" and "empty" in caught.value.reason


@pytest.mark.parametrize("command", ["import", "compare"])
def test_out_naming_an_existing_file(command, tmp_path, capsys):
    job = small_job(tmp_path / "job")
    (tmp_path / "file.txt").write_text("keep me\n")
    args = ["vecto", command, str(job), "--declaration", declaration_arg(tmp_path), "--out", str(tmp_path / "file.txt")]
    if command == "compare":
        args += ["--results", str(tmp_path)]
    assert cli.main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is an existing file, not a folder" in err
    assert (tmp_path / "file.txt").read_text() == "keep me\n"


VSUM_HEAD = "Job [-],Input File [-],Cycle [-],Status,distance [km],CO2 [g/km],Mass [kg],Loading [kg]\n"
VMOD_HEAD = "time [s],dt [s],dist [m],v_act [km/h],acc [m/s^2],grad [%],Gear [-]\n"


@needs_declaration
@pytest.mark.parametrize("case, vsum, vmod, field, reason", [
    ("vsum-short-row", VSUM_HEAD + "0-0,small job.vecto,LongHaul.vdri\n", None, "small.vsum: row 2", "3 values, expected 8"),
    ("vsum-unknown-mission", VSUM_HEAD + "0-0,j,Moon.vdri,Success,1,700,14500,0\n", None,
     "small.vsum: row 2, column Cycle", "mission 'Moon.vdri' is not in the job's segment"),
    ("vsum-only-aborted", VSUM_HEAD + "0-0,j,LongHaul.vdri,Aborted,,,14500,0\n", None, "results",
     "no VECTO run to compare with (1 excluded, the first LongHaul.vdri 0.0 kg: VECTO status 'Aborted')"),
    ("vmod-nan", VSUM_HEAD + "0-0,j,LongHaul.vdri,Success,1,700,14500,0\n",
     VMOD_HEAD + "0.5,1,1,3.6,1,0,1\n1.5,1,3,NaN,1,0,1\n", "small job_LongHaulEmptyLoading.vmod: row 3, column v_act [km/h]",
     "not a number: 'NaN'"),
    ("vmod-inf", VSUM_HEAD + "0-0,j,LongHaul.vdri,Success,1,700,14500,0\n",
     VMOD_HEAD + "0.5,1,1,3.6,1,0,1\n1.5,1,3,7.2,1,inf,1\n", "small job_LongHaulEmptyLoading.vmod: row 3, column grad [%]",
     "not a number: 'inf'"),
    ("vsum-nan-co2", VSUM_HEAD + "0-0,j,LongHaul.vdri,Success,1,NaN,14500,0\n", None,
     "small.vsum: row 2, column CO2 [g/km]", "not a number: 'NaN'"),
    ("vmod-half-gear", VSUM_HEAD + "0-0,j,LongHaul.vdri,Success,1,700,14500,0\n",
     VMOD_HEAD + "0.5,1,1,3.6,1,0,1\n\n1.5,1,3,7.2,1,0,2.5\n", "small job_LongHaulEmptyLoading.vmod: row 4, column Gear",
     "must be a whole number in [0, 32], got 2.5"),
    ("vmod-speed-beyond-the-core", VSUM_HEAD + "0-0,j,LongHaul.vdri,Success,1,700,14500,0\n",
     VMOD_HEAD + "0.5,1,1,3.6,1,0,1\n1.5,1,3,7.2,1,0,1\n2.5,1,90,500,1,0,1\n", "small job_LongHaulEmptyLoading.vmod: row 4",
     "(checked as HES cycle.speed_kmh)"),
    ("vmod-missing-column", VSUM_HEAD + "0-0,j,LongHaul.vdri,Success,1,700,14500,0\n",
     "time [s],dt [s],v_act [km/h]\n0.5,1,3.6\n1.5,1,7.2\n", "small job_LongHaulEmptyLoading.vmod", "no column 'acc'"),
])
def test_hes_vecto_compare_results(case, vsum, vmod, field, reason, tmp_path, capsys):
    job = small_job(tmp_path / "job")
    results = tmp_path / "results"
    write(results / "small.vsum", vsum, bom=True)
    if vmod:
        write(results / "small job_LongHaulEmptyLoading.vmod", vmod)
    code = cli.main(["vecto", "compare", str(job), "--results", str(results), "--declaration", str(DECLARATION)])
    err = capsys.readouterr().err
    assert code == 2, err
    check_line(err, field, reason)
    with pytest.raises(hes.InputError):
        compare.compare(job, results, DECLARATION)


@needs_declaration
def test_import_never_writes_over_its_own_input(tmp_path, capsys):
    folder = tmp_path / "job"
    job = small_job(folder)
    (folder / "truck.vveh").rename(folder / "LongHaul_empty.json")  # VECTO does not insist on extensions
    edit_json("small job.vecto", '"truck.vveh"', '"LongHaul_empty.json"')(folder)
    before = (folder / "LongHaul_empty.json").read_bytes()
    assert cli.main(["vecto", "import", str(job), "--declaration", str(DECLARATION), "--out", str(folder)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "LongHaul_empty.json' is an input of this run" in err
    assert (folder / "LongHaul_empty.json").read_bytes() == before
    assert sorted(p.name for p in folder.glob("*.json")) == ["LongHaul_empty.json"]  # nothing else written either


@needs_declaration
def test_an_output_that_cannot_be_written_exits_4(tmp_path, capsys):
    job = small_job(tmp_path / "job")
    code = cli.main(["vecto", "import", str(job), "--declaration", str(DECLARATION), "--out", "/proc/hes-no-such/out"])
    err = capsys.readouterr().err
    # The one format of every failed write (docs/robustness.md rule 3), naming the first file.
    assert code == 4 and err.count("\n") == 1 and err.startswith('hes: error: cannot write "/proc/hes-no-such/out/'), err


@needs_declaration
def test_a_tyre_the_declaration_does_not_know(tmp_path):
    axle = {"Wheels": "999/99 R99", "TwinTyres": False, "RRCISO": 0.006, "FzISO": 31300.0}
    job = small_job(tmp_path / "job", vehicle={"AxleConfig": {"Type": "4x2", "Axles": [axle, axle]}})
    with pytest.raises(hes.InputError) as caught:
        load_job(job, DECLARATION)
    assert caught.value.field == "truck.vveh: Body.AxleConfig.Axles[].Wheels" and "999/99 R99" in caught.value.reason
