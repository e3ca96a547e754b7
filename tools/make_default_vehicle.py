#!/usr/bin/env python3
"""Build HES's embedded default vehicle and write vehicles/generic_medium_truck_6p3l.json.

The vehicle is a *generic, illustrative* Korean-market medium-duty rigid truck with a 6.3 l,
280 PS diesel, the class of cases 2, 3, 6 and 7 of the HES paper's Table 1 (test weights
7,800-9,200 kg). It is not a certified product. Every number below is a named constant with
its source or reasoning; docs/default-vehicle.md explains them in full.

Sources used for levels (no third-party data file is copied; all curves and maps are generated
here from simple physical models):
  * the HES paper (../shared/seeds/000_0288a6bd9870a15c.txt), sections 2.2-2.4, Table 1;
  * VECTO 3.0.1 example data and declaration tables, as summarised in
    ../shared/docs/vecto-model-notes.md (loss-map levels, aux powers, inertia formula);
  * general engineering knowledge of turbocharged heavy-duty diesels and truck drivelines.

The script is deterministic (no randomness, fixed grids, fixed rounding). Run it from anywhere:
    python3 tools/make_default_vehicle.py
It checks all structural invariants of the file with assertions and prints a sanity summary.
"""

import json
import math
from pathlib import Path

import numpy as np

OUTPUT = Path(__file__).resolve().parent.parent / "vehicles" / "generic_medium_truck_6p3l.json"

RPM_TO_RAD_S = 2.0 * math.pi / 60.0
G = 9.81                     # m/s^2, as in VECTO (Physics.cs) and the paper
AIR_DENSITY = 1.188          # kg/m^3, the paper's constant (sec. 2.2.1) = VECTO's value
PS_TO_W = 735.49875          # metric horsepower

# --------------------------------------------------------------------------------------------
# Vehicle
# --------------------------------------------------------------------------------------------
# Korean "5-ton class" cargo truck: the paper (sec. 2.4.2) calls trucks with 1-5 t payload
# medium-duty. 5,000 kg max payload keeps it in that class (K-WHVC weights 2:4:4, Table 2).
MAX_PAYLOAD_KG = 5000.0
# Curb mass with cargo body and driver-ready fluids, chosen so that the paper's standard load
# (50 % payload, sec. 2.2.1) gives 5,800 + 2,500 = 8,300 kg: Table 1 case 6 and the middle of
# the 7,800-9,200 kg range of cases 2, 3, 6, 7 (their mean is 8,375 kg). GVW = 10.8 t.
CURB_MASS_KG = 5800.0
PAYLOAD_FRACTION = 0.5       # the paper's certification loading (sec. 2.2.1)
PASSENGERS = 0               # trucks: no passengers (the paper's 65 kg/passenger is for buses)

# Air drag area: box body, frontal area ~2.49 m (legal width 2.5 m) x ~3.35 m = 8.3 m^2 with
# Cd ~0.60 -> 5.0 m^2. Cross-checks: VECTO's 12 t rigid example CdA0 = 5.28 m^2 (a bigger
# truck); the paper's Japanese approximation eq. (23), converted to SI (F in kgf, v in km/h),
# gives CdA = 0.5617*A - 0.135 = 4.5 m^2 for A = 8.3 m^2. 5.0 m^2 lies between the two.
CDA_M2 = 5.0

# Rolling resistance: 8.0 kg/t. VECTO's 12 t example (ISO 28580 RRC 0.0083/0.0094 kg/kg,
# 19.5" tyres) gives an effective 0.0090-0.0095 after VECTO's load correction; the paper's
# eq. (22) gives 0.005125 + 17.601/m = 0.0073 at 8,300 kg. 17.5" regional tyres of this class
# are typically 7-9 kg/t (EU label classes D-F for C3 tyres); 0.0080 is the middle.
ROLLING_RESISTANCE_COEFFICIENT = 0.0080

