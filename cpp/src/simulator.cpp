#include "hes/simulator.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>

#include "hes/error.hpp"
#include "hes/triangulation.hpp"

namespace hes {

namespace {

constexpr double kRadpsToRpm = 30.0 / 3.14159265358979323846;
constexpr double kSpeedTolerance = 1e-6;  // m/s; below it a deficit is round-off
constexpr int kSpeedSearchIterations = 40;

// Everything known about one step in one gear. Powers are step means (at the mean speed, or at
// the end speed with the VECTO step scheme), so the ledger closes exactly: p_engine = sum(p).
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

// VECTO's inverse loss-map lookup (notes 4.3): points (w_in, T_out) -> T_in triangulated per
// stage; no loss outside the map.
struct TriangulatedStage {
    TriangulatedMap input_by_output;
    mutable std::size_t cursor = 0;
};

TriangulatedStage triangulate_stage(const GearStage& g, const std::string& field) {
    TriangulatedStage t;
    const RowMap& m = g.loss_map();
    std::vector<double> w, t_out, t_in;
    for (std::size_t r = 0; r < m.rows(); ++r)
        for (std::size_t i = m.row_begin(r); i < m.row_begin(r) + m.row_size(r); ++i) {
            w.push_back(m.row_s(r));
            t_out.push_back((m.x()[i] - m.z()[i]) * g.ratio());
            t_in.push_back(m.x()[i]);
        }
    t.input_by_output = TriangulatedMap(w, t_out, t_in, field);
    return t;
}

// What the engine did before the current step.
struct EngineHistory {
    double speed = 0;                 // rad/s at the end of the previous step
    double power = 0;                 // W over the previous step
    double neutral_elapsed_s = 0;     // time in the current traction interruption so far
    double power_before_neutral = 0;  // W of the last step before it
};

struct Cursors {
    std::size_t full_load = 0, drag = 0, crosswind = 0, retarder = 0, fuel_tri = 0;
    RowMapCursor fuel, final_drive;
    std::vector<RowMapCursor> gears;
};

class StepSolver {
public:
    StepSolver(const Vehicle& v, const ModelOptions& o) : v_(v), e_(v.engine), o_(o) {
        cur_.gears.resize(v.gearbox.gears.size());
        crr_ = v.rolling_resistance_coefficient;
        if (o.rolling_resistance == RollingResistanceModel::VectoAxles) {
            if (v.axles.empty()) throw InputError("vehicle.axles", "needed by the model option rolling_resistance=vecto_axles");
            crr_ = vecto_rolling_resistance(v.axles, v.mass_kg);
        }
        inertia_ = o.engine_inertia == EngineInertiaModel::Vecto ? 1.3 + 0.41 + 0.27 * e_.displacement_m3 * 1e3 : e_.inertia_kgm2;
        if (o.loss_maps == MapLookup::VectoTriangulated) {
            if (v.final_drive.has_loss_map()) fd_tri_ = std::make_unique<TriangulatedStage>(triangulate_stage(v.final_drive, "final_drive.loss_map"));
            for (std::size_t i = 0; i < v.gearbox.gears.size(); ++i)
                gear_tri_.push_back(v.gearbox.gears[i].has_loss_map()
                                        ? std::make_unique<TriangulatedStage>(triangulate_stage(
                                              v.gearbox.gears[i], "gearbox.gears[" + std::to_string(i) + "].loss_map"))
                                        : nullptr);
        }
        if (o.fuel_map == MapLookup::VectoTriangulated) {
            // VECTO triangulates (torque [Nm], speed [rpm]) raw: the units shape the triangles.
            const RowMap& m = e_.fuel_map;
            std::vector<double> t, n, f;
            for (std::size_t r = 0; r < m.rows(); ++r)
                for (std::size_t i = m.row_begin(r); i < m.row_begin(r) + m.row_size(r); ++i)
                    t.push_back(m.x()[i]), n.push_back(m.row_s(r) * kRadpsToRpm), f.push_back(m.z()[i]);
            fuel_tri_ = TriangulatedMap(t, n, f, "engine.fuel_map");
        }
        const double rated = e_.rated_speed, idle = e_.idle_speed;
        vecto_clutch_k_ = 0.03 / ((idle + 0.03 * (rated - idle)) / rated);
        previous_engine_speed_ = idle;
    }

