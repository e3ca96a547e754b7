"""`hes certify`: the certification run from the shell (registered by hes/cli.py)."""
from __future__ import annotations

import sys

from .. import _core, cycles as _cycles, road_loads as _road_loads

_PHASES = ("urban", "rural", "motorway")


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "certify", help="certification run: K-WHVC phases weighted with the Table 2 factors of the vehicle type",
        description="Certifies a vehicle: simulates it at the standard loading (half the maximum payload) over the "
                    "urban, rural and motorway phases of the cycle and weights the per-phase CO2 with the Table 2 "
                    "factors of its type. With no arguments: the embedded default truck on the embedded synthetic "
                    "demonstration cycle (not the regulatory K-WHVC trace).")
    p.add_argument("vehicle", nargs="?", default=None, help="vehicle file (JSON); default: the embedded generic 6.3 l truck")
    p.add_argument("--cycle", default=None, help="cycle file (CSV) with the phases urban, rural, motorway; default: the "
                                                 "embedded synthetic demonstration cycle (not the K-WHVC trace)")
    p.add_argument("--out", default="", help="directory for certificate.json, report.html, summary.json, steps.csv")
    p.add_argument("--factors", default=None, metavar="U:R:M|TABLE2_NAME",
                   help="weighting factors over those of the vehicle type, e.g. 1:3:6 or truck_over_25t")
    p.add_argument("--payload-fraction", default=None, help="payload as a fraction of the maximum (standard 0.5)")
    # A float, so that 2.5 or 1e9 reach the one loading rule (hes::check_loading) with its message.
    p.add_argument("--passengers", default=None, help="passengers at 65 kg each beyond the payload (standard 0)")
    p.add_argument("--road-loads", default="measured", choices=_road_loads.CHOICES,
                   help="measured (the file's CdA and RRC) or the paper's approximations eq22 (rolling), eq23 (air drag)")
    p.add_argument("--phase-boundaries", nargs=2, type=float, default=None, metavar=("T1", "T2"),
                   help="phases by time: urban [t0,T1), rural [T1,T2), motorway [T2,end] (s)")
    p.add_argument("--real-road", action="store_true",
                   help="the cycle is a measured log (speed + altitude or grade): smooth the altitude over distance; "
                        "the three phases become optional")
    p.add_argument("--altitude-smoothing-m", type=float, default=_cycles.DEFAULT_ALTITUDE_SMOOTHING_M,
                   help=f"window of the altitude filter for --real-road (m, default {_cycles.DEFAULT_ALTITUDE_SMOOTHING_M:g})")
    p.add_argument("--model", default="paper", help="model preset: paper (default) or vecto")
    p.add_argument("--option", action="append", default=[], metavar="KEY=VALUE", help="model option over the preset (repeatable)")
    p.add_argument("--quiet", action="store_true", help="do not print the certificate summary")
    p.add_argument("--strict", action="store_true",
                   help="treat warnings (suspicious but valid input, docs/robustness.md) as errors: exit 2, nothing written")


def _fmt(x, spec):
    return "-" if x is None else format(x, spec)