# Tyre 235/75 R17.5 (a common size for 5-ton class rigids), twin rear tyres, 6 wheels on a 4x2.
# Free diameter from the size code: rim 17.5 in * 25.4 + 2 * 0.75 * 235 mm = 797 mm.
TYRE_WIDTH_MM, TYRE_ASPECT, RIM_DIAMETER_IN = 235.0, 0.75, 17.5
TYRE_FREE_RADIUS_M = (RIM_DIAMETER_IN * 25.4 + 2.0 * TYRE_ASPECT * TYRE_WIDTH_MM) / 2000.0
# The paper's eq. (5): r_eff = r_w * 3/pi (0.955 r_w). (VECTO would give d*3.05/(2*pi) = 0.387 m.)
TYRE_DYNAMIC_RADIUS_M = TYRE_FREE_RADIUS_M * 3.0 / math.pi
# Inertia per wheel (tyre + rim) 4.5 kg m^2 for 235/75 R17.5: the figure VECTO's declaration
# wheel table gives for this size; consistent with ~60 kg tyre+rim and ~0.27 m radius of gyration.
WHEEL_COUNT = 6
WHEEL_INERTIA_EACH_KGM2 = 4.5
WHEELS_INERTIA_KGM2 = WHEEL_COUNT * WHEEL_INERTIA_EACH_KGM2

# --------------------------------------------------------------------------------------------
# Engine: 6.3 l, 280 PS at 2500 rpm, ~110 kgf m peak torque (the usual figures of this class)
# --------------------------------------------------------------------------------------------
DISPLACEMENT_CM3 = 6300.0
DISPLACEMENT_L = DISPLACEMENT_CM3 / 1000.0
IDLE_SPEED_RPM = 600.0       # typical warm idle of HD diesels (VECTO 12 t example: 600 rpm)
# Engine + clutch inertia by VECTO's declaration formula 1.3 (clutch) + 0.41 + 0.27*V[l]
# (the paper's Supplementary Table A.5 is not available to us).
ENGINE_INERTIA_KGM2 = 1.3 + 0.41 + 0.27 * DISPLACEMENT_L
RATED_POWER_W = 280.0 * PS_TO_W          # 280 PS = 205.94 kW
RATED_SPEED_RPM = 2500.0
PEAK_TORQUE_NM = 1080.0                  # ~110 kgf m
PEAK_TORQUE_FROM_RPM = 1200.0            # flat torque plateau, typical of a VGT/wastegate
PEAK_TORQUE_TO_RPM = 1600.0              # turbo diesel of this class
FULL_LOAD_AT_IDLE_NM = 600.0             # ~56 % of peak at idle: boost-limited (VECTO 12 t: 65 %)
MAX_SPEED_RPM = 2800.0                   # governor high idle, 12 % above rated: T_full = 0 here
CURVE_STEP_RPM = 100.0                   # grid of the full-load curve and of the fuel map rows

# Motoring (drag) torque from a friction-MEP model, FMEP = a + b*n + c*n^2 (n in 1000 rpm),
# T = -FMEP*V/(4*pi). Gives -44 Nm at idle, -126 Nm at 2800 rpm: the VECTO 7.7 l example's
# drag levels (-44...-149 Nm) scaled by displacement.
FMEP_BAR = (0.60, 0.40, 0.10)


def full_load_torque_nm(n_rpm):
    """Full-load torque: quadratic turbo build-up to the plateau, then a power curve rising
    parabolically to its maximum exactly at rated speed, then a linear governor droop."""
    n = np.asarray(n_rpm, dtype=float)
    build_up = PEAK_TORQUE_NM - (PEAK_TORQUE_NM - FULL_LOAD_AT_IDLE_NM) * (
        (PEAK_TORQUE_FROM_RPM - n) / (PEAK_TORQUE_FROM_RPM - IDLE_SPEED_RPM)) ** 2
    power_at_plateau_end = PEAK_TORQUE_NM * PEAK_TORQUE_TO_RPM * RPM_TO_RAD_S
    power = RATED_POWER_W - (RATED_POWER_W - power_at_plateau_end) * (
        (RATED_SPEED_RPM - n) / (RATED_SPEED_RPM - PEAK_TORQUE_TO_RPM)) ** 2
    falling = power / (np.maximum(n, 1.0) * RPM_TO_RAD_S)
    rated_torque = RATED_POWER_W / (RATED_SPEED_RPM * RPM_TO_RAD_S)
    droop = rated_torque * (MAX_SPEED_RPM - n) / (MAX_SPEED_RPM - RATED_SPEED_RPM)
    return np.select(
        [n < PEAK_TORQUE_FROM_RPM, n <= PEAK_TORQUE_TO_RPM, n <= RATED_SPEED_RPM],
        [build_up, PEAK_TORQUE_NM, falling], np.maximum(droop, 0.0))


