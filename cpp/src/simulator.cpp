#include "hes/simulator.hpp"

#include <algorithm>
#include <cmath>

#include "hes/error.hpp"

namespace hes {

namespace {

constexpr double kRadpsToRpm = 30.0 / 3.14159265358979323846;
constexpr double kSpeedTolerance = 1e-6;  // m/s; below it a deficit is round-off
constexpr int kSpeedSearchIterations = 40;

// Everything known about one step in one gear. Powers are step means at the mean speed, so the
// ledger closes exactly: p_engine = sum(p).
struct OperatingPoint {
    int gear = 0;
    int clutch = kClutchOpen;
    double engine_speed = 0, engine_torque = 0, full_load = 0, drag = 0;
    double gearbox_input_speed = 0, clutch_torque = 0;
    double p[kEnergyTermCount] = {};
    double p_engine = 0;
    bool fuel_cut = false;
    bool feasible = true;  // within full load and engine speed limits
};

// sin and cos of the road angle, computed once per step rather than in every solve.
struct Slope {
    double sin = 0, cos = 1;
    explicit Slope(double rise_over_run) {
        const double theta = std::atan(rise_over_run);
        sin = std::sin(theta), cos = std::cos(theta);
    }
};

struct Cursors {
    std::size_t full_load = 0, drag = 0, crosswind = 0, retarder = 0;
    RowMapCursor fuel, final_drive;
    std::vector<RowMapCursor> gears;
};

class StepSolver {
public:
    StepSolver(const Vehicle& v) : v_(v), e_(v.engine) { cur_.gears.resize(v.gearbox.gears.size()); }

    // Engine at idle carrying the auxiliaries only, vehicle at rest.
    OperatingPoint standstill() {
        OperatingPoint op;
        op.engine_speed = e_.idle_speed;
        op.engine_torque = v_.aux_power_w / e_.idle_speed;
        op.full_load = e_.full_load_torque(e_.idle_speed, cur_.full_load);
        op.drag = e_.drag_torque(e_.idle_speed, cur_.drag);
        op.p[kAuxiliaries] = v_.aux_power_w;
        op.p_engine = v_.aux_power_w;
        op.feasible = op.engine_torque <= op.full_load;
        return op;
    }