    double rolling_resistance_coefficient() const { return crr_; }
    double engine_inertia() const { return inertia_; }
    int fuel_map_outside_steps() const { return fuel_outside_; }
    // Per step: its length and the engine's history (the VECTO step scheme takes the inertia
    // power from consecutive end speeds; its idle controller needs the time since the gearbox
    // went to neutral and the engine power just before).
    void begin_step(double dt, const EngineHistory& h) {
        step_dt_ = dt;
        previous_engine_speed_ = h.speed;
        history_ = h;
    }

    // Engine at idle carrying the auxiliaries only, vehicle at rest.
    OperatingPoint standstill() {
        OperatingPoint op;
        op.engine_speed = e_.idle_speed;
        op.engine_torque = v_.aux_power_w / e_.idle_speed;
        if (o_.step == StepScheme::VectoEndOfStep) {
            // At rest the engine returns to idle; the energy of that change is the inertia term.
            op.p[kEngineInertia] = inertia_ * (op.engine_speed * op.engine_speed - previous_engine_speed_ * previous_engine_speed_) / (2 * step_dt_);
            op.engine_torque += op.p[kEngineInertia] / op.engine_speed;
        }
        op.full_load = e_.full_load_torque(e_.idle_speed, cur_.full_load);
        op.drag = e_.drag_torque(e_.idle_speed, cur_.drag);
        op.p[kAuxiliaries] = v_.aux_power_w;
        op.p_engine = op.engine_torque * op.engine_speed;
        op.feasible = op.engine_torque <= op.full_load;
        return op;
    }