def drag_torque_nm(n_rpm):
    k = np.asarray(n_rpm, dtype=float) / 1000.0
    fmep_pa = (FMEP_BAR[0] + FMEP_BAR[1] * k + FMEP_BAR[2] * k ** 2) * 1e5
    return -fmep_pa * DISPLACEMENT_CM3 * 1e-6 / (4.0 * math.pi)


# Fuel map: Willans-line model with an efficiency island.
#   fuel power = omega * (T - T_drag) / eta_i(n, load)
# T - T_drag is the indicated torque (brake torque + friction/pumping), so fuel is exactly 0 on
# the drag curve and positive at zero brake torque (the engine must overcome its friction).
# eta_i (indicated efficiency) peaks at 1550 rpm / 65 % load and falls off quadratically:
# at low speed (heat losses, low boost), high speed (longer combustion in crank angle, pumping),
# (more steeply below the island than above it), low load (ignition delay, poorer combustion) and near full load (rich, NOx-driven retarded
# injection). Together with the friction term this gives the usual BSFC island.
DIESEL_LHV_J_PER_G = 42800.0             # EN 590 diesel, ~42.8 MJ/kg
PEAK_INDICATED_EFFICIENCY = 0.464        # tuned so that the best BSFC is ~197 g/kWh
ISLAND_SPEED_RPM = 1550.0
ISLAND_LOAD = 0.65                       # of full-load torque; friction moves the BSFC optimum higher
LOW_SPEED_PENALTY = 0.12                 # relative eta_i loss per (1000 rpm)^2 below the island
HIGH_SPEED_PENALTY = 0.05                # relative eta_i loss per (1000 rpm)^2 above the island
LOW_LOAD_PENALTY = 0.16                  # relative eta_i loss per (load below island)^2
HIGH_LOAD_PENALTY = 0.35                 # relative eta_i loss per (load above island)^2
FUEL_MAP_TORQUE_STEP_NM = 100.0
FULL_LOAD_MARGIN = 0.01                  # map reaches 1 % (at least 10 Nm) above full load
FULL_LOAD_MARGIN_MIN_NM = 10.0
MIN_TORQUE_GAP_NM = 20.0                 # drop grid points this close to the curve points


def indicated_efficiency(n_rpm, load):
    x = (np.asarray(n_rpm, dtype=float) - ISLAND_SPEED_RPM) / 1000.0
    l = np.clip(load, 0.0, 1.2)
    load_term = np.where(l < ISLAND_LOAD, LOW_LOAD_PENALTY * (ISLAND_LOAD - l) ** 2,
                         HIGH_LOAD_PENALTY * (l - ISLAND_LOAD) ** 2)
    speed_term = np.where(x < 0.0, LOW_SPEED_PENALTY, HIGH_SPEED_PENALTY) * x ** 2
    return PEAK_INDICATED_EFFICIENCY * (1.0 - speed_term) * (1.0 - load_term)


def fuel_g_per_h(n_rpm, torque_nm):
    n = np.asarray(n_rpm, dtype=float)
    t = np.asarray(torque_nm, dtype=float)
    t_full = full_load_torque_nm(n)
    load = t / np.maximum(t_full, PEAK_TORQUE_NM * 0.1)   # avoid /0 on the governor line
    indicated_power = n * RPM_TO_RAD_S * np.maximum(t - drag_torque_nm(n), 0.0)
    return indicated_power / indicated_efficiency(n, load) / DIESEL_LHV_J_PER_G * 3600.0


def bsfc_g_per_kwh(n_rpm, torque_nm):
    return fuel_g_per_h(n_rpm, torque_nm) / (n_rpm * RPM_TO_RAD_S * torque_nm / 1000.0)


# WHTC correction factors (dimensionless, applied per cycle phase). Without an engine test we
# take the VECTO 12 t example engine's factors (7.7 l, the nearest class): 0.99/0.99/1.01.
WHTC_CORRECTION = {"urban": 0.99, "rural": 0.99, "motorway": 1.01}

