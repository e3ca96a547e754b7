"""report.html of a certification run: one self-contained page (inline CSS and SVG plots drawn
with matplotlib, no script, no external resource) that a person reads top to bottom."""
from __future__ import annotations

import html
import io
import math

import numpy as np

_PHASES = ("urban", "rural", "motorway")
_PHASE_COLOURS = {"urban": "#d95f02", "rural": "#1b9e77", "motorway": "#7570b3"}
_ENERGY_LABELS = [
    ("air_drag", "air drag"), ("rolling_resistance", "rolling resistance"), ("grade", "grade"),
    ("brake", "brakes"), ("axle_loss", "axle losses"), ("gearbox_loss", "gearbox losses"),
    ("retarder_loss", "retarder"), ("clutch_loss", "clutch"), ("engine_inertia", "engine inertia"),
    ("gearbox_inertia", "gearbox inertia"), ("wheel_inertia", "wheel inertia"), ("acceleration", "kinetic energy change"),
    ("auxiliaries", "auxiliaries"), ("traction_shortfall", "traction shortfall"),
]

_CSS = """
body{font-family:DejaVu Sans,Arial,Helvetica,sans-serif;max-width:1100px;margin:24px auto;padding:0 16px;color:#222;line-height:1.4}
h1{font-size:1.6em;margin-bottom:0.2em}h2{font-size:1.2em;margin-top:1.6em;border-bottom:1px solid #ccc;padding-bottom:2px}
.sub{color:#555;margin-top:0}
.headline{display:flex;gap:16px;flex-wrap:wrap;margin:16px 0}
.figure{border:1px solid #bbb;border-radius:6px;padding:10px 16px;background:#f7f9fc;min-width:220px}
.figure .value{font-size:2.1em;font-weight:bold}.figure .label{color:#444}
.note{border-left:5px solid #e6a100;background:#fff6e0;padding:8px 12px;margin:12px 0}
table{border-collapse:collapse;margin:8px 0}td,th{border:1px solid #ccc;padding:4px 8px;text-align:left;vertical-align:top}
th{background:#eef1f5}td.num{text-align:right;font-variant-numeric:tabular-nums}
.mono{font-family:DejaVu Sans Mono,monospace;font-size:0.85em;word-break:break-all}
svg{max-width:100%;height:auto}
footer{margin-top:2em;color:#666;font-size:0.85em}
"""


def _e(x) -> str:
    return html.escape(str(x))


def _num(x, spec: str) -> str:
    return "&ndash;" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def _svg(fig) -> str:
    import matplotlib.pyplot as plt

    buf = io.StringIO()
    fig.savefig(buf, format="svg", bbox_inches="tight")
    plt.close(fig)
    text = buf.getvalue()
    return text[text.index("<svg"):]


