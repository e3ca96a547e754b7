"""Regression tests of a second adversarial pass (helper adv9): inputs the corpus and the other
robustness tests did not hold, each of which once ended in an internal error, a NaN or inf in a
result, a hang, a misleading message or a lost file."""
import json
import math
import os
import subprocess

import pytest

import hes
from hes import batch_cli, fleet, outputs, validation, weighting

from conftest import REPO

SMALL = REPO / "tests" / "data" / "small_vehicle.json"
BOM = b"\xef\xbb\xbf"


def run(command, *args, timeout=120):
    return subprocess.run([str(command), *map(str, args)], capture_output=True, text=True, timeout=timeout)


def one_line(p, code, prog, text):
    assert p.returncode == code, (p.returncode, p.stderr)
    lines = [line for line in p.stderr.strip().splitlines() if ": warning: " not in line]
    assert len(lines) == 1 and lines[0].startswith(f"{prog}: error: ") and text in lines[0], p.stderr
    assert "Traceback" not in p.stderr
    return lines[0]


# --------------------------------------------------------------- a UTF-8 byte-order mark

def test_certify_reads_a_vehicle_file_with_a_byte_order_mark(tmp_path, hes_command):
    # hes run, hes_cli and hes.simulate read it; hes certify failed with exit 3 (an internal
    # JSONDecodeError: "Unexpected UTF-8 BOM").
    vehicle = tmp_path / "bom.json"
    vehicle.write_bytes(BOM + SMALL.read_bytes())
    cert = hes.certify(vehicle)
    assert cert.weighted["co2_g_per_km"] == hes.certify(SMALL).weighted["co2_g_per_km"]
    p = run(hes_command, "certify", vehicle, "--quiet", "--out", tmp_path / "o")
    assert p.returncode == 0, p.stderr
    assert json.loads((tmp_path / "o" / "certificate.json").read_text())["weighted"]["co2_g_per_km"] > 0