# --------------------------------------------------------------------------------------------
# Gearbox: 6-speed manual with overdrive top gear, typical of 5-ton class rigids
# --------------------------------------------------------------------------------------------
# Spread 6.60/0.79 = 8.4 (typical 6-speed truck boxes: 7.5-9); progressive steps 1.73, 1.67,
# 1.56, 1.46, 1.27. Same pattern as VECTO's 12 t example (6.75 ... 0.78) and ZF 6S-class boxes.
GEAR_RATIOS = (6.60, 3.81, 2.28, 1.46, 1.00, 0.79)
DIRECT_GEAR_RATIO = 1.00
# Loss = T0 + c_n*n + c_T*|T_in| at the gearbox input (VECTO .vtlm convention, loss >= 0).
# Indirect gears: two meshes (~1 % each) -> 2.0 % of torque; direct gear: bearings only, 0.5 %.
# Speed-dependent drag (churning, seals): 2.5 Nm + 0.002 Nm/rpm (8.1 Nm at 2800 rpm). Levels
# follow VECTO's 12 t example maps (~3.1 + 0.002 n + 1.7 % indirect, 4.6 ‰ direct).
GEAR_LOSS_CONSTANT_NM = {"indirect": 2.5, "direct": 1.8}
GEAR_LOSS_PER_RPM_NM = 0.002
GEAR_LOSS_TORQUE_FRACTION = {"indirect": 0.020, "direct": 0.005}
GEAR_MAP_SPEEDS_RPM = np.arange(0.0, 3000.1, 200.0)            # 0 ... above 2800 rpm
GEAR_MAP_TORQUES_NM = np.arange(-400.0, 1600.1, 200.0)         # below -126 ... above 1080 Nm
TORQUE_RESERVE = 0.2                     # the paper's HES defaults (sec. 2.2.2.4) / VECTO's 20 %
SKIP_GEAR_TORQUE_RESERVE = 0.35
SHIFT_DELAY_S = 2.0                      # the paper: 2 s after the last shift

# --------------------------------------------------------------------------------------------
# Final drive (single-reduction hypoid axle)
# --------------------------------------------------------------------------------------------
# 3.70 puts 80 km/h in 6th at ~1,630 rpm and 90 km/h (Korean HDV limiter) at ~1,830 rpm, near
# the BSFC island; 1st gear gives 24.4 overall (3.5 km/h at idle, ample start gradeability).
FINAL_DRIVE_RATIO = 3.70
# Loss = 8 Nm + 1.5 % of |T_in| (VECTO's axle form and VECTO's 1.5 %; VECTO's generic constant
# of 40 Nm is used for 12-40 t axles alike; a smaller medium-duty axle gets 8 Nm: ~1.7 kW of
# spin loss at 80 km/h, ~95 % efficiency at 80 km/h cruise and ~97.5 % at high load).
AXLE_LOSS_CONSTANT_NM = 8.0
AXLE_LOSS_TORQUE_FRACTION = 0.015
AXLE_MAP_SPEEDS_RPM = np.arange(0.0, 4000.1, 500.0)           # > 2800/0.79 = 3544 rpm
AXLE_MAP_TORQUES_NM = np.arange(-2000.0, 8000.1, 500.0)       # > 1080*6.60 = 7128 Nm

# --------------------------------------------------------------------------------------------
# Auxiliaries: constant mechanical power, VECTO declaration totals for a class-2 rigid truck
# (4x2, GVW 10-12 t; ours is 10.8 t) on Regional Delivery (the closest mission to the K-WHVC
# 2:4:4 urban/rural/motorway mix), with default technologies.
# --------------------------------------------------------------------------------------------
AUX_FAN_W = 671.0              # crankshaft-mounted, electronically controlled visco clutch, RD
AUX_STEERING_PUMP_W = 130.0 + 160.0 + 30.0   # class 2 RD shares U/F/B, fixed displacement (x1)
AUX_HVAC_W = 200.0             # class 2 RD
AUX_ELECTRIC_W = 1055.0 / 0.7  # RD baseline electric load / alternator efficiency 0.7
AUX_PNEUMATIC_W = 1280.0       # class 2 RD
AUX_POWER_W = round(AUX_FAN_W + AUX_STEERING_PUMP_W + AUX_HVAC_W + AUX_ELECTRIC_W
                    + AUX_PNEUMATIC_W)