    // gear 0 while moving: neutral (an imposed gear sequence's traction interruption).
    OperatingPoint solve(double v0, double v1, double dt, const Slope& grade, int gear) {
        const double vm = 0.5 * (v0 + v1);
        if (vm <= 0) return standstill();
        const double a = (v1 - v0) / dt;
        const bool vecto_step = o_.step == StepScheme::VectoEndOfStep;
        const double v_drive = vecto_step ? v1 : vm;  // the speed the driveline turns at
        const double m = v_.mass_kg;
        const double f_roll = crr_ * m * kGravity * grade.cos;
        double k = v_.crosswind_factor(vm, cur_.crosswind);
        if (o_.air_drag == AirDragModel::Vecto) k = extrapolated_crosswind(vm, k);
        double f_air = 0.5 * kAirDensity * v_.cda_m2 * k * vm * vm;
        if (o_.air_drag == AirDragModel::Vecto && std::abs(v1 - v0) > 1e-12)  // exact mean power for linear v(t)
            f_air = 0.5 * kAirDensity * v_.cda_m2 * k * (v1 * v1 * v1 * v1 - v0 * v0 * v0 * v0) / (4 * a * dt) / vm;
        const double f_grade = m * kGravity * grade.sin;
        const double f_acc = m * a;
        const double r = v_.wheel_radius_m;
        const double w_wheel = v_drive / r, alpha_wheel = a / r;
        const double t_wheel_required = r * (f_acc + f_roll + f_air + f_grade) + v_.wheels_inertia_kgm2 * alpha_wheel;

        OperatingPoint op;
        op.gear = gear;
        op.p[kAirDrag] = f_air * v_drive;
        op.p[kRollingResistance] = f_roll * v_drive;
        op.p[kGrade] = f_grade * v_drive;
        op.p[kAcceleration] = f_acc * v_drive;
        op.p[kWheelInertia] = v_.wheels_inertia_kgm2 * alpha_wheel * w_wheel;
        op.p[kAuxiliaries] = v_.aux_power_w;

        const GearStage& fd = v_.final_drive;
        const double w_fd_in = w_wheel * fd.ratio();
        const double t_ret_out = retarder_torque(RetarderPosition::GearboxOutput, w_fd_in);
        if (gear == 0) return neutral(op, w_wheel, w_fd_in, t_wheel_required, t_ret_out);

        const GearStage& gb = v_.gearbox.gears[gear - 1];
        const double w_gb_in = w_fd_in * gb.ratio();
        const double t_ret_in = retarder_torque(RetarderPosition::GearboxInput, w_gb_in);
        const double alpha_gb_in = alpha_wheel * fd.ratio() * gb.ratio();
        const double t_gb_inertia = o_.gearbox_inertia_kgm2 * alpha_gb_in;

        // Backward from the wheel to the clutch.
        double t_fd_in = stage_input(fd, fd_tri_.get(), w_fd_in, t_wheel_required, cur_.final_drive);
        double t_gb_out = t_fd_in + t_ret_out;
        double t_gb_in = stage_input(gb, gear_tri_.empty() ? nullptr : gear_tri_[gear - 1].get(), w_gb_in, t_gb_out, cur_.gears[gear - 1]);
        double t_clutch = t_gb_in + t_ret_in + t_gb_inertia;  // driveline side of the clutch
        op.gearbox_input_speed = w_gb_in;

        // Clutch: engine speed and the factor from driveline to engine-side torque.
        double torque_factor = 1.0;
        double alpha_engine = 0;
        if (o_.clutch == ClutchModel::Vecto) {
            const double n_norm = (w_gb_in - e_.idle_speed) / (e_.rated_speed - e_.idle_speed);
            if (w_gb_in <= 1e-9) {
                op.clutch = kClutchOpen;
                op.engine_speed = e_.idle_speed;
            } else if (n_norm < 0.03) {  // VECTO slips at a speed just above idle, conserving power
                op.clutch = kClutchSlipping;
                op.engine_speed = vecto_clutch_k_ * std::max(e_.idle_speed, w_gb_in) / e_.rated_speed *
                                      (e_.rated_speed - e_.idle_speed) + e_.idle_speed;
                torque_factor = w_gb_in / op.engine_speed;
            } else {
                op.clutch = kClutchEngaged;
                op.engine_speed = w_gb_in;
                alpha_engine = alpha_gb_in;
            }
        } else if (w_gb_in >= e_.idle_speed) {
            op.clutch = kClutchEngaged;
            op.engine_speed = w_gb_in;
            alpha_engine = alpha_gb_in;
        } else {
            // Below idle the clutch slips (launch) while the driveline needs torque, else opens.
            op.clutch = t_clutch > 0 ? kClutchSlipping : kClutchOpen;
            op.engine_speed = e_.idle_speed;
        }
        const double w_e = op.engine_speed;
        const double t_aux = v_.aux_power_w / w_e;
        const double t_inertia = vecto_step ? inertia_ * (w_e * w_e - previous_engine_speed_ * previous_engine_speed_) / (2 * dt) / w_e
                                            : inertia_ * alpha_engine;
        op.full_load = w_e > e_.max_speed * (1 + 1e-12) ? 0.0 : e_.full_load_torque(w_e, cur_.full_load);
        op.drag = e_.drag_torque(w_e, cur_.drag);

        double t_brake = 0;
        bool forward = false;
        double t_engine_side = t_clutch * torque_factor;
        if (op.clutch == kClutchOpen) {
            t_clutch = t_engine_side = 0;
            forward = true;
        } else if (t_engine_side + t_inertia + t_aux < op.drag) {
            // The engine motors on its drag curve without fuel; the brakes take the rest.
            t_engine_side = op.drag - t_inertia - t_aux;
            t_clutch = t_engine_side / torque_factor;
            op.fuel_cut = true;
            forward = true;
        }
        double t_fd_out = t_wheel_required;
        if (forward) {
            t_gb_in = t_clutch - t_ret_in - t_gb_inertia;
            t_gb_out = stage_output(gb, gear_tri_.empty() ? nullptr : gear_tri_[gear - 1].get(), w_gb_in, t_gb_in, cur_.gears[gear - 1]);
            t_fd_in = t_gb_out - t_ret_out;
            t_fd_out = stage_output(fd, fd_tri_.get(), w_fd_in, t_fd_in, cur_.final_drive);
            t_brake = std::max(0.0, t_fd_out - t_wheel_required);
            t_fd_out = t_wheel_required + t_brake;
        }
        op.clutch_torque = t_clutch;
        op.engine_torque = t_engine_side + t_inertia + t_aux;

        op.p[kBrake] = t_brake * w_wheel;
        op.p[kAxleLoss] = t_fd_in * w_fd_in - t_fd_out * w_wheel;
        op.p[kRetarderLoss] = t_ret_out * w_fd_in + t_ret_in * w_gb_in;
        op.p[kGearboxLoss] = t_gb_in * w_gb_in - t_gb_out * w_fd_in;
        op.p[kGearboxInertia] = t_gb_inertia * w_gb_in;
        op.p[kClutchLoss] = t_engine_side * w_e - t_clutch * w_gb_in;
        op.p[kEngineInertia] = t_inertia * w_e;
        op.p_engine = op.engine_torque * w_e;
        op.feasible = op.engine_torque <= op.full_load * (1 + 1e-12) && w_e <= e_.max_speed * (1 + 1e-12);
        return op;
    }

