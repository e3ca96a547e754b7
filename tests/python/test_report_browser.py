"""report.html in a real headless browser (Debian's chromium, installed by scripts/test.sh via
scripts/install-chromium.sh): it loads without console errors, the rendered page shows the
weighted figure, and a screenshot is taken. The report's Content-Security-Policy forbids every
external resource, so one would show up as a console error; a deliberately broken page checks
that such errors are caught."""
import html.parser
import os
import re
import shutil
import subprocess

import pytest

import hes

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="chromium not installed (scripts/install-chromium.sh installs it)")


def browse(page, tmp_path, *extra):
    """Runs headless chromium on `page`; returns (stdout, console lines)."""
    p = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                        f"--user-data-dir={tmp_path / 'profile'}", "--enable-logging=stderr", "--v=0",
                        "--window-size=1200,4300", *extra, page.as_uri()],
                       capture_output=True, text=True, timeout=180)
    assert p.returncode == 0, p.stderr[-2000:]
    console = [line for line in p.stderr.splitlines() if ":CONSOLE" in line]
    return p.stdout, console


class _Text(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.stack, self.weighted, self.refs = [], [], []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.stack.append("weighted-co2" if a.get("id") == "weighted-co2" else (self.stack[-1] if self.stack else ""))
        for k in ("src", "href", "xlink:href"):
            if k in a:
                self.refs.append(a[k])

    def handle_endtag(self, tag):
        if self.stack:
            self.stack.pop()

    def handle_data(self, data):
        if self.stack and self.stack[-1] == "weighted-co2":
            self.weighted.append(data)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("cert")
    c = hes.certify()
    c.write(out)
    return c, out / "report.html"


def test_report_loads_without_console_errors_and_shows_the_weighted_figure(report, tmp_path):
    c, page = report
    dom, console = browse(page, tmp_path, "--dump-dom")
    assert console == []
    parser = _Text()
    parser.feed(dom)
    shown = " ".join(" ".join(parser.weighted).split())
    assert f"{c.weighted['co2_g_per_km']:.2f} g/km" in shown, shown
    assert "weighted CO2" in shown
    assert "not the regulatory K-WHVC trace" in dom
    for heading in ("Speed: target and driven", "Engine operating points over the fuel map", "Time in each gear",
                    "Energy per component", "CO2 per phase"):
        assert heading in dom
    assert dom.count("<svg") >= 5
    # Self-contained: nothing to fetch (only in-page fragments or data: URIs).
    assert all(r.startswith(("#", "data:")) for r in parser.refs), [r for r in parser.refs if not r.startswith("#")][:5]


def test_report_screenshot(report, tmp_path):
    c, page = report
    shot = tmp_path / "report.png"
    browse(page, tmp_path, f"--screenshot={shot}")
    data = shot.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    assert (width, height) == (1200, 4300) and len(data) > 50_000  # a drawn page, not a blank one
    if os.environ.get("HES_KEEP_SCREENSHOT"):
        shutil.copy(shot, os.environ["HES_KEEP_SCREENSHOT"])


def test_console_errors_and_external_loads_are_caught(report, tmp_path):
    _, page = report
    text = page.read_text()
    broken = tmp_path / "broken.html"
    broken.write_text(text.replace("</body>", "<img src=\"https://example.invalid/x.png\"></body>"))
    _, console = browse(broken, tmp_path, "--dump-dom")
    assert len(console) == 1 and "violates the following Content Security Policy" in console[0], console
    # Without the policy, a script error is caught the same way.
    policy = re.search(r"<meta http-equiv=\"Content-Security-Policy\"[^>]*>", text).group(0)
    scripted = tmp_path / "scripted.html"
    scripted.write_text(text.replace(policy, "").replace("</body>", "<script>console.error('deliberate')</script></body>"))
    _, console = browse(scripted, tmp_path, "--dump-dom")
    assert len(console) == 1 and "deliberate" in console[0], console


def test_bus_and_real_road_reports_load_cleanly(tmp_path):
    import json

    import numpy as np
    import pandas as pd

    bus = json.loads(hes.default_vehicle_text())
    bus["vehicle"].update(category="bus", bus_service="city", max_payload_kg=45 * 65.0)
    t = np.arange(600.0)
    v = np.minimum(t, 50.0)
    s = hes.cycles.distance_m(t, v)
    log = pd.DataFrame({"time_s": t, "speed_kmh": v,
                        "altitude_m": 50 + 0.02 * s + np.random.default_rng(3).normal(0, 2, t.size)})
    for name, c, shown in (("bus", hes.certify(bus), "weighted CO2"),
                           ("road", hes.certify(cycle=log, real_road=True), "whole-trip CO2")):
        c.write(tmp_path / name)
        dom, console = browse(tmp_path / name / "report.html", tmp_path, "--dump-dom")
        assert console == [], (name, console)
        parser = _Text()
        parser.feed(dom)
        text = " ".join(" ".join(parser.weighted).split())
        assert f"{c.weighted['co2_g_per_km']:.2f} g/km" in text and shown in text, (name, text)
    assert "Real-road altitude: measured and smoothed" in dom