def _plots(c) -> dict:
    """Inline SVG of each plot; empty when matplotlib is absent or the run kept no steps."""
    try:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
        from matplotlib import tri
    except ImportError:
        return {}
    matplotlib.rcParams.update({"svg.fonttype": "none", "svg.hashsalt": "hes", "font.size": 10,
                                "font.family": "DejaVu Sans"})
    out = {}
    steps = c.result.steps
    weights = c.factor_set.weights()

    # Per-phase bars with the weights and the weighted figure.
    phases = [p for p in _PHASES if p in c.phases]
    if phases:
        fig, ax = plt.subplots(figsize=(7.5, 3.4))
        vals = [c.phases[p]["co2_g_per_km"] or 0.0 for p in phases]  # None: a phase of weight 0 that does not move
        bars = ax.bar(phases, vals, color=[_PHASE_COLOURS[p] for p in phases])
        for b, p in zip(bars, phases):
            shown = c.phases[p]["co2_g_per_km"]
            ax.annotate(("n/a" if shown is None else f"{shown:.1f}") + f" g/km\nweight {weights[p]:g}", (b.get_x() + b.get_width() / 2,
                        b.get_height() * 0.5), ha="center", va="center", fontsize=10, color="white", fontweight="bold")
        if c.weighted.get("weights"):
            ax.axhline(c.weighted["co2_g_per_km"], color="k", ls="--", lw=1.2)
            ax.annotate(f"weighted {c.weighted['co2_g_per_km']:.1f} g/km", (1.0, c.weighted["co2_g_per_km"]),
                        xycoords=("axes fraction", "data"), xytext=(4, 0), textcoords="offset points",
                        ha="left", va="center", fontsize=9)
        ax.set_ylabel("CO2 (g/km)")
        ax.set_ylim(0, max(max(vals), 1.0) * 1.25)
        ax.set_title("CO2 per phase")
        out["phases"] = _svg(fig)

    if steps is not None and len(steps):
        t = steps["time_s"].to_numpy()
        fig, ax = plt.subplots(figsize=(10, 3.4))
        if "phase" in steps and steps["phase"].notna().any():
            ph = steps["phase"].astype(str).to_numpy()
            start = 0
            for k in range(1, len(ph) + 1):
                if k == len(ph) or ph[k] != ph[start]:
                    col = _PHASE_COLOURS.get(ph[start])
                    if col:
                        ax.axvspan(t[start] - steps["step_duration_s"].iloc[start], t[k - 1], color=col, alpha=0.08, lw=0)
                        ax.text((t[start] + t[k - 1]) / 2, 1.0, ph[start], transform=ax.get_xaxis_transform(),
                                ha="center", va="bottom", fontsize=9, color=col)
                    start = k
        ax.plot(t, steps["target_speed_kmh"], color="#999", lw=2.2, label="target (cycle)")
        ax.plot(t, steps["speed_kmh"], color="#1f4e9c", lw=0.9, label="driven")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("speed (km/h)")
        ax.legend(loc="upper left", fontsize=9)
        ax.set_xlim(t[0] - 1, t[-1])
        out["speed"] = _svg(fig)

        frame = getattr(c, "cycle_frame", None)
        if frame is not None and "altitude_smoothed_m" in frame:
            rr = c.document["cycle"]["real_road"]
            fig, ax = plt.subplots(figsize=(10, 3.2))
            km = frame["distance_m"].to_numpy() / 1000
            ax.plot(km, frame["altitude_measured_m"], color="#bbb", lw=0.8, label="measured")
            ax.plot(km, frame["altitude_smoothed_m"], color="#1f4e9c", lw=1.6,
                    label=f"smoothed over {rr['altitude_smoothing_m']:g} m")
            ax.set_xlabel("distance (km)")
            ax.set_ylabel("altitude (m)")
            ax.legend(loc="best", fontsize=9)
            ax.set_title(f"Altitude: climb {rr['total_climb_measured_m']:.0f} m measured, "
                         f"{rr['total_climb_smoothed_m']:.0f} m smoothed")
            out["altitude"] = _svg(fig)

        # Engine operating points over the fuel map (brake-specific fuel consumption).
        eng = (c.vehicle_dict or {}).get("engine", {})
        fm, fl = eng.get("fuel_map", {}), eng.get("full_load_curve", {})
        fig, ax = plt.subplots(figsize=(8.5, 4.6))
        try:
            n = np.asarray(fm["speed_rpm"], float)
            tq = np.asarray(fm["torque_nm"], float)
            fuel = np.asarray(fm["fuel_g_per_h"], float)
            p_kw = tq * n * math.pi / 30 / 1000
            keep = p_kw > 5
            bsfc = fuel[keep] / p_kw[keep]
            tr = tri.Triangulation(n[keep], tq[keep])
            lo, hi = np.percentile(bsfc, 1), np.percentile(bsfc, 90)
            levels = np.arange(10 * np.floor(max(150, lo) / 10), 10 * np.ceil(min(450, hi) / 10) + 1, 10)
            cs = ax.tricontourf(tr, np.clip(bsfc, levels[0], levels[-1]), levels=levels, cmap="viridis_r", alpha=0.75)
            fig.colorbar(cs, ax=ax, label="BSFC (g/kWh)")
        except (KeyError, ValueError, RuntimeError):
            pass
        if "speed_rpm" in fl:
            ax.plot(fl["speed_rpm"], fl["full_load_torque_nm"], color="k", lw=1.8, label="full load", zorder=4)
            ax.plot(fl["speed_rpm"], fl["drag_torque_nm"], color="k", lw=1, ls=":", label="drag", zorder=4)
            top = max(fl["full_load_torque_nm"]) * 1.08
            ax.fill_between(fl["speed_rpm"], fl["full_load_torque_nm"], top, color="white", zorder=2)
            ax.set_ylim(min(fl["drag_torque_nm"]) * 1.2, top)
        ax.scatter(steps["engine_speed_rpm"], steps["engine_torque_nm"], s=5, color="#c0392b", alpha=0.45,
                   zorder=3, label="operating points (1 per step)")
        ax.set_xlabel("engine speed (rpm)")
        ax.set_ylabel("engine torque (Nm)")
        ax.legend(loc="lower right", fontsize=8)
        ax.set_title("Engine operating points over the fuel map")
        out["engine"] = _svg(fig)

        # Time in each gear.
        dt = steps["step_duration_s"].to_numpy()
        gear = steps["gear"].to_numpy()
        gears = np.arange(0, gear.max() + 1)
        share = np.array([dt[gear == g].sum() for g in gears])
        fig, ax = plt.subplots(figsize=(7.5, 3.0))
        ax.bar([("N" if g == 0 else str(g)) for g in gears], share, color="#4c72b0")
        for g, s in zip(gears, share):
            ax.annotate(f"{s:.0f} s", (g, s), ha="center", va="bottom", fontsize=8)
        ax.set_xlabel("gear (N: neutral / standstill)")
        ax.set_ylabel("time (s)")
        ax.set_title("Time in each gear")
        out["gears"] = _svg(fig)

    # Energy per component over the whole cycle.
    e = c.result.summary.get("energy_kwh", {})
    items = [(label, e.get(k, 0.0)) for k, label in _ENERGY_LABELS if abs(e.get(k, 0.0)) > 1e-6]
    if items:
        fig, ax = plt.subplots(figsize=(8, 0.35 * len(items) + 1.2))
        labels, vals = zip(*items)
        ax.barh(labels, vals, color=["#c44e52" if v < 0 else "#55a868" for v in vals])
        for k, v in enumerate(vals):
            ax.annotate(f" {v:.2f} kWh", (max(v, 0), k), va="center", fontsize=8)
        ax.invert_yaxis()
        ax.set_xlabel("energy over the cycle (kWh)")
        ax.set_title(f"Energy per component (engine output {e.get('engine', 0):.2f} kWh)")
        ax.set_xlim(min(0, min(vals)) * 1.1, max(vals) * 1.25)
        out["energy"] = _svg(fig)
    return out


