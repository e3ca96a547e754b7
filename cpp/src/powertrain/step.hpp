// One step in one gear, backward along the chain: road load -> wheel -> final drive -> retarder
// -> gearbox -> clutch -> engine; then forward again where the engine motors on its drag curve or
// the clutch is open (the brakes take the rest). Gear 0 while moving is neutral, a step at rest
// is standstill. The ledger terms are booked by the stage they belong to.
#pragma once

#include <algorithm>
#include <cstring>

#include "clutch.hpp"
#include "engine.hpp"
#include "final_drive.hpp"
#include "fuel.hpp"
#include "gearbox.hpp"
#include "neutral.hpp"
#include "retarder.hpp"
#include "road_load.hpp"
#include "standstill.hpp"
#include "wheel.hpp"

namespace hes {

class Powertrain {
public:
    Powertrain(const PreparedVehicle& p, RunState& st) : p_(p), v_(*p.vehicle), e_(*p.engine.engine), st_(st) {
        st_.cursors.gears.resize(p.gears.size());
        st_.history.speed = e_.idle_speed;
    }

    const PreparedVehicle& prepared() const { return p_; }
    int gears() const { return static_cast<int>(p_.gears.size()); }

    // Per step: its length and the engine's history (the VECTO step scheme takes the inertia
    // power from consecutive end speeds; its idle controller needs the time since the gearbox
    // went to neutral and the engine power just before).
    void begin_step(double dt, const EngineHistory& h) {
        st_.step_dt = dt;
        st_.history = h;
    }

    // The step's length alone (a distance-based driver's search changes dt with the end speed).
    void set_step_dt(double dt) { st_.step_dt = dt; }

    // At rest the engine idles: the same point step after step, except through the VECTO step
    // scheme's inertia term (the engine speed before, the step's length). Solved once per such
    // pair, and its fuel rate (fuel_rate_at_rest) looked up once.
    const OperatingPoint& standstill() {
        const bool eos = p_.engine.end_of_step;
        const double speed = eos ? st_.history.speed : 0.0, dt = eos ? st_.step_dt : 0.0;
        if (!rest_.known || !same_bits(speed, rest_.speed) || !same_bits(dt, rest_.dt)) {
            rest_.op = hes::standstill(p_.engine, st_);
            rest_.known = true, rest_.fuel_known = false;
            rest_.speed = speed, rest_.dt = dt;
        }
        return rest_.op;
    }
    // fuel_rate(standstill()), right after standstill().
    double fuel_rate_at_rest() {
        if (!rest_.fuel_known) {
            const int outside = st_.fuel_map_outside_steps;
            rest_.fuel = fuel_map_rate(p_.engine, rest_.op, st_);
            rest_.outside = st_.fuel_map_outside_steps - outside;
            rest_.fuel_known = true;
        } else {
            st_.fuel_map_outside_steps += rest_.outside;  // counted per step, as a lookup would
        }
        return rest_.fuel;
    }

    // The engine speed at the end of the previous step (what the VECTO step scheme's inertia uses).
    double history_speed() const { return st_.history.speed; }

    double fuel_rate(const OperatingPoint& op) { return fuel_map_rate(p_.engine, op, st_); }

    // gear 0 while moving: neutral (an imposed gear sequence's traction interruption).
    OperatingPoint solve(double v0, double v1, double dt, const Slope& grade, int gear) {
        OperatingPoint op;
        solve_into(op, v0, v1, dt, grade, gear);
        return op;
    }