def certificate_text(c) -> str:
    d = c.document
    w = c.weighted
    fs = c.factor_set
    lines = [f"HES {d['tool']['version']} certification run  ({d['vehicle']['fuel']})"]
    veh, cyc = d["inputs"][0], d["inputs"][1]
    lines.append(f"  vehicle   {d['vehicle']['name'] or veh['source']}")
    lines.append(f"            {veh['source']}  sha256 {veh['sha256'][:16]}...")
    lines.append(f"  cycle     {cyc['source']}  sha256 {cyc['sha256'][:16]}...  phases from {d['cycle']['phases_from']}")
    if d["cycle"]["synthetic_demonstration"]:
        lines.append("            NOTE: a synthetic demonstration cycle, NOT the regulatory K-WHVC trace; the figure below")
        lines.append("            shows the method and is not a certified value (pass the official trace with --cycle)")
    rr = d["cycle"].get("real_road")
    if rr:
        lines.append(f"            real-road log: altitude from {rr['altitude_from']}, smoothed over "
                     f"{rr['altitude_smoothing_m']:g} m; climb {rr['total_climb_measured_m']:.1f} m measured -> "
                     f"{rr['total_climb_smoothed_m']:.1f} m smoothed; steepest grade "
                     f"{rr['max_abs_grade_measured_percent']:.1f} % -> {rr['max_abs_grade_smoothed_percent']:.1f} %")
    src = "Table 2" if fs.source == "Table 2" else "user"
    lines.append(f"  factors   {fs.ratio()} (urban:rural:motorway), {src}: {fs.label}")
    lines.append(f"            why: {fs.rule}")
    t2 = d.get("table2_factor_set")
    if fs.source != "Table 2" and t2:
        lines.append(f"            (Table 2 would give {t2['ratio']} for this vehicle: {t2['rule']})")
    ld = c.loading
    lines.append(f"  loading   {ld['basis']}")
    lines.append(f"            payload {ld['payload_kg']:.0f} kg of {ld['max_payload_kg']:.0f} kg"
                 f"{', %d passengers' % ld['passengers'] if ld['passengers'] else ''}; test mass {ld['test_mass_kg']:.0f} kg")
    rl = d["road_loads"]
    lines.append(f"  road loads {rl['basis']}")
    lines.append(f"            CdA {rl['cda_m2']:.4g} m2 (crosswind correction {rl['crosswind_correction']}), "
                 f"rolling-resistance coefficient {rl['rolling_resistance_coefficient']:.5g}")
    for term in ("rolling_resistance", "air_drag"):
        if term in rl:
            r = rl[term]
            if term == "rolling_resistance":
                lines.append(f"            eq. 22 at {r['mass_kg']:.0f} kg: F_R {r['force_n']:.1f} N, i.e. RRC "
                             f"{r['rolling_resistance_coefficient']:.6f}")
            else:
                lines.append(f"            eq. 23 with A {r['frontal_area_m2']:g} m2: CdA {r['cda_m2']:.4f} m2, "
                             f"{r['force_at_80_kmh_n']:.0f} N at 80 km/h")
    diesel = d["vehicle"]["fuel"] == "diesel"
    lines.append("  phase       weight  distance   mean speed   CO2 g/km   " + ("fuel L/100km" if diesel else "fuel kg/100km"))
    for p in _PHASES:
        if p in c.phases:
            s = c.phases[p]
            fuel = s["fuel_l_per_100km"] if diesel else s["fuel_kg_per_100km"]
            lines.append(f"  {p:<10} {s['weight']:>6g}  {s['distance_km']:7.3f} km  {s['mean_speed_kmh']:6.1f} km/h  "
                         f"{s['co2_g_per_km']:9.2f}   {_fmt(fuel, '9.2f')}")
    if w.get("weights"):
        used = [p for p in _PHASES if p in c.phases]
        terms = " + ".join(f"{fs.weights()[p]:g} x {c.phases[p]['co2_g_per_km']:.2f}" for p in used)
        total = sum(fs.weights()[p] for p in used)
        lines.append(f"  weighted CO2   {w['co2_g_per_km']:.2f} g/km  = ({terms}) / {total:g}")
        label = "weighted fuel"
    else:
        lines.append(f"  whole-trip CO2 {w['co2_g_per_km']:.2f} g/km  ({w['note']})")
        label = "whole-trip fuel"
    if diesel:
        lines.append(f"  {label}  {_fmt(w['fuel_economy_km_per_l'], '.3f')} km/L  ({_fmt(w['fuel_l_per_100km'], '.2f')} L/100 km)")
    else:
        lines.append(f"  {label}  {_fmt(w['fuel_kg_per_100km'], '.2f')} kg/100 km  ({_fmt(w['fuel_nm3_per_100km'], '.2f')} "
                     f"Nm3/100 km, {_fmt(w['fuel_economy_km_per_nm3'], '.3f')} km/Nm3)")
    return "\n".join(lines) + "\n"


def main(args) -> int:
    from . import certify

    from ..cli import option_number  # the number rule of hes run and hes_cli

    args.payload_fraction = option_number(args.payload_fraction, "payload_fraction")
    args.passengers = option_number(args.passengers, "passengers")
    _core.check_loading(args.payload_fraction, args.passengers)  # before any file is read, as hes run
    options = {}
    for kv in args.option:
        key, eq, value = kv.partition("=")
        if not eq:
            _core.raise_input_error("option", f'must be KEY=VALUE, got "{kv}"')
        options[key] = value
    c = certify(args.vehicle, args.cycle, factors=args.factors, payload_fraction=args.payload_fraction,
                passengers=args.passengers, road_loads=args.road_loads,
                phase_boundaries_s=tuple(args.phase_boundaries) if args.phase_boundaries else None,
                model=args.model, model_options=options, real_road=args.real_road,
                altitude_smoothing_m=args.altitude_smoothing_m, strict=args.strict)
    from ..cli import report_warnings

    report_warnings(c.result.warnings)
    if args.out:
        paths = c.write(args.out)
    if not args.quiet:
        sys.stdout.write(certificate_text(c))
        if args.out:
            sys.stdout.write("  wrote " + ", ".join(paths) + " (+ summary.json, steps.csv)\n")
    return 0