    double fuel_rate(const OperatingPoint& op) {  // kg/s from the map, before WHTC
        if (op.fuel_cut) return 0.0;
        if (!fuel_tri_.empty()) {
            const double f = fuel_tri_(op.engine_torque, op.engine_speed * kRadpsToRpm, cur_.fuel_tri);
            if (std::isfinite(f)) return std::max(0.0, f);
            ++fuel_outside_;  // outside the hull: VECTO would give NaN; keep the bilinear value
        }
        return std::max(0.0, e_.fuel_map(op.engine_speed, op.engine_torque, cur_.fuel));
    }

private:
    OperatingPoint& neutral(OperatingPoint& op, double w_wheel, double w_fd_in, double t_wheel_required, double t_ret_out) {
        // No torque through the gearbox: the axle and an output-side retarder still turn with the
        // wheels; the brakes absorb any surplus, and a deficit is booked as traction shortfall.
        const GearStage& fd = v_.final_drive;
        const double t_fd_in = -t_ret_out;
        const double t_fd_out = stage_output(fd, fd_tri_.get(), w_fd_in, t_fd_in, cur_.final_drive);
        const double surplus = t_fd_out - t_wheel_required;
        op.clutch = kClutchOpen;
        op.p[kBrake] = std::max(0.0, surplus) * w_wheel;
        op.p[kTractionShortfall] = std::min(0.0, surplus) * w_wheel;
        op.p[kAxleLoss] = t_fd_in * w_fd_in - t_fd_out * w_wheel;
        op.p[kRetarderLoss] = t_ret_out * w_fd_in;
        op.feasible = true;
        if (o_.step != StepScheme::VectoEndOfStep) {  // the paper: the disengaged engine idles
            op.engine_speed = e_.idle_speed;
            op.engine_torque = v_.aux_power_w / op.engine_speed;
            op.p_engine = v_.aux_power_w;
        } else {
            vecto_idle_controller(op);
        }
        op.full_load = e_.full_load_torque(op.engine_speed, cur_.full_load);
        op.drag = e_.drag_torque(op.engine_speed, cur_.drag);
        return op;
    }

    // VECTO's idle controller in a traction interruption (notes 4.7): a power target falling from
    // the power before the shift to the drag power within 4/3 s; while it exceeds the aux power
    // the engine holds its speed, then it runs down (not below idle), at most along the drag curve.
    void vecto_idle_controller(OperatingPoint& op) {
        const double w0 = std::max(e_.idle_speed, previous_engine_speed_), dt = step_dt_;
        const double p0 = history_.neutral_elapsed_s > 0 ? history_.power_before_neutral : history_.power;
        const double p_drag = e_.drag_torque(w0, cur_.drag) * w0;
        const double t = history_.neutral_elapsed_s + dt;
        const double target = (p0 - p_drag) * std::max(1 - 0.75 * t, 0.0) + p_drag;
        const double p_aux = v_.aux_power_w;
        double w = w0;
        if (target - p_aux <= 0 && inertia_ > 0) {
            w = std::max(e_.idle_speed, w0 + (target - p_aux) / w0 / inertia_ * dt);
            // No faster than the drag curve lets it run down.
            const double w_drag_sq = w0 * w0 + 2 * dt * (p_drag - p_aux) / inertia_;
            if (w_drag_sq > 0 && w * w < w_drag_sq) w = std::max(e_.idle_speed, std::sqrt(w_drag_sq));
        }
        op.engine_speed = w;
        op.p[kEngineInertia] = inertia_ * (w * w - w0 * w0) / (2 * dt);
        op.p_engine = p_aux + op.p[kEngineInertia];
        op.engine_torque = op.p_engine / w;
        op.fuel_cut = op.engine_torque <= e_.drag_torque(w, cur_.drag) + 1e-9;
    }