# --------------------------------------------------------------------------------------------
# Builders
# --------------------------------------------------------------------------------------------
def r(x, digits):
    return [round(float(v), digits) for v in np.atleast_1d(x)]


def curve_speeds_rpm():
    return np.arange(IDLE_SPEED_RPM, MAX_SPEED_RPM + 0.1, CURVE_STEP_RPM)


def build_full_load_curve():
    n = curve_speeds_rpm()
    return {"speed_rpm": r(n, 0), "full_load_torque_nm": r(full_load_torque_nm(n), 1),
            "drag_torque_nm": r(drag_torque_nm(n), 1)}


def fuel_map_row_torques(t_drag, t_full):
    """Drag torque, 0, every 100 Nm, the full-load torque and a point just above it."""
    top = max(t_full * (1 + FULL_LOAD_MARGIN), t_full + FULL_LOAD_MARGIN_MIN_NM)
    top = math.ceil(top * 10.0 - 1e-6) / 10.0            # round *up* so the margin survives
    grid = np.arange(0.0, t_full, FUEL_MAP_TORQUE_STEP_NM)
    grid = [t for t in grid if t_full - t >= MIN_TORQUE_GAP_NM or t == 0.0]
    return sorted({round(t_drag, 1), *[round(t, 1) for t in grid], round(t_full, 1), top})


def build_fuel_map(curve):
    speeds, torques, fuels = [], [], []
    for n, t_full, t_drag in zip(curve["speed_rpm"], curve["full_load_torque_nm"],
                                 curve["drag_torque_nm"]):
        for t in fuel_map_row_torques(t_drag, t_full):
            # the stored drag torque is rounded to 0.1 Nm: force exactly 0 fuel on it
            f = 0.0 if t <= t_drag else float(fuel_g_per_h(n, t))
            speeds.append(n)
            torques.append(t)
            fuels.append(round(f, 1))
    return {"speed_rpm": speeds, "torque_nm": torques, "fuel_g_per_h": fuels}


def build_loss_map(speeds, torques, loss_fn):
    nn, tt = np.meshgrid(speeds, torques, indexing="ij")   # rows by speed, torque inside
    loss = loss_fn(nn, tt)
    return {"input_speed_rpm": r(nn.ravel(), 0), "input_torque_nm": r(tt.ravel(), 1),
            "torque_loss_nm": r(loss.ravel(), 3)}


def gear_loss(kind):
    return lambda n, t: (GEAR_LOSS_CONSTANT_NM[kind] + GEAR_LOSS_PER_RPM_NM * n
                         + GEAR_LOSS_TORQUE_FRACTION[kind] * np.abs(t))


def axle_loss(n, t):
    return AXLE_LOSS_CONSTANT_NM + AXLE_LOSS_TORQUE_FRACTION * np.abs(t) + 0.0 * n


def build_vehicle():
    curve = build_full_load_curve()
    gears = []
    for ratio in GEAR_RATIOS:
        kind = "direct" if ratio == DIRECT_GEAR_RATIO else "indirect"
        gears.append({"ratio": ratio, "loss_map": build_loss_map(
            GEAR_MAP_SPEEDS_RPM, GEAR_MAP_TORQUES_NM, gear_loss(kind))})
    return {
        "format": "hes-vehicle", "format_version": 1,
        "name": "Generic medium-duty rigid truck, 6.3 l 280 PS diesel",
        "description": ("Generic, documented Korean-market 5-ton class 4x2 rigid truck with a "
                        "6.3 l, 280 PS (206 kW) diesel and a 6-speed manual gearbox, built by "
                        "tools/make_default_vehicle.py from simple physical models. It is an "
                        "illustrative vehicle, not a certified product; see "
                        "docs/default-vehicle.md."),
        "vehicle": {
            "category": "rigid_truck",
            "curb_mass_kg": CURB_MASS_KG, "max_payload_kg": MAX_PAYLOAD_KG,
            "payload_fraction": PAYLOAD_FRACTION, "passengers": PASSENGERS,
            "cda_m2": CDA_M2, "rolling_resistance_coefficient": ROLLING_RESISTANCE_COEFFICIENT,
            "tyre_free_radius_m": round(TYRE_FREE_RADIUS_M, 4),
            "tyre_dynamic_radius_m": round(TYRE_DYNAMIC_RADIUS_M, 4),
            "wheels_inertia_kgm2": round(WHEELS_INERTIA_KGM2, 2),
        },
        "engine": {
            "fuel": "diesel", "displacement_cm3": DISPLACEMENT_CM3,
            "idle_speed_rpm": IDLE_SPEED_RPM, "inertia_kgm2": round(ENGINE_INERTIA_KGM2, 3),
            "full_load_curve": curve,
            "fuel_map": build_fuel_map(curve),
            "whtc_correction": WHTC_CORRECTION,
        },
        "gearbox": {"gears": gears, "torque_reserve": TORQUE_RESERVE,
                    "skip_gear_torque_reserve": SKIP_GEAR_TORQUE_RESERVE,
                    "shift_delay_s": SHIFT_DELAY_S},
        "final_drive": {"ratio": FINAL_DRIVE_RATIO, "loss_map": build_loss_map(
            AXLE_MAP_SPEEDS_RPM, AXLE_MAP_TORQUES_NM, axle_loss)},
        "retarder": {"type": "none"},    # 5-ton class: exhaust brake only, no hydrodynamic retarder
        "auxiliaries": {"power_w": AUX_POWER_W},
    }