    OperatingPoint solve(double v0, double v1, double dt, const Slope& grade, int gear) {
        const double vm = 0.5 * (v0 + v1);
        if (vm <= 0) return standstill();
        const double a = (v1 - v0) / dt;
        const double m = v_.mass_kg;
        const double f_roll = v_.rolling_resistance_coefficient * m * kGravity * grade.cos;
        const double k = v_.crosswind_factor(vm, cur_.crosswind);
        const double f_air = 0.5 * kAirDensity * v_.cda_m2 * k * vm * vm;
        const double f_grade = m * kGravity * grade.sin;
        const double f_acc = m * a;
        const double r = v_.wheel_radius_m;
        const double w_wheel = vm / r, alpha_wheel = a / r;
        const double t_wheel_required = r * (f_acc + f_roll + f_air + f_grade) + v_.wheels_inertia_kgm2 * alpha_wheel;

        const GearStage& fd = v_.final_drive;
        const GearStage& gb = v_.gearbox.gears[gear - 1];
        RowMapCursor& gcur = cur_.gears[gear - 1];
        const double w_fd_in = w_wheel * fd.ratio();
        const double w_gb_in = w_fd_in * gb.ratio();
        const double t_ret_out = retarder_torque(RetarderPosition::GearboxOutput, w_fd_in);
        const double t_ret_in = retarder_torque(RetarderPosition::GearboxInput, w_gb_in);

        // Backward from the wheel to the clutch.
        double t_fd_in = fd.input_torque(w_fd_in, t_wheel_required, cur_.final_drive);
        double t_gb_out = t_fd_in + t_ret_out;
        double t_gb_in = gb.input_torque(w_gb_in, t_gb_out, gcur);
        double t_clutch = t_gb_in + t_ret_in;

        OperatingPoint op;
        op.gear = gear;
        op.gearbox_input_speed = w_gb_in;
        double alpha_engine = 0;
        if (w_gb_in >= e_.idle_speed) {
            op.clutch = kClutchEngaged;
            op.engine_speed = w_gb_in;
            alpha_engine = alpha_wheel * fd.ratio() * gb.ratio();
        } else {
            // Below idle the clutch slips (launch) while the driveline needs torque, else opens.
            op.clutch = t_clutch > 0 ? kClutchSlipping : kClutchOpen;
            op.engine_speed = e_.idle_speed;
        }
        const double w_e = op.engine_speed;
        const double t_aux = v_.aux_power_w / w_e;
        const double t_inertia = e_.inertia_kgm2 * alpha_engine;
        op.full_load = w_e > e_.max_speed * (1 + 1e-12) ? 0.0 : e_.full_load_torque(w_e, cur_.full_load);
        op.drag = e_.drag_torque(w_e, cur_.drag);

        double t_brake = 0;
        bool forward = false;
        if (op.clutch == kClutchOpen) {
            t_clutch = 0;
            forward = true;
        } else if (t_clutch + t_inertia + t_aux < op.drag) {
            // The engine motors on its drag curve without fuel; the brakes take the rest.
            t_clutch = op.drag - t_inertia - t_aux;
            op.fuel_cut = true;
            forward = true;
        }
        double t_fd_out = t_wheel_required;
        if (forward) {
            t_gb_in = t_clutch - t_ret_in;
            t_gb_out = gb.output_torque(w_gb_in, t_gb_in, gcur);
            t_fd_in = t_gb_out - t_ret_out;
            t_fd_out = fd.output_torque(w_fd_in, t_fd_in, cur_.final_drive);
            t_brake = std::max(0.0, t_fd_out - t_wheel_required);
            t_fd_out = t_wheel_required + t_brake;
        }
        op.clutch_torque = t_clutch;
        op.engine_torque = t_clutch + t_inertia + t_aux;

        op.p[kAirDrag] = f_air * vm;
        op.p[kRollingResistance] = f_roll * vm;
        op.p[kGrade] = f_grade * vm;
        op.p[kAcceleration] = f_acc * vm;
        op.p[kWheelInertia] = v_.wheels_inertia_kgm2 * alpha_wheel * w_wheel;
        op.p[kBrake] = t_brake * w_wheel;
        op.p[kAxleLoss] = t_fd_in * w_fd_in - t_fd_out * w_wheel;
        op.p[kRetarderLoss] = t_ret_out * w_fd_in + t_ret_in * w_gb_in;
        op.p[kGearboxLoss] = t_gb_in * w_gb_in - t_gb_out * w_fd_in;
        op.p[kClutchLoss] = t_clutch * (w_e - w_gb_in);
        op.p[kEngineInertia] = t_inertia * w_e;
        op.p[kAuxiliaries] = v_.aux_power_w;
        op.p_engine = op.engine_torque * w_e;
        op.feasible = op.engine_torque <= op.full_load * (1 + 1e-12) && w_e <= e_.max_speed * (1 + 1e-12);
        return op;
    }

    double fuel_rate(const OperatingPoint& op) {  // kg/s from the map, before WHTC
        if (op.fuel_cut) return 0.0;
        return std::max(0.0, e_.fuel_map(op.engine_speed, op.engine_torque, cur_.fuel));
    }

private:
    double retarder_torque(RetarderPosition where, double shaft_speed) {
        const Retarder& rt = v_.retarder;
        if (rt.position != where) return 0.0;
        return rt.ratio * rt.loss_torque(rt.ratio * shaft_speed, cur_.retarder);
    }

    const Vehicle& v_;
    const Engine& e_;
    Cursors cur_;
};

// The HES shift rules (paper 2.2.2.4) with the launch and emergency cases around them.
class ShiftController {
public:
    ShiftController(const Vehicle& v, StepSolver& s) : v_(v), gb_(v.gearbox), s_(s) {}

    int gears() const { return static_cast<int>(gb_.gears.size()); }

    // Gear engaged when the vehicle drives off: the highest gear that, at a reference launch
    // (2 m/s, 0.6 m/s2, actual grade), turns the engine above idle and above the gear's
    // downshift threshold with the start torque reserve (after VECTO's start-gear rule).
    int launch_gear(const Slope& grade) {
        if (gb_.start_gear > 0) return gb_.start_gear;
        for (int g = gears(); g > 1; --g) {
            const OperatingPoint q = s_.solve(1.7, 2.3, 1.0, grade, g);
            if (q.clutch == kClutchEngaged && q.feasible && q.engine_torque <= (1 - gb_.start_torque_reserve) * q.full_load &&
                q.gearbox_input_speed >= gb_.shift[g - 1].downshift_threshold * v_.engine.rated_speed)
                return g;
        }
        return 1;
    }

