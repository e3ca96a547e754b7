// Preparing a vehicle once for many runs (triangulations, per-axle rolling resistance, crosswind
// table, engine inertia, clutch constants), its parameter variants, and simulate_many's thread
// pool.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <mutex>
#include <thread>

#include "hes/error.hpp"
#include "hes/prepared.hpp"
#include "hes/simulator.hpp"
#include "hes/units.hpp"

namespace hes {

namespace {

// VECTO's inverse loss-map lookup (notes 4.3): points (w_in, T_out) -> T_in triangulated per
// stage; no loss outside the map.
std::shared_ptr<const TriangulatedMap> triangulate_stage(const GearStage& g, const std::string& field) {
    const RowMap& m = g.loss_map();
    std::vector<double> w, t_out, t_in;
    for (std::size_t r = 0; r < m.rows(); ++r)
        for (std::size_t i = m.row_begin(r); i < m.row_begin(r) + m.row_size(r); ++i) {
            w.push_back(m.row_s(r));
            t_out.push_back((m.x()[i] - m.z()[i]) * g.ratio());
            t_in.push_back(m.x()[i]);
        }
    return std::make_shared<const TriangulatedMap>(w, t_out, t_in, field);
}

Stage make_stage(const GearStage& g, MapLookup lookup, const std::string& field) {
    Stage s;
    s.gear = &g;
    s.ratio = g.ratio();
    s.loss = g.has_loss_map() ? StageLoss::RowMap : StageLoss::Efficiency;
    if (g.has_loss_map() && lookup == MapLookup::VectoTriangulated) {
        s.inverse = triangulate_stage(g, field);
        s.loss = StageLoss::Triangulated;
    }
    return s;
}

double rolling_resistance(const Vehicle& v, const ModelOptions& o, double mass_kg, double file_value) {
    if (o.rolling_resistance != RollingResistanceModel::VectoAxles) return file_value;
    if (v.axles.empty()) throw InputError("vehicle.axles", "needed by the model option rolling_resistance=vecto_axles");
    return vecto_rolling_resistance(v.axles, mass_kg);
}

void check_range(double v, const std::string& field, double lo, double hi) {
    if (!(v >= lo && v <= hi))
        throw InputError(field, "must lie in [" + number_text(lo) + ", " + number_text(hi) + "], got " + number_text(v));
}

// The final drive rebuilt with another ratio, as the vehicle file with that ratio would give it.
GearStage with_ratio(const GearStage& g, double ratio) {
    if (!g.has_loss_map()) return GearStage::with_efficiency(ratio, g.efficiency());
    const RowMap& m = g.loss_map();
    std::vector<double> w, t_in, loss;
    for (std::size_t r = 0; r < m.rows(); ++r)
        for (std::size_t i = m.row_begin(r); i < m.row_begin(r) + m.row_size(r); ++i)
            w.push_back(m.row_s(r)), t_in.push_back(m.x()[i]), loss.push_back(m.z()[i]);
    return GearStage::with_loss_map(ratio, w, t_in, loss, "final_drive.loss_map");
}

void check_variant(const Variant& x) {
    if (x.payload_fraction >= 0) check_range(x.payload_fraction, "payload_fraction", 0.0, 1.0);
    if (x.passengers > 1000) throw InputError("passengers", "must be a whole number in [0, 1000]");
    if (x.cda_m2 != 0) check_range(x.cda_m2, "cda_m2", 0.1, 30.0);
    if (x.rolling_resistance_coefficient != 0)
        check_range(x.rolling_resistance_coefficient, "rolling_resistance_coefficient", 1e-4, 0.1);
    if (x.final_drive_ratio != 0) check_range(x.final_drive_ratio, "final_drive_ratio", 0.1, 50.0);  // the file's rule
}

// Roots of P(w) = w (t0 + s (w - w0)) = target on [w0, w1], the lowest (or highest) first.
double power_crossing(double w0, double t0, double w1, double t1, double target, bool highest, bool& found) {
    const double s = (t1 - t0) / (w1 - w0);
    const double a = s, b = t0 - s * w0, c = -target;
    double r[2];
    int n = 0;
    if (std::abs(a) < 1e-12) {
        if (b != 0) r[n++] = -c / b;
    } else {
        const double d = b * b - 4 * a * c;
        if (d >= 0) {
            const double q = std::sqrt(d);
            r[n++] = (-b - q) / (2 * a), r[n++] = (-b + q) / (2 * a);
            if (r[0] > r[1]) std::swap(r[0], r[1]);
        }
    }
    found = false;
    double best = 0;
    for (int i = 0; i < n; ++i) {
        const double x = r[i];
        if (x < w0 - 1e-9 || x > w1 + 1e-9) continue;
        if (!found || (highest ? x > best : x < best)) best = x, found = true;
    }
    return std::min(std::max(best, w0), w1);
}

// The speed at which the torque integral from the curve's first point reaches `area` (exact on
// sloped segments, where 3.0.1's own formula drops a term: notes 5.2).
double speed_at_area(const std::vector<double>& w, const std::vector<double>& t, double area) {
    double acc = 0;
    for (std::size_t i = 0; i + 1 < w.size(); ++i) {
        const double dw = w[i + 1] - w[i], seg = 0.5 * (t[i] + t[i + 1]) * dw;
        if (acc + seg >= area) {
            const double need = area - acc, s = (t[i + 1] - t[i]) / dw;
            // need = t_i x + s x^2 / 2 for x = n - w_i in [0, dw].
            const double x = std::abs(s) < 1e-12 ? need / t[i] : (-t[i] + std::sqrt(t[i] * t[i] + 2 * s * need)) / s;
            return w[i] + std::min(std::max(x, 0.0), dw);
        }
        acc += seg;
    }
    return w.back();
}

double area_between(const Curve1D& fl, double a, double b) {
    const auto& w = fl.x();
    double sum = 0;
    for (std::size_t i = 0; i + 1 < w.size(); ++i) {
        const double lo = std::max(a, w[i]), hi = std::min(b, w[i + 1]);
        if (hi > lo) sum += 0.5 * (fl(lo) + fl(hi)) * (hi - lo);
    }
    return sum;
}

}  // namespace

void derive_road_constants(RoadLoadParams& r) {
    // The products in the order road_forces() multiplies them, so the forces keep their bits.
    r.rolling_force_n = r.rolling_resistance_coefficient * r.mass_kg * kGravity;
    r.weight_n = r.mass_kg * kGravity;
    r.air_drag_n_s2pm2 = 0.5 * kAirDensity * r.cda_m2;
}

double ShiftLine::speed_at(double t) const {
    const std::size_t n = torque_nm.size();
    std::size_t i = 0;
    while (i + 2 < n && t > torque_nm[i + 1]) ++i;
    const double t0 = torque_nm[i], t1 = torque_nm[i + 1];
    return speed[i] + (t - t0) / (t1 - t0) * (speed[i + 1] - speed[i]);
}

PolygonCorners polygon_corners(const Curve1D& fl, double idle) {
    const auto& w = fl.x();
    const auto& t = fl.y();
    PolygonCorners c;
    for (std::size_t i = 0; i < w.size(); ++i) c.t_max = std::max(c.t_max, t[i]), c.p_max = std::max(c.p_max, t[i] * w[i]);
    for (std::size_t i = 0; i + 1 < w.size(); ++i) {  // interior maxima of w T(w)
        const double s = (t[i + 1] - t[i]) / (w[i + 1] - w[i]);
        if (s < 0) {
            const double x = (s * w[i] - t[i]) / (2 * s);
            if (x > w[i] && x < w[i + 1]) c.p_max = std::max(c.p_max, x * (t[i] + s * (x - w[i])));
        }
    }
    bool found = false;
    c.n_lo = w.front();
    if (t[0] * w[0] < 0.55 * c.p_max) {
        for (std::size_t i = 0; i + 1 < w.size() && !found; ++i)
            c.n_lo = power_crossing(w[i], t[i], w[i + 1], t[i + 1], 0.55 * c.p_max, false, found);
    }
    found = false;
    c.n_95h = w.back();
    if (t.back() * w.back() < 0.95 * c.p_max) {
        for (std::size_t i = w.size() - 1; i > 0 && !found; --i)
            c.n_95h = power_crossing(w[i - 1], t[i - 1], w[i], t[i], 0.95 * c.p_max, true, found);
    }
    c.n_pref = speed_at_area(w, t, 0.51 * area_between(fl, idle, c.n_95h));
    return c;
}

ShiftPolygon computed_polygon(const Curve1D& fl, double idle) {
    const PolygonCorners c = polygon_corners(fl, idle);
    ShiftPolygon p;
    p.idle = idle, p.top = c.n_95h;
    p.down.torque_nm = {0.0, c.t_max * idle / (c.n_pref + c.n_lo - idle), c.t_max};
    p.down.speed = {idle, idle, 0.5 * (c.n_pref + c.n_lo)};
    p.up.torque_nm = {0.0, c.t_max * (c.n_pref - idle) / (c.n_95h - idle), c.t_max};
    p.up.speed = {c.n_pref, c.n_pref, c.n_95h};
    return p;
}

std::shared_ptr<const PreparedVehicle> prepare(const Vehicle& vehicle, const Options& options) {
    if (vehicle.gearbox.gears.empty()) throw InputError("gearbox.gears", "empty");
    auto p = std::make_shared<PreparedVehicle>();
    auto v = std::make_shared<const Vehicle>(vehicle);
    const ModelOptions& o = options.model;
    const Engine& e = v->engine;
    p->vehicle = v;
    p->options = options;
    p->payload_fraction = v->payload_fraction;
    p->passengers = v->passengers;
    p->payload_kg = v->payload_kg;

    RoadLoadParams& r = p->road;
    r.mass_kg = v->mass_kg;
    r.rolling_resistance_coefficient = rolling_resistance(*v, o, v->mass_kg, v->rolling_resistance_coefficient);
    r.cda_m2 = v->cda_m2;
    r.crosswind = std::shared_ptr<const Curve1D>(v, &v->crosswind_factor);  // aliasing: lives with the vehicle
    r.vecto_air_drag = o.air_drag == AirDragModel::Vecto;
    r.wheel_radius_m = v->wheel_radius_m;
    r.wheels_inertia_kgm2 = v->wheels_inertia_kgm2;
    derive_road_constants(r);

    p->final_drive = make_stage(v->final_drive, o.loss_maps, "final_drive.loss_map");
    for (std::size_t i = 0; i < v->gearbox.gears.size(); ++i)
        p->gears.push_back(make_stage(v->gearbox.gears[i], o.loss_maps, "gearbox.gears[" + std::to_string(i) + "].loss_map"));

    p->clutch.model = o.clutch;
    const double rated = e.rated_speed, idle = e.idle_speed;
    p->clutch.vecto_slip_k = 0.03 / ((idle + 0.03 * (rated - idle)) / rated);

    EngineParams& ep = p->engine;
    ep.engine = &v->engine;
    ep.inertia_kgm2 = o.engine_inertia == EngineInertiaModel::Vecto ? 1.3 + 0.41 + 0.27 * e.displacement_m3 * 1e3 : e.inertia_kgm2;
    ep.end_of_step = o.step == StepScheme::VectoEndOfStep;
    ep.aux_power_w = v->aux_power_w;
    ep.limits_share_axis = e.full_load_torque.same_axis(e.drag_torque);
    if (o.fuel_map == MapLookup::VectoTriangulated) {
        // VECTO triangulates (torque [Nm], speed [rpm]) raw: the units shape the triangles.
        const RowMap& m = e.fuel_map;
        std::vector<double> t, n, f;
        for (std::size_t row = 0; row < m.rows(); ++row)
            for (std::size_t i = m.row_begin(row); i < m.row_begin(row) + m.row_size(row); ++i)
                t.push_back(m.x()[i]), n.push_back(m.row_s(row) * kRadpsToRpm), f.push_back(m.z()[i]);
        ep.fuel_tri = std::make_shared<const TriangulatedMap>(t, n, f, "engine.fuel_map");
    }
    // VECTO's shift polygons (notes 5.2): the given ones, else computed from the full-load curve
    // (HES gears carry no full-load curve of their own, so every gear has the engine's). Built for
    // every prepared vehicle (a few vectors) so that any run may use VECTO's strategy.
    {
        const ShiftPolygon computed = computed_polygon(e.full_load_torque, e.idle_speed);
        for (std::size_t i = 0; i < v->gearbox.gears.size(); ++i) {
            const GivenShiftPolygon* given = i < v->gearbox.polygons.size() && !v->gearbox.polygons[i].torque_nm.empty()
                                                 ? &v->gearbox.polygons[i] : nullptr;
            if (!given) {
                p->shift_polygons.push_back(computed);
                continue;
            }
            ShiftPolygon g;
            g.idle = e.idle_speed;
            g.down.torque_nm = g.up.torque_nm = given->torque_nm;
            g.down.speed = given->downshift_speed;
            g.up.speed = given->upshift_speed;
            g.top = *std::max_element(given->upshift_speed.begin(), given->upshift_speed.end());
            p->shift_polygons.push_back(std::move(g));
        }
    }
    return p;
}

std::shared_ptr<const PreparedVehicle> prepare(const PreparedVehicle& base, const Variant& x) {
    check_variant(x);
    auto p = std::make_shared<PreparedVehicle>(base);  // shares every table
    const Vehicle& v = *base.vehicle;
    if (x.payload_fraction >= 0 || x.passengers >= 0) {
        if (x.payload_fraction >= 0) p->payload_fraction = x.payload_fraction;
        if (x.passengers >= 0) p->passengers = x.passengers;
        // As apply_loading computes it.
        p->payload_kg = v.max_payload_kg * p->payload_fraction + kPassengerMassKg * p->passengers;
        p->road.mass_kg = v.curb_mass_kg + p->payload_kg;
    }
    const double file_crr = x.rolling_resistance_coefficient > 0 ? x.rolling_resistance_coefficient : v.rolling_resistance_coefficient;
    p->road.rolling_resistance_coefficient = rolling_resistance(v, base.options.model, p->road.mass_kg, file_crr);
    if (x.cda_m2 > 0) {
        p->road.cda_m2 = x.cda_m2;
        // The declaration crosswind table is built from CdA (vehicle_json.cpp does the same).
        if (v.crosswind_model == "vecto_declaration")
            p->road.crosswind = std::make_shared<const Curve1D>(vecto_crosswind_factor(v.category, x.cda_m2));
    }
    derive_road_constants(p->road);
    if (x.final_drive_ratio > 0) {
        p->final_drive_gear = std::make_shared<const GearStage>(with_ratio(v.final_drive, x.final_drive_ratio));
        p->final_drive = make_stage(*p->final_drive_gear, base.options.model.loss_maps, "final_drive.loss_map");
    }
    return p;
}

Vehicle apply_variant(const Vehicle& vehicle, const Variant& x) {
    check_variant(x);
    Vehicle v = vehicle;
    LoadingOverride loading;  // a Variant's negative loading means "keep the vehicle's" (check_variant)
    if (x.payload_fraction >= 0) loading.payload_fraction = x.payload_fraction;
    if (x.passengers >= 0) loading.passengers = x.passengers;
    apply_loading(v, loading);
    if (x.cda_m2 > 0) {
        v.cda_m2 = x.cda_m2;
        if (v.crosswind_model == "vecto_declaration") v.crosswind_factor = vecto_crosswind_factor(v.category, v.cda_m2);
    }
    if (x.rolling_resistance_coefficient > 0) v.rolling_resistance_coefficient = x.rolling_resistance_coefficient;
    if (x.final_drive_ratio > 0) v.final_drive = with_ratio(v.final_drive, x.final_drive_ratio);
    return v;
}

namespace {

bool same_variant(const Variant& a, const Variant& b) {
    return a.payload_fraction == b.payload_fraction && a.passengers == b.passengers && a.cda_m2 == b.cda_m2 &&
           a.rolling_resistance_coefficient == b.rolling_resistance_coefficient && a.final_drive_ratio == b.final_drive_ratio;
}

}  // namespace

std::size_t run_count(const std::vector<const Cycle*>& cycles, const std::vector<Variant>& variants) {
    const std::size_t nc = cycles.size(), nv = variants.size();
    if (nc == 0) throw InputError("cycles", "no cycle given");
    if (nc > 1 && nv > 1 && nc != nv)
        throw InputError("variants", "give one cycle, one variant, or as many variants as cycles (" + std::to_string(nc) +
                                         " cycles, " + std::to_string(nv) + " variants)");
    return std::max(nc, nv);
}

std::size_t for_each_run(const PreparedVehicle& prepared, const std::vector<const Cycle*>& cycles,
                         const std::vector<Variant>& variants, unsigned threads, const RunFunction& run) {
    const std::size_t runs = run_count(cycles, variants);
    const std::size_t nc = cycles.size(), nv = variants.size();
    for (const Variant& x : variants) check_variant(x);
    if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
    threads = static_cast<unsigned>(std::min<std::size_t>(threads, runs));
    // One variant for every run: prepared once, shared by all (its tables are immutable).
    std::shared_ptr<const PreparedVehicle> shared;
    if (nv == 1) shared = prepare(prepared, variants[0]);

    std::atomic<std::size_t> next{0};
    std::exception_ptr error;
    std::size_t error_at = runs;
    std::mutex error_mutex;
    auto work = [&] {
        // Per thread: the last variant prepared, kept while the next runs ask the same one (a
        // sweep's table often repeats a variant; a batch gives every run its own copy of it).
        std::shared_ptr<const PreparedVehicle> last;
        const Variant* last_variant = nullptr;
        for (std::size_t i; (i = next.fetch_add(1, std::memory_order_relaxed)) < runs;) {
            try {
                const Cycle& c = *cycles[nc == 1 ? 0 : i];
                if (nv == 0) {
                    run(i, prepared, c);
                } else if (shared) {
                    run(i, *shared, c);
                } else {
                    const Variant& x = variants[i];
                    if (!last_variant || !same_variant(*last_variant, x)) {
                        last.reset();  // a failed prepare leaves nothing to reuse
                        last_variant = nullptr;
                        last = prepare(prepared, x);
                        last_variant = &x;
                    }
                    run(i, *last, c);
                }
            } catch (...) {
                std::lock_guard<std::mutex> lock(error_mutex);
                if (i < error_at) error_at = i, error = std::current_exception();  // the first in input order
            }
        }
    };
    if (threads <= 1) {
        work();
    } else {
        std::vector<std::thread> pool;
        pool.reserve(threads);
        for (unsigned t = 0; t < threads; ++t) pool.emplace_back(work);
        for (auto& t : pool) t.join();
    }
    if (error) std::rethrow_exception(error);
    return runs;
}

std::vector<Result> simulate_many(const PreparedVehicle& prepared, const std::vector<const Cycle*>& cycles,
                                  const std::vector<Variant>& variants, unsigned threads, bool record_steps) {
    std::vector<Result> results(run_count(cycles, variants));
    for_each_run(prepared, cycles, variants, threads, [&](std::size_t i, const PreparedVehicle& v, const Cycle& c) {
        results[i] = simulate(v, c, record_steps);
    });
    return results;
}

}  // namespace hes