def html_report(c) -> str:
    d = c.document
    w = c.weighted
    fs = c.factor_set
    ld = c.loading
    rl = d["road_loads"]
    diesel = d["vehicle"]["fuel"] == "diesel"
    weighted_run = bool(w.get("weights"))
    plots = _plots(c)
    title = "weighted CO2" if weighted_run else "whole-trip CO2"
    parts = [f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\">"
             "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; style-src 'unsafe-inline'; "
             "img-src data:\"><title>HES certificate: "
             f"{_e(d['vehicle']['name'])}</title><style>{_CSS}</style></head><body>"]
    parts.append(f"<h1>HES certification report</h1><p class=\"sub\">{_e(d['vehicle']['name'])} &middot; "
                 f"{_e(d['vehicle']['category'])}{(' (' + _e(d['vehicle']['bus_service']) + ')') if d['vehicle']['bus_service'] else ''}"
                 f" &middot; {_e(d['vehicle']['fuel'])} &middot; HES {_e(d['tool']['version'])}</p>")
    if d["cycle"]["synthetic_demonstration"]:
        parts.append("<div class=\"note\"><b>Demonstration cycle.</b> This run uses the embedded synthetic demonstration "
                     "cycle (urban, rural and motorway phases built to the published WHVC phase statistics). It is "
                     "<b>not the regulatory K-WHVC trace</b>: the weighted figure shows the method and is not a certified "
                     "value.</div>")
    if not weighted_run:
        parts.append(f"<div class=\"note\">{_e(w.get('note', ''))}</div>")
    econ = (f"{_num(w.get('fuel_economy_km_per_l'), '.3f')} km/L" if diesel else f"{_num(w.get('fuel_kg_per_100km'), '.2f')} kg/100 km")
    econ2 = (f"{_num(w.get('fuel_l_per_100km'), '.2f')} L/100 km" if diesel else f"{_num(w.get('fuel_nm3_per_100km'), '.2f')} Nm&sup3;/100 km")
    parts.append("<div class=\"headline\">"
                 f"<div class=\"figure\" id=\"weighted-co2\"><div class=\"label\">{title}</div>"
                 f"<div class=\"value\">{w['co2_g_per_km']:.2f} g/km</div></div>"
                 f"<div class=\"figure\"><div class=\"label\">{'weighted' if weighted_run else 'whole-trip'} fuel</div>"
                 f"<div class=\"value\">{econ}</div><div class=\"label\">{econ2}</div></div>"
                 f"<div class=\"figure\"><div class=\"label\">factors urban:rural:motorway</div>"
                 f"<div class=\"value\">{_e(fs.ratio()) if weighted_run else 'not applied'}</div>"
                 f"<div class=\"label\">{(_e(fs.source) + ': ' + _e(fs.label)) if weighted_run else 'no urban/rural/motorway phases'}"
                 "</div></div>"
                 "</div>")
    rows = [("Weighting factors", f"{_e(fs.ratio())} ({_e(fs.source)}, {_e(fs.label)}); why: {_e(fs.rule)}"
                                  + ("" if weighted_run else " &mdash; not applied: the log has no urban/rural/motorway phases")),
            ("Loading", f"{_e(ld['basis'])}; payload {ld['payload_kg']:.0f} kg of {ld['max_payload_kg']:.0f} kg"
                        f"{', %d passengers' % ld['passengers'] if ld['passengers'] else ''}; test mass {ld['test_mass_kg']:.0f} kg"),
            ("Road loads", f"{_e(rl['basis'])}; CdA {rl['cda_m2']:.4g} m&sup2; (crosswind correction "
                           f"{_e(rl['crosswind_correction'])}), rolling-resistance coefficient {rl['rolling_resistance_coefficient']:.5g}"),
            ("Cycle", f"{_e(d['cycle']['source'])}; phases from {_e(d['cycle']['phases_from'])}"),
            ("Model", f"{_e(d['options']['model'])}" + (f", options {_e(d['options']['model_options'])}" if d['options']['model_options'] else ""))]
    if "rolling_resistance" in rl:
        r = rl["rolling_resistance"]
        rows.append(("Eq. 22", f"F_R = (0.005125 m + 17.601) g at m = {r['mass_kg']:.0f} kg: {r['force_n']:.1f} N, "
                               f"coefficient {r['rolling_resistance_coefficient']:.6f}"))
    if "air_drag" in rl:
        r = rl["air_drag"]
        rows.append(("Eq. 23", f"A = {r['frontal_area_m2']:g} m&sup2;: CdA {r['cda_m2']:.4f} m&sup2;, "
                               f"{r['force_at_80_kmh_n']:.0f} N at 80 km/h (v in km/h, bracket in kgf)"))
    rr = d["cycle"].get("real_road")
    if rr:
        rows.append(("Real-road log", f"altitude from {_e(rr['altitude_from'])}, {_e(rr['filter'])}, window "
                                      f"{rr['altitude_smoothing_m']:g} m; climb {rr['total_climb_measured_m']:.1f} m measured, "
                                      f"{rr['total_climb_smoothed_m']:.1f} m smoothed"))
    parts.append("<h2>Summary</h2><table>" + "".join(f"<tr><th>{k}</th><td>{v}</td></tr>" for k, v in rows) + "</table>")

    fuel_head = "fuel L/100 km" if diesel else "fuel kg/100 km"
    prow = []
    for p in _PHASES:
        if p not in c.phases:
            continue
        s = c.phases[p]
        fuel = s["fuel_l_per_100km"] if diesel else s["fuel_kg_per_100km"]
        prow.append(f"<tr><td>{p}</td><td class=\"num\">{s['weight']:g}</td><td class=\"num\">{s['duration_s']:.0f}</td>"
                    f"<td class=\"num\">{s['distance_km']:.3f}</td><td class=\"num\">{s['mean_speed_kmh']:.1f}</td>"
                    f"<td class=\"num\">{s['co2_g_per_km']:.2f}</td><td class=\"num\">{_num(fuel, '.2f')}</td></tr>")
    if weighted_run:
        used = [p for p in _PHASES if p in c.phases]
        formula = " + ".join(f"{fs.weights()[p]:g} &times; {c.phases[p]['co2_g_per_km']:.2f}" for p in used)
        total = sum(fs.weights()[p] for p in used)
        wfuel = w["fuel_l_per_100km"] if diesel else w["fuel_kg_per_100km"]
        prow.append(f"<tr><th>weighted</th><th class=\"num\">{total:g}</th><th></th><th></th><th></th>"
                    f"<th class=\"num\">{w['co2_g_per_km']:.2f}</th><th class=\"num\">{_num(wfuel, '.2f')}</th></tr>")
    if prow:
        parts.append("<h2>Per phase</h2><table><tr><th>phase</th><th>weight</th><th>duration (s)</th><th>distance (km)</th>"
                     f"<th>mean speed (km/h)</th><th>CO2 (g/km)</th><th>{fuel_head}</th></tr>" + "".join(prow) + "</table>")
    if weighted_run:
        parts.append(f"<p>Weighted CO2 = ({formula}) / {total:g} = <b>{w['co2_g_per_km']:.2f} g/km</b>.</p>")
    for key, heading in (("phases", "CO2 per phase"), ("speed", "Speed: target and driven"),
                         ("altitude", "Real-road altitude: measured and smoothed"),
                         ("engine", "Engine operating points over the fuel map"), ("gears", "Time in each gear"),
                         ("energy", "Energy per component")):
        if key in plots:
            parts.append(f"<h2>{heading}</h2><div class=\"plot\" id=\"plot-{key}\">{plots[key]}</div>")
    if not plots:
        parts.append("<p>(Plots need matplotlib and the per-step table; not available for this run.)</p>")
    parts.append("<h2>Inputs</h2><table><tr><th>role</th><th>source</th><th>SHA-256</th></tr>" +
                 "".join(f"<tr><td>{_e(i['role'])}</td><td>{_e(i['source'])}</td><td class=\"mono\">{_e(i['sha256'])}</td></tr>"
                         for i in d["inputs"]) + "</table>")
    parts.append(f"<footer>Written by HES {_e(d['tool']['version'])} (hes certify). Method: {_e(d['method'])}. "
                 "All figures are also in certificate.json.</footer></body></html>\n")
    return "".join(parts)