    // First gear when the cycle begins in motion: the highest gear that runs the engine above its
    // downshift threshold with the torque reserve (VECTO initialises a moving vehicle alike).
    int moving_gear(double v0, double v1, double dt, const Slope& grade) {
        if (gb_.start_gear > 0) return gb_.start_gear;
        for (int g = gears(); g > 1; --g) {
            const OperatingPoint q = s_.solve(v0, v1, dt, grade, g);
            if (q.clutch == kClutchEngaged && q.feasible &&
                q.gearbox_input_speed >= gb_.shift[g - 1].downshift_threshold * v_.engine.rated_speed &&
                q.engine_torque <= (1 - gb_.torque_reserve) * q.full_load)
                return g;
        }
        return 1;
    }

    // Gear for this step given the point in the current gear; may return `current` unchanged.
    int decide(const OperatingPoint& now, double v0, double v1, double dt, const Slope& grade, double since_shift) {
        const int g = now.gear;
        const Engine& e = v_.engine;
        if (now.gearbox_input_speed > e.max_speed) {  // emergency upshift, no delay
            for (int h = g + 1; h <= gears(); ++h)
                if (s_.solve(v0, v1, dt, grade, h).gearbox_input_speed <= e.max_speed) return h;
            return gears();
        }
        if (now.clutch == kClutchSlipping && g > 1 && v0 > 0) {
            // Pulling away from a crawl in a gear above the launch gear: the highest gear down to
            // the launch gear that turns the engine at idle or more; slipping in the launch gear
            // itself is a normal drive-off.
            const int lg = launch_gear(grade);
            if (g > lg) {
                for (int h = g - 1; h > lg; --h)
                    if (s_.solve(v0, v1, dt, grade, h).gearbox_input_speed >= e.idle_speed) return h;
                return lg;
            }
        }
        if (since_shift < gb_.shift_delay_s - 1e-9 || now.clutch != kClutchEngaged) return g;
        const double n_norm = now.gearbox_input_speed / e.rated_speed;
        if (g > 1 && n_norm < gb_.shift[g - 1].downshift_threshold) {
            const OperatingPoint q = s_.solve(v0, v1, dt, grade, g - 1);
            if (q.gearbox_input_speed <= e.max_speed) return g - 1;
            return g;
        }
        if (g < gears() && n_norm > gb_.shift[g - 1].upshift_threshold) {
            if (gb_.skip_gears && gears() > 7 && g + 2 <= gears() && upshift_ok(v0, v1, dt, grade, g + 2, gb_.skip_gear_torque_reserve))
                return g + 2;
            if (upshift_ok(v0, v1, dt, grade, g + 1, gb_.torque_reserve)) return g + 1;
        }
        return g;
    }

    // The nearest gear (current first, then lower, then higher) where the engine can deliver.
    int feasible_gear(double v0, double v1, double dt, const Slope& grade, int preferred, OperatingPoint& out) {
        out = s_.solve(v0, v1, dt, grade, preferred);
        if (out.feasible) return preferred;
        for (int h = preferred - 1; h >= 1; --h) {
            out = s_.solve(v0, v1, dt, grade, h);
            if (out.feasible) return h;
        }
        for (int h = preferred + 1; h <= gears(); ++h) {
            out = s_.solve(v0, v1, dt, grade, h);
            if (out.feasible) return h;
        }
        return 0;
    }

private:
    bool upshift_ok(double v0, double v1, double dt, const Slope& grade, int g, double reserve) {
        const OperatingPoint q = s_.solve(v0, v1, dt, grade, g);
        if (q.clutch != kClutchEngaged || !q.feasible) return false;
        if (q.gearbox_input_speed / v_.engine.rated_speed < gb_.shift[g - 1].downshift_threshold) return false;
        return q.engine_torque <= 0 || q.engine_torque / q.full_load + reserve < 1.0;
    }