# --------------------------------------------------------------------------------------------
# Checks and output
# --------------------------------------------------------------------------------------------
def rows(speeds, *columns):
    """Group flat triplets into rows of equal speed; assert rows are sorted by speed."""
    speeds = list(speeds)
    starts = [0] + [i for i in range(1, len(speeds)) if speeds[i] != speeds[i - 1]]
    ends = starts[1:] + [len(speeds)]
    row_speeds = [speeds[s] for s in starts]
    assert row_speeds == sorted(row_speeds) and len(set(row_speeds)) == len(row_speeds)
    return [(speeds[s], *[np.array(c[s:e]) for c in columns]) for s, e in zip(starts, ends)]


def check(vehicle):
    eng = vehicle["engine"]
    fld = eng["full_load_curve"]
    n_fld = np.array(fld["speed_rpm"])
    assert np.all(np.diff(n_fld) > 0) and n_fld[0] == eng["idle_speed_rpm"]
    assert np.all(np.array(fld["drag_torque_nm"]) < 0)
    assert np.all(np.diff(fld["drag_torque_nm"]) < 0)      # magnitude grows with speed
    fmap = eng["fuel_map"]
    map_rows = rows(fmap["speed_rpm"], fmap["torque_nm"], fmap["fuel_g_per_h"])
    assert [row[0] for row in map_rows] == list(n_fld)
    for (n, t, f), t_full, t_drag in zip(map_rows, fld["full_load_torque_nm"],
                                         fld["drag_torque_nm"]):
        assert np.all(np.diff(t) > 0) and np.all(np.diff(f) > 0)   # fuel rises with torque
        assert t[0] == t_drag and f[0] == 0.0
        assert t[-1] >= t_full * 1.01 - 1e-9 and t[-1] > t_full
        assert f[t == 0.0][0] > 0.0                                  # friction at zero torque
    max_engine_torque = max(fld["full_load_torque_nm"])
    max_drag = -min(fld["drag_torque_nm"])
    maps = [(g["loss_map"], 1.0) for g in vehicle["gearbox"]["gears"]]
    maps.append((vehicle["final_drive"]["loss_map"], max(g["ratio"] for g in vehicle["gearbox"]["gears"])))
    min_ratio = min(g["ratio"] for g in vehicle["gearbox"]["gears"])
    for m, torque_scale in maps:
        map_rows = rows(m["input_speed_rpm"], m["input_torque_nm"], m["torque_loss_nm"])
        max_speed = MAX_SPEED_RPM / (min_ratio if torque_scale > 1 else 1.0)
        assert map_rows[0][0] == 0.0 and map_rows[-1][0] > max_speed
        for _, t, loss in map_rows:
            assert np.all(np.diff(t) > 0) and np.all(loss >= 0)
            assert np.all(np.diff(t - loss) > 0)                     # invertible loss map
            assert t[0] < -max_drag * torque_scale and t[-1] > max_engine_torque * torque_scale