    double extrapolated_crosswind(double v, double held) const {
        const auto& x = v_.crosswind_factor.x();
        const auto& y = v_.crosswind_factor.y();
        const std::size_t n = x.size();
        if (v <= x[n - 1] || n < 2) return held;
        return y[n - 1] + (v - x[n - 1]) * (y[n - 1] - y[n - 2]) / (x[n - 1] - x[n - 2]);
    }

    double stage_input(const GearStage& g, const TriangulatedStage* tri, double w_in, double t_out, RowMapCursor& c) {
        if (!tri) return g.input_torque(w_in, t_out, c);
        const double t_in = tri->input_by_output(w_in, t_out, tri->cursor);
        const double lossless = t_out / g.ratio();
        return std::isfinite(t_in) ? std::max(t_in, lossless) : lossless;  // 3.0.1: no loss outside the map
    }

    // Forward through a stage: the inverse of stage_input (secant iteration for the triangulated
    // lookup, which VECTO only defines backwards).
    double stage_output(const GearStage& g, const TriangulatedStage* tri, double w_in, double t_in, RowMapCursor& c) {
        double t_out = g.output_torque(w_in, t_in, c);
        if (!tri) return t_out;
        double x0 = t_out, f0 = stage_input(g, tri, w_in, x0, c) - t_in;
        double x1 = x0 - f0 * g.ratio(), f1 = stage_input(g, tri, w_in, x1, c) - t_in;
        for (int it = 0; it < 20 && std::abs(f1) > 1e-9 * (1 + std::abs(t_in)) && f1 != f0; ++it) {
            const double x2 = x1 - f1 * (x1 - x0) / (f1 - f0);
            x0 = x1, f0 = f1, x1 = x2, f1 = stage_input(g, tri, w_in, x1, c) - t_in;
        }
        return x1;
    }

    double retarder_torque(RetarderPosition where, double shaft_speed) {
        const Retarder& rt = v_.retarder;
        if (rt.position != where) return 0.0;
        return rt.ratio * rt.loss_torque(rt.ratio * shaft_speed, cur_.retarder);
    }