    const Vehicle& v_;
    const Gearbox& gb_;
    StepSolver& s_;
};

double whtc_factor(const Engine& e, const Options& o, const std::string& phase) {
    if (phase == "urban") return e.whtc_urban;
    if (phase == "rural") return e.whtc_rural;
    if (phase == "motorway") return e.whtc_motorway;
    return o.whtc_weight_urban * e.whtc_urban + o.whtc_weight_rural * e.whtc_rural + o.whtc_weight_motorway * e.whtc_motorway;
}

void accumulate(Summary& s, const OperatingPoint& op, double dt, double distance_m, double deficit_mps,
                double fuel_map_kg, double fuel_kg, double co2_kg, bool shifted) {
    constexpr double kJtoKwh = 1.0 / 3.6e6;
    s.steps += 1;
    s.duration_s += dt;
    s.distance_km += distance_m * 1e-3;
    s.fuel_map_g += fuel_map_kg * 1e3;
    s.fuel_g += fuel_kg * 1e3;
    s.co2_g += co2_kg * 1e3;
    for (int t = 0; t < kEnergyTermCount; ++t) s.energy_kwh[t] += op.p[t] * dt * kJtoKwh;
    s.engine_kwh += op.p_engine * dt * kJtoKwh;
    (op.p_engine > 0 ? s.engine_positive_kwh : s.engine_negative_kwh) += op.p_engine * dt * kJtoKwh;
    if (deficit_mps > kSpeedTolerance) {
        s.reduced_speed_steps += 1;
        s.reduced_speed_time_s += dt;
        s.reduced_speed_distance_km += distance_m * 1e-3;
        s.max_speed_deficit_kmh = std::max(s.max_speed_deficit_kmh, deficit_mps * 3.6);
    }
    if (shifted) s.gear_shifts += 1;
}

void check_cycle(const Cycle& c) {
    if (c.samples() < 2) throw InputError("cycle", "needs at least 2 samples");
    if (c.speed_mps.size() != c.samples() || c.grade.size() != c.samples() || c.phase.size() != c.samples())
        throw InputError("cycle", "columns differ in length");
}

}  // namespace

double Summary::ledger_residual_kwh() const {
    double sum = 0;
    for (double e : energy_kwh) sum += e;
    return engine_kwh - sum;
}

Result simulate(const Vehicle& vehicle, const Cycle& cycle, const Options& options) {
    check_cycle(cycle);
    if (vehicle.gearbox.gears.empty()) throw InputError("gearbox.gears", "empty");
    const std::size_t n = cycle.steps();
    Result res;
    res.options = options;
    res.payload_kg = vehicle.payload_kg;
    res.mass_kg = vehicle.mass_kg;
    res.fuel = vehicle.engine.fuel;
    if (options.record_steps) res.steps.resize(static_cast<Eigen::Index>(n), kStepColumnCount);

    // Per-phase accumulators and WHTC factors, resolved once, not per step.
    std::vector<double> phase_factor(cycle.phase_names.size());
    res.phases.resize(cycle.phase_names.size());
    for (std::size_t p = 0; p < cycle.phase_names.size(); ++p) {
        res.phases[p].phase = cycle.phase_names[p];
        phase_factor[p] = whtc_factor(vehicle.engine, options, cycle.phase_names[p]);
    }
    const double default_factor = whtc_factor(vehicle.engine, options, "");

    StepSolver solver(vehicle);
    ShiftController shifter(vehicle, solver);
    const Engine& eng = vehicle.engine;
    double v = cycle.speed_mps[0];
    double distance_m = 0;
    int gear = 0;  // 0: no gear engaged (at rest)
    double last_shift_s = cycle.time_s[0];

    for (std::size_t k = 0; k < n; ++k) {
        const double t0 = cycle.time_s[k], dt = cycle.time_s[k + 1] - t0;
        const double target = cycle.speed_mps[k + 1];
        const Slope grade(cycle.grade[k]);
        double v1 = target;
        OperatingPoint op;
        bool shifted = false;
        if (v <= 0 && v1 <= 0) {
            op = solver.standstill();
            gear = 0;
        } else {
            const bool launching = gear == 0;
            if (launching) {
                gear = v > 0 ? shifter.moving_gear(v, v1, dt, grade) : shifter.launch_gear(grade);
                last_shift_s = t0;
            }
            op = solver.solve(v, v1, dt, grade, gear);
            int chosen = shifter.decide(op, v, v1, dt, grade, t0 - last_shift_s);
            if (chosen != gear) op = solver.solve(v, v1, dt, grade, chosen);
            if (!op.feasible) {
                // Retry: another gear where engine speed allows, else the highest reachable speed.
                chosen = shifter.feasible_gear(v, v1, dt, grade, chosen, op);
                if (chosen == 0) {
                    double lo = 0, hi = v1;
                    OperatingPoint q;
                    int g_lo = shifter.feasible_gear(v, lo, dt, grade, gear, q);
                    OperatingPoint at_lo = q;
                    for (int it = 0; it < kSpeedSearchIterations && g_lo != 0; ++it) {
                        const double mid = 0.5 * (lo + hi);
                        const int gm = shifter.feasible_gear(v, mid, dt, grade, g_lo, q);
                        if (gm != 0) lo = mid, g_lo = gm, at_lo = q;
                        else hi = mid;
                    }
                    v1 = lo;
                    op = g_lo == 0 ? solver.standstill() : at_lo;  // g_lo == 0: stuck at rest
                    if (g_lo == 0) v1 = 0;
                    chosen = op.gear;
                }
            }
            if (chosen == 0) {
                gear = 0;  // came to rest
            } else if (chosen != gear) {
                shifted = !launching;
                last_shift_s = t0;
                gear = chosen;
            }
        }
        const double step_distance = 0.5 * (v + v1) * dt;
        distance_m += step_distance;
        const int phase = cycle.phase[k];
        const double cf = phase >= 0 ? phase_factor[phase] : default_factor;
        const double fuel_map_rate = solver.fuel_rate(op);
        const double fuel_rate = fuel_map_rate * cf;
        const double co2_rate = fuel_rate * eng.co2_per_fuel;
        const double deficit = target - v1;
        accumulate(res.total, op, dt, step_distance, deficit, fuel_map_rate * dt, fuel_rate * dt, co2_rate * dt, shifted);
        if (phase >= 0)
            accumulate(res.phases[phase], op, dt, step_distance, deficit, fuel_map_rate * dt, fuel_rate * dt, co2_rate * dt, shifted);
        if (options.record_steps) {
            auto row = res.steps.row(static_cast<Eigen::Index>(k));
            row(kTime) = cycle.time_s[k + 1];
            row(kStepDuration) = dt;
            row(kDistance) = distance_m;
            row(kTargetSpeed) = target * 3.6;
            row(kSpeed) = v1 * 3.6;
            row(kAcceleration_) = (v1 - v) / dt;
            row(kGradePercent) = cycle.grade[k] * 100;
            row(kPhase) = phase;
            row(kGear) = op.gear;
            row(kClutchState) = op.clutch;
            row(kEngineSpeed) = op.engine_speed * kRadpsToRpm;
            row(kEngineTorque) = op.engine_torque;
            row(kFullLoadTorque) = op.full_load;
            row(kDragTorque) = op.drag;
            for (int t = 0; t < kEnergyTermCount; ++t) row(kPowerFirst + t) = op.p[t] * 1e-3;
            row(kEnginePower) = op.p_engine * 1e-3;
            row(kFuelMapRate) = fuel_map_rate * 1e3;
            row(kFuelRate) = fuel_rate * 1e3;
            row(kCo2Rate) = co2_rate * 1e3;
            row(kSpeedReduced) = deficit > kSpeedTolerance ? 1.0 : 0.0;
        }
        v = v1;
    }
    auto finish = [](Summary& s) {
        s.mean_speed_kmh = s.duration_s > 0 ? s.distance_km / (s.duration_s / 3600.0) : 0.0;
    };
    finish(res.total);
    for (auto& p : res.phases) finish(p);
    return res;
}

const char* energy_term_name(int term) {
    static const char* names[kEnergyTermCount] = {
        "air_drag", "rolling_resistance", "grade", "acceleration", "wheel_inertia", "brake",
        "axle_loss", "retarder_loss", "gearbox_loss", "clutch_loss", "engine_inertia", "auxiliaries"};
    return term >= 0 && term < kEnergyTermCount ? names[term] : "?";
}

const char* step_column_name(int c) {
    static const char* names[kStepColumnCount] = {
        "time_s", "step_duration_s", "distance_m", "target_speed_kmh", "speed_kmh", "acceleration_mps2",
        "grade_percent", "phase", "gear", "clutch_state", "engine_speed_rpm", "engine_torque_nm",
        "full_load_torque_nm", "drag_torque_nm",
        "air_drag_kw", "rolling_resistance_kw", "grade_kw", "acceleration_kw", "wheel_inertia_kw", "brake_kw",
        "axle_loss_kw", "retarder_loss_kw", "gearbox_loss_kw", "clutch_loss_kw", "engine_inertia_kw", "auxiliaries_kw",
        "engine_kw", "fuel_map_rate_g_per_s", "fuel_rate_g_per_s", "co2_rate_g_per_s", "speed_reduced"};
    return c >= 0 && c < kStepColumnCount ? names[c] : "?";
}

}  // namespace hes