    // solve() into an existing point (the hot path: no copy of the point). With engine_inertia
    // false the engine's own inertia is left out (no torque for its speed change): what a gear
    // can sustain, not the one-step transient of a shift (the full-load fallback's gear choice).
    void solve_into(OperatingPoint& op, double v0, double v1, double dt, const Slope& grade, int gear,
                    bool engine_inertia = true) {
        StepKinematics k;
        k.v0 = v0, k.v1 = v1, k.dt = dt;
        k.vm = 0.5 * (v0 + v1);
        if (k.vm <= 0) {
            op = standstill();
            return;
        }
        k.a = (v1 - v0) / dt;
        k.v_drive = p_.engine.end_of_step ? v1 : k.vm;
        Cursors& cur = st_.cursors;

        const RoadForces forces = road_forces(p_.road, k, grade, cur.crosswind);
        // In a gear every field of the point is written below; only neutral leaves some at zero.
        if (gear == 0) op = OperatingPoint{};
        op.gear = gear;
        op.p[kTractionShortfall] = 0;
        op.fuel_cut = false;
        book_road_loads(forces, k.v_drive, op);
        const WheelDemand wheel = wheel_demand(p_.road, k, forces, op);
        op.p[kAuxiliaries] = p_.engine.aux_power_w;

        const Stage& fd = p_.final_drive;
        const double w_fd_in = final_drive_input_speed(fd, wheel);
        const double t_ret_out = retarder_torque(v_.retarder, RetarderPosition::GearboxOutput, w_fd_in, cur.retarder);
        if (gear == 0) {
            neutral(p_, st_, op, wheel, w_fd_in, t_ret_out);
            return;
        }

        const Stage& gb = p_.gears[gear - 1];
        StageCursor& gb_cur = cur.gears[gear - 1];
        const GearboxShaft shaft = gearbox_input(fd, gb, w_fd_in, wheel.acceleration, p_.options.model.gearbox_inertia_kgm2);
        const double w_gb_in = shaft.speed;
        const double t_ret_in = retarder_torque(v_.retarder, RetarderPosition::GearboxInput, w_gb_in, cur.retarder);

        // Backward from the wheel to the clutch.
        double t_fd_in = stage_input(fd, w_fd_in, wheel.torque, cur.final_drive);
        double t_gb_out = t_fd_in + t_ret_out;
        double t_gb_in = stage_input(gb, w_gb_in, t_gb_out, gb_cur);
        double t_clutch = t_gb_in + t_ret_in + shaft.inertia_torque;  // driveline side of the clutch
        op.gearbox_input_speed = w_gb_in;

        const ClutchState_ cl = clutch(p_.clutch, e_, w_gb_in, shaft.acceleration, t_clutch);
        op.clutch = cl.state;
        op.engine_speed = cl.engine_speed;
        const double torque_factor = cl.torque_factor;
        const double w_e = op.engine_speed;
        const double t_aux = p_.engine.aux_power_w / w_e;
        const double t_inertia =
            engine_inertia ? engine_inertia_torque(p_.engine, w_e, st_.history.speed, dt, cl.engine_acceleration) : 0.0;
        engine_torque_limits(p_.engine, w_e, gb_cur, op.full_load, op.drag);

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
        double t_fd_out = wheel.torque;
        if (forward) {
            t_gb_in = t_clutch - t_ret_in - shaft.inertia_torque;
            t_gb_out = stage_output(gb, w_gb_in, t_gb_in, gb_cur);
            t_fd_in = t_gb_out - t_ret_out;
            t_fd_out = stage_output(fd, w_fd_in, t_fd_in, cur.final_drive);
            t_brake = std::max(0.0, t_fd_out - wheel.torque);
            t_fd_out = wheel.torque + t_brake;
        }
        op.clutch_torque = t_clutch;
        op.engine_torque = t_engine_side + t_inertia + t_aux;

        op.p[kBrake] = t_brake * wheel.speed;
        book_axle_loss(t_fd_in, w_fd_in, t_fd_out, wheel.speed, op);
        op.p[kRetarderLoss] = t_ret_out * w_fd_in + t_ret_in * w_gb_in;
        book_gearbox(t_gb_in, w_gb_in, t_gb_out, w_fd_in, shaft.inertia_torque, op);
        op.p[kClutchLoss] = t_engine_side * w_e - t_clutch * w_gb_in;
        op.p[kEngineInertia] = t_inertia * w_e;
        op.p_engine = op.engine_torque * w_e;
        op.feasible = op.engine_torque <= op.full_load * (1 + 1e-12) && w_e <= e_.max_speed * (1 + 1e-12);
    }

private:
    static bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

    struct Rest {
        bool known = false, fuel_known = false;
        double speed = 0, dt = 0;  // the key (0 without the VECTO step scheme)
        OperatingPoint op;
        double fuel = 0;
        int outside = 0;  // whether the lookup fell outside a triangulated fuel map
    };

    const PreparedVehicle& p_;
    const Vehicle& v_;
    const Engine& e_;
    RunState& st_;
    Rest rest_;
};

}  // namespace hes