def summary(vehicle):
    fld = vehicle["engine"]["full_load_curve"]
    n_fine = np.arange(IDLE_SPEED_RPM, MAX_SPEED_RPM + 0.1, 10.0)
    power = full_load_torque_nm(n_fine) * n_fine * RPM_TO_RAD_S
    i_max = int(np.argmax(power))
    nn, ll = np.meshgrid(np.arange(800.0, 2601.0, 10.0), np.arange(0.05, 1.0001, 0.01))
    bsfc = bsfc_g_per_kwh(nn, ll * full_load_torque_nm(nn))
    j = np.unravel_index(np.argmin(bsfc), bsfc.shape)
    veh = vehicle["vehicle"]
    mass = veh["curb_mass_kg"] + veh["payload_fraction"] * veh["max_payload_kg"]
    v = 80.0 / 3.6
    p_air = 0.5 * AIR_DENSITY * veh["cda_m2"] * v ** 3
    p_roll = veh["rolling_resistance_coefficient"] * mass * G * v
    # engine power for that road load in 6th: invert T_out = (T_in - loss(n_in, T_in)) * ratio
    # by fixed-point iteration (converges: the loss slope is << 1), then add the aux power
    omega_wheel = v / veh["tyre_dynamic_radius_m"]
    torque, omega = (p_air + p_roll) / omega_wheel, omega_wheel
    stages = [(FINAL_DRIVE_RATIO, axle_loss, "axle"), (GEAR_RATIOS[-1], gear_loss("indirect"), "gear 6")]
    efficiencies = []
    for ratio, loss_fn, label in stages:
        omega *= ratio
        t_in = torque / ratio
        for _ in range(50):
            t_in = torque / ratio + loss_fn(omega / RPM_TO_RAD_S, t_in)
        efficiencies.append(f"{label} {torque / ratio / t_in * 100:.1f} %")
        torque = t_in
    p_engine = torque * omega + vehicle["auxiliaries"]["power_w"]
    n_top = omega / RPM_TO_RAD_S
    print(f"wrote {OUTPUT} ({OUTPUT.stat().st_size / 1000:.1f} kB)")
    print(f"max power {power[i_max] / 1000:.2f} kW at {n_fine[i_max]:.0f} rpm; "
          f"peak torque {max(fld['full_load_torque_nm']):.0f} Nm")
    print(f"best BSFC {bsfc[j]:.1f} g/kWh at {nn[j]:.0f} rpm, {ll[j] * 100:.0f} % load "
          f"({ll[j] * full_load_torque_nm(nn[j]):.0f} Nm)")
    print(f"test mass at 50 % payload {mass:.0f} kg")
    print(f"road load at 80 km/h, flat: air {p_air / 1000:.1f} kW + rolling {p_roll / 1000:.1f} kW"
          f" = {(p_air + p_roll) / 1000:.1f} kW at the wheels")
    print(f"  in 6th: engine {n_top:.0f} rpm, {p_engine / 1000:.1f} kW incl. aux "
          f"({', '.join(efficiencies)}), BSFC there {bsfc_g_per_kwh(n_top, p_engine / omega):.0f} g/kWh")
    print(f"aux power {vehicle['auxiliaries']['power_w']} W; engine inertia "
          f"{vehicle['engine']['inertia_kgm2']} kg m^2")


def to_json(obj, indent=0):
    """JSON with lists of numbers on one line, to keep the file compact but readable."""
    pad = "  " * indent
    if isinstance(obj, dict):
        items = [f'{pad}  {json.dumps(k)}: {to_json(v, indent + 1).lstrip()}' for k, v in obj.items()]
        return pad + "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(obj, list) and all(not isinstance(x, (dict, list)) for x in obj):
        return pad + "[" + ", ".join(json.dumps(x) for x in obj) + "]"
    if isinstance(obj, list):
        return pad + "[\n" + ",\n".join(to_json(x, indent + 1) for x in obj) + "\n" + pad + "]"
    return pad + json.dumps(obj)


def main():
    vehicle = build_vehicle()
    check(vehicle)
    OUTPUT.parent.mkdir(parents=True, exist_ok=True)
    OUTPUT.write_text(to_json(vehicle) + "\n", encoding="utf-8")
    assert json.loads(OUTPUT.read_text(encoding="utf-8")) == vehicle
    summary(vehicle)


if __name__ == "__main__":
    main()