    const Vehicle& v_;
    const Engine& e_;
    const ModelOptions& o_;
    Cursors cur_;
    double crr_ = 0, inertia_ = 0, vecto_clutch_k_ = 0, previous_engine_speed_ = 0, step_dt_ = 1.0;
    EngineHistory history_;
    std::unique_ptr<TriangulatedStage> fd_tri_;
    std::vector<std::unique_ptr<TriangulatedStage>> gear_tri_;
    TriangulatedMap fuel_tri_;
    int fuel_outside_ = 0;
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
                q.engine_torque <= (1 - gb_.shift[g - 1].torque_reserve) * q.full_load)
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
        const GearShiftParameters& rule = gb_.shift[g - 1];
        if (since_shift < rule.shift_delay_s - 1e-9 || now.clutch != kClutchEngaged) return g;
        const double n_norm = now.gearbox_input_speed / e.rated_speed;
        if (g > 1 && n_norm < rule.downshift_threshold) {
            const OperatingPoint q = s_.solve(v0, v1, dt, grade, g - 1);
            if (q.gearbox_input_speed <= e.max_speed) return g - 1;
            return g;
        }
        if (g < gears() && n_norm > rule.upshift_threshold) {
            if (gb_.skip_gears && gears() > 7 && g + 2 <= gears() && upshift_ok(v0, v1, dt, grade, g + 2, rule.skip_gear_torque_reserve))
                return g + 2;
            if (upshift_ok(v0, v1, dt, grade, g + 1, rule.torque_reserve)) return g + 1;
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

double whtc_factor(const Engine& e, const Options& o, std::string phase) {
    // Phase names match whatever their case ("Urban", "urban").
    std::transform(phase.begin(), phase.end(), phase.begin(), [](unsigned char c) { return std::tolower(c); });
    const bool by_phase = o.model.whtc == WhtcWeighting::ByPhase;
    if (by_phase && phase == "urban") return e.whtc_urban;
    if (by_phase && phase == "rural") return e.whtc_rural;
    if (by_phase && phase == "motorway") return e.whtc_motorway;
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

void merge(Summary& into, const Summary& s) {
    into.steps += s.steps;
    into.duration_s += s.duration_s;
    into.distance_km += s.distance_km;
    into.fuel_map_g += s.fuel_map_g;
    into.fuel_g += s.fuel_g;
    into.co2_g += s.co2_g;
    for (int t = 0; t < kEnergyTermCount; ++t) into.energy_kwh[t] += s.energy_kwh[t];
    into.engine_kwh += s.engine_kwh;
    into.engine_positive_kwh += s.engine_positive_kwh;
    into.engine_negative_kwh += s.engine_negative_kwh;
    into.reduced_speed_steps += s.reduced_speed_steps;
    into.reduced_speed_time_s += s.reduced_speed_time_s;
    into.reduced_speed_distance_km += s.reduced_speed_distance_km;
    into.max_speed_deficit_kmh = std::max(into.max_speed_deficit_kmh, s.max_speed_deficit_kmh);
    into.gear_shifts += s.gear_shifts;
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

    const bool imposed = options.model.impose_gears && !cycle.gear.empty();
    if (imposed)
        for (std::size_t k = 0; k < n; ++k)
            if (cycle.gear[k] > static_cast<int>(vehicle.gearbox.gears.size()))
                throw InputError("cycle.gear", "gear " + std::to_string(cycle.gear[k]) + " exceeds the gearbox's " +
                                                   std::to_string(vehicle.gearbox.gears.size()) + " gears, row " + std::to_string(k + 1));
    StepSolver solver(vehicle, options.model);
    ShiftController shifter(vehicle, solver);
    res.rolling_resistance_coefficient = solver.rolling_resistance_coefficient();
    res.engine_inertia_kgm2 = solver.engine_inertia();
    const Engine& eng = vehicle.engine;
    // CO2 per kg of fuel and whether it counts fuel before (VECTO 3.0.1) or after the WHTC correction.
    const bool co2_from_map = options.model.co2 == Co2Basis::Vecto301;
    const double co2_per_fuel = options.model.co2 == Co2Basis::Paper ? eng.co2_per_fuel : 3.16;
    double v = cycle.speed_mps[0];
    double distance_m = 0;
    int gear = 0;  // 0: no gear engaged (at rest)
    EngineHistory history;
    history.speed = eng.idle_speed;
    double last_shift_s = cycle.time_s[0];

    for (std::size_t k = 0; k < n; ++k) {
        const double t0 = cycle.time_s[k], dt = cycle.time_s[k + 1] - t0;
        const double target = cycle.speed_mps[k + 1];
        const Slope grade(cycle.grade[k]);
        double v1 = target;
        OperatingPoint op;
        bool shifted = false;
        solver.begin_step(dt, history);
        if (v <= 0 && v1 <= 0) {
            op = solver.standstill();
            gear = 0;
        } else if (imposed) {
            // The cycle's gear sequence replaces the shift strategy, and the speed trace is kept.
            const int g = cycle.gear[k];
            op = solver.solve(v, v1, dt, grade, g);
            if (!op.feasible) res.total.full_load_exceeded_steps += 1;
            shifted = g != 0 && gear != 0 && g != gear;
            if (g != 0) gear = g;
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
        const double co2_rate = (co2_from_map ? fuel_map_rate : fuel_rate) * co2_per_fuel;
        const bool in_neutral = op.gear == 0 && v + v1 > 0;
        if (in_neutral && history.neutral_elapsed_s == 0) history.power_before_neutral = history.power;
        history.neutral_elapsed_s = in_neutral ? history.neutral_elapsed_s + dt : 0.0;
        history.speed = op.engine_speed;
        history.power = op.p_engine;
        const double deficit = target - v1;
        // Into the step's phase only; the whole-cycle summary is the sum of the phases (below).
        accumulate(phase >= 0 ? res.phases[phase] : res.total, op, dt, step_distance, deficit, fuel_map_rate * dt,
                   fuel_rate * dt, co2_rate * dt, shifted);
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
    for (const auto& p : res.phases) merge(res.total, p);
    finish(res.total);
    res.total.fuel_map_outside_steps = solver.fuel_map_outside_steps();
    for (auto& p : res.phases) finish(p);
    return res;
}

namespace {

template <class E>
struct Choice {
    const char* name;
    E value;
};

template <class E, std::size_t N>
void choose(E& out, const std::string& key, const std::string& value, const Choice<E> (&choices)[N]) {
    std::string names;
    for (const auto& c : choices) {
        if (value == c.name) {
            out = c.value;
            return;
        }
        names += std::string(names.empty() ? "" : ", ") + c.name;
    }
    throw InputError("model." + key, "must be one of " + names + ", got \"" + value + "\"");
}

template <class E, std::size_t N>
const char* name_of(E value, const Choice<E> (&choices)[N]) {
    for (const auto& c : choices)
        if (c.value == value) return c.name;
    return "?";
}

const Choice<RollingResistanceModel> kRolling[] = {{"paper", RollingResistanceModel::Paper}, {"vecto_axles", RollingResistanceModel::VectoAxles}};
const Choice<AirDragModel> kAir[] = {{"paper", AirDragModel::Paper}, {"vecto", AirDragModel::Vecto}};
const Choice<EngineInertiaModel> kInertia[] = {{"file", EngineInertiaModel::File}, {"vecto", EngineInertiaModel::Vecto}};
const Choice<MapLookup> kLookup[] = {{"bilinear", MapLookup::Bilinear}, {"vecto_triangulated", MapLookup::VectoTriangulated}};
const Choice<Co2Basis> kCo2[] = {{"paper", Co2Basis::Paper}, {"vecto_3.0.1", Co2Basis::Vecto301}, {"vecto_2.2", Co2Basis::Vecto22}};
const Choice<StepScheme> kStep[] = {{"mean_speed", StepScheme::MeanSpeed}, {"vecto_end_of_step", StepScheme::VectoEndOfStep}};
const Choice<ClutchModel> kClutch[] = {{"paper", ClutchModel::Paper}, {"vecto", ClutchModel::Vecto}};
const Choice<WhtcWeighting> kWhtc[] = {{"by_phase", WhtcWeighting::ByPhase}, {"weights", WhtcWeighting::Weights}};
const Choice<bool> kBool[] = {{"true", true}, {"false", false}};

}  // namespace

ModelOptions model_preset(const std::string& name) {
    ModelOptions m;
    if (name == "paper") return m;
    if (name != "vecto") throw InputError("model", "must be paper or vecto, got \"" + name + "\"");
    m.rolling_resistance = RollingResistanceModel::VectoAxles;
    m.air_drag = AirDragModel::Vecto;
    m.engine_inertia = EngineInertiaModel::Vecto;
    m.loss_maps = MapLookup::VectoTriangulated;
    m.fuel_map = MapLookup::VectoTriangulated;
    m.co2 = Co2Basis::Vecto301;
    m.step = StepScheme::VectoEndOfStep;
    m.clutch = ClutchModel::Vecto;
    m.whtc = WhtcWeighting::Weights;
    return m;
}

void set_model_option(ModelOptions& m, const std::string& key, const std::string& value) {
    if (key == "rolling_resistance") return choose(m.rolling_resistance, key, value, kRolling);
    if (key == "air_drag") return choose(m.air_drag, key, value, kAir);
    if (key == "engine_inertia") return choose(m.engine_inertia, key, value, kInertia);
    if (key == "loss_maps") return choose(m.loss_maps, key, value, kLookup);
    if (key == "fuel_map") return choose(m.fuel_map, key, value, kLookup);
    if (key == "co2") return choose(m.co2, key, value, kCo2);
    if (key == "step") return choose(m.step, key, value, kStep);
    if (key == "clutch") return choose(m.clutch, key, value, kClutch);
    if (key == "whtc") return choose(m.whtc, key, value, kWhtc);
    if (key == "impose_gears") return choose(m.impose_gears, key, value, kBool);
    if (key == "gearbox_inertia_kgm2") {
        char* end = nullptr;
        const double v = std::strtod(value.c_str(), &end);
        if (value.empty() || *end != '\0' || !(v >= 0 && v < 100)) throw InputError("model." + key, "must be a number in [0, 100)");
        m.gearbox_inertia_kgm2 = v;
        return;
    }
    throw InputError("model." + key, "unknown model option (rolling_resistance, air_drag, engine_inertia, loss_maps, fuel_map, "
                                     "co2, step, clutch, whtc, impose_gears, gearbox_inertia_kgm2)");
}

void set_whtc_weights(Options& o, double urban, double rural, double motorway) {
    for (double w : {urban, rural, motorway})
        if (!(w >= 0 && w <= 1)) throw InputError("whtc_weights", "each weight must lie in [0, 1]");
    if (std::abs(urban + rural + motorway - 1) > 1e-9) throw InputError("whtc_weights", "must sum to 1");
    o.whtc_weight_urban = urban, o.whtc_weight_rural = rural, o.whtc_weight_motorway = motorway;
}

void set_model(Options& o, const std::string& preset, const std::vector<std::pair<std::string, std::string>>& overrides) {
    o.model = model_preset(preset);
    for (const auto& [key, value] : overrides) set_model_option(o.model, key, value);
}

std::vector<std::pair<std::string, std::string>> describe(const ModelOptions& m) {
    char inertia[32];
    std::snprintf(inertia, sizeof inertia, "%g", m.gearbox_inertia_kgm2);
    return {{"rolling_resistance", name_of(m.rolling_resistance, kRolling)}, {"air_drag", name_of(m.air_drag, kAir)},
            {"engine_inertia", name_of(m.engine_inertia, kInertia)},     {"loss_maps", name_of(m.loss_maps, kLookup)},
            {"fuel_map", name_of(m.fuel_map, kLookup)},                   {"co2", name_of(m.co2, kCo2)},
            {"step", name_of(m.step, kStep)},                             {"clutch", name_of(m.clutch, kClutch)},
            {"whtc", name_of(m.whtc, kWhtc)},                             {"impose_gears", m.impose_gears ? "true" : "false"},
            {"gearbox_inertia_kgm2", inertia}};
}

const char* energy_term_name(int term) {
    static const char* names[kEnergyTermCount] = {
        "air_drag", "rolling_resistance", "grade", "acceleration", "wheel_inertia", "brake",
        "axle_loss", "retarder_loss", "gearbox_loss", "gearbox_inertia", "clutch_loss", "engine_inertia", "auxiliaries",
        "traction_shortfall"};
    return term >= 0 && term < kEnergyTermCount ? names[term] : "?";
}

const char* step_column_name(int c) {
    static const char* names[kStepColumnCount] = {
        "time_s", "step_duration_s", "distance_m", "target_speed_kmh", "speed_kmh", "acceleration_mps2",
        "grade_percent", "phase", "gear", "clutch_state", "engine_speed_rpm", "engine_torque_nm",
        "full_load_torque_nm", "drag_torque_nm",
        "air_drag_kw", "rolling_resistance_kw", "grade_kw", "acceleration_kw", "wheel_inertia_kw", "brake_kw",
        "axle_loss_kw", "retarder_loss_kw", "gearbox_loss_kw", "gearbox_inertia_kw", "clutch_loss_kw", "engine_inertia_kw",
        "auxiliaries_kw", "traction_shortfall_kw",
        "engine_kw", "fuel_map_rate_g_per_s", "fuel_rate_g_per_s", "co2_rate_g_per_s", "speed_reduced"};
    return c >= 0 && c < kStepColumnCount ? names[c] : "?";
}

}  // namespace hes
