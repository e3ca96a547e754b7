// hes._core: the thin pybind11 layer over the C++ core. Validation and every number come from
// C++; Python only moves data in and out.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "hes/error.hpp"
#include "hes/run.hpp"

namespace py = pybind11;

namespace {
using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;
std::vector<double> to_vector(const DoubleArray& a) {
    if (a.ndim() != 1) throw hes::InputError("cycle", "columns must be one-dimensional");
    return std::vector<double>(a.data(), a.data() + a.size());
}
}  // namespace

PYBIND11_MODULE(_core, m) {
    m.doc() = "HES simulation core (C++)";
    static py::exception<hes::InputError> input_error(m, "InputError", PyExc_ValueError);
    py::register_exception_translator([](std::exception_ptr p) {
        try {
            if (p) std::rethrow_exception(p);
        } catch (const hes::InputError& e) {
            // The field and reason travel as attributes so callers need not parse the message.
            py::object type = input_error;
            py::object instance = type(py::str(e.what()));
            instance.attr("field") = e.field();
            instance.attr("reason") = e.reason();
            PyErr_SetObject(type.ptr(), instance.ptr());
        }
    });

    m.def("version", &hes::version);
    m.def(
        "raise_input_error", [](const std::string& field, const std::string& reason) { throw hes::InputError(field, reason); },
        "Raises hes.InputError from Python-side checks, so every input error has one type and shape.");
    m.def("sha256_hex", [](py::bytes b) { return hes::sha256_hex(std::string(b)); });
    m.def("default_vehicle_json", [] { return py::bytes(hes::default_vehicle_json()); });
    m.def("default_cycle_csv", [] { return py::bytes(hes::default_cycle_csv()); });
    m.def("default_vehicle_name", &hes::default_vehicle_name);
    m.def("default_cycle_name", &hes::default_cycle_name);

    py::class_<hes::Vehicle>(m, "Vehicle")
        .def_readonly("name", &hes::Vehicle::name)
        .def_property_readonly("category", [](const hes::Vehicle& v) { return hes::to_string(v.category); })
        .def_property_readonly("bus_service", [](const hes::Vehicle& v) { return hes::to_string(v.bus_service); })
        .def_property_readonly("fuel", [](const hes::Vehicle& v) { return hes::to_string(v.engine.fuel); })
        .def_readonly("curb_mass_kg", &hes::Vehicle::curb_mass_kg)
        .def_readonly("max_payload_kg", &hes::Vehicle::max_payload_kg)
        .def_readonly("payload_fraction", &hes::Vehicle::payload_fraction)
        .def_readonly("passengers", &hes::Vehicle::passengers)
        .def_readonly("frontal_area_m2", &hes::Vehicle::frontal_area_m2)
        .def_readonly("cda_m2", &hes::Vehicle::cda_m2)
        .def_readonly("rolling_resistance_coefficient", &hes::Vehicle::rolling_resistance_coefficient)
        .def_readonly("wheels_inertia_kgm2", &hes::Vehicle::wheels_inertia_kgm2)
        .def_readonly("mass_kg", &hes::Vehicle::mass_kg)
        .def_readonly("payload_kg", &hes::Vehicle::payload_kg)
        .def_readonly("wheel_radius_m", &hes::Vehicle::wheel_radius_m)
        .def_property_readonly("rated_speed_rpm", [](const hes::Vehicle& v) { return v.engine.rated_speed * 30 / M_PI; })
        .def_property_readonly("max_power_kw", [](const hes::Vehicle& v) { return v.engine.max_power_w * 1e-3; })
        .def_property_readonly("gears", [](const hes::Vehicle& v) { return v.gearbox.gears.size(); })
        .def_property_readonly("shift_thresholds", [](const hes::Vehicle& v) {
            std::vector<std::pair<double, double>> t;
            for (const auto& s : v.gearbox.shift) t.emplace_back(s.upshift_threshold, s.downshift_threshold);
            return t;
        });
    py::class_<hes::Cycle>(m, "Cycle")
        .def_property_readonly("steps", &hes::Cycle::steps)
        .def_readonly("phase_names", &hes::Cycle::phase_names);

    m.def("load_vehicle_json", &hes::load_vehicle_json, py::arg("text"));
    m.def("parse_cycle_csv", &hes::parse_cycle_csv, py::arg("text"), py::arg("source") = "cycle");
    m.def(
        "build_cycle",
        [](const DoubleArray& t, const DoubleArray& v, const DoubleArray& grade, const DoubleArray& altitude,
           std::vector<std::string> phase, const std::string& source, const DoubleArray& gear) {
            hes::CycleColumns c{to_vector(t), to_vector(v), to_vector(grade), to_vector(altitude), std::move(phase), to_vector(gear)};
            return hes::build_cycle(c, source);
        },
        py::arg("time_s"), py::arg("speed_kmh"), py::arg("grade_percent"), py::arg("altitude_m"), py::arg("phase"),
        py::arg("source") = "cycle", py::arg("gear") = DoubleArray(0));

    py::class_<hes::RunOutput>(m, "RunOutput")
        .def("summary_json", &hes::summary_json)
        .def("summary_text", &hes::summary_text)
        .def("steps_csv", &hes::steps_csv)
        .def("write", [](const hes::RunOutput& o, const std::string& dir) { hes::write_outputs(dir, o); })
        .def_property_readonly("steps", [](const hes::RunOutput& o) { return o.result.steps; })
        .def_readonly("phase_names", &hes::RunOutput::phase_names)
        .def_property_readonly("step_columns", [](const hes::RunOutput&) {
            std::vector<std::string> names;
            for (int c = 0; c < hes::kStepColumnCount; ++c) names.emplace_back(hes::step_column_name(c));
            return names;
        });

    m.def(
        "run_loaded",
        [](const hes::Vehicle& vehicle, const hes::Cycle& cycle, const std::vector<std::tuple<std::string, std::string, std::string>>& inputs,
           double payload_fraction, int passengers, bool record_steps, std::tuple<double, double, double> whtc,
           const std::string& model, const std::vector<std::pair<std::string, std::string>>& model_options) {
            std::vector<hes::InputRecord> records;
            for (const auto& [role, source, sha] : inputs) records.push_back({role, source, sha});
            hes::Options o;
            o.record_steps = record_steps;
            hes::set_whtc_weights(o, std::get<0>(whtc), std::get<1>(whtc), std::get<2>(whtc));
            hes::set_model(o, model, model_options);
            py::gil_scoped_release release;  // the simulation touches no Python object
            return hes::run_loaded(vehicle, cycle, std::move(records), {payload_fraction, passengers}, o);
        },
        py::arg("vehicle"), py::arg("cycle"), py::arg("inputs"), py::arg("payload_fraction") = -1.0,
        py::arg("passengers") = -1, py::arg("record_steps") = true,
        py::arg("whtc_weights_outside_phases") = std::make_tuple(1.0 / 3, 1.0 / 3, 1.0 / 3), py::arg("model") = "paper",
        py::arg("model_options") = std::vector<std::pair<std::string, std::string>>{});
    m.def(
        "run_files",
        [](const std::string& vehicle_path, const std::string& cycle_path, double payload_fraction, int passengers,
           bool record_steps, const std::string& model, const std::vector<std::pair<std::string, std::string>>& model_options,
           const std::vector<double>& whtc) {
            hes::RunRequest rq;
            rq.vehicle_path = vehicle_path;
            rq.cycle_path = cycle_path;
            rq.loading = {payload_fraction, passengers};
            rq.options.record_steps = record_steps;
            hes::set_model(rq.options, model, model_options);
            if (whtc.size() == 3) hes::set_whtc_weights(rq.options, whtc[0], whtc[1], whtc[2]);
            else if (!whtc.empty()) throw hes::InputError("whtc_weights", "needs three weights: urban rural motorway");
            py::gil_scoped_release release;
            return hes::run(rq);
        },
        py::arg("vehicle_path") = "", py::arg("cycle_path") = "", py::arg("payload_fraction") = -1.0,
        py::arg("passengers") = -1, py::arg("record_steps") = true, py::arg("model") = "paper",
        py::arg("model_options") = std::vector<std::pair<std::string, std::string>>{},
        py::arg("whtc_weights_outside_phases") = std::vector<double>{});
}
