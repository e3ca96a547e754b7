// Inputs: the vehicle (validated in C++), the cycle from CSV text or numpy columns, the embedded
// defaults and the digest used to record them.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "hes/error.hpp"
#include "hes/units.hpp"
#include "hes/vehicle_document.hpp"
#include "register.hpp"

namespace hes_python {

namespace {
using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;
std::vector<double> to_vector(const DoubleArray& a) {
    if (a.ndim() != 1) throw hes::InputError("cycle", "columns must be one-dimensional");
    return std::vector<double>(a.data(), a.data() + a.size());
}
// A Python object tree (dict, list, str, number, bool, None; numpy scalars and arrays) as a JSON
// document, without writing JSON text.
nlohmann::json to_json(const py::handle& o, const std::string& path) {
    if (o.is_none()) return nullptr;
    if (PyBool_Check(o.ptr())) return o.cast<bool>();
    if (PyFloat_Check(o.ptr())) return PyFloat_AS_DOUBLE(o.ptr());
    if (PyLong_Check(o.ptr())) {
        int overflow = 0;
        const long long v = PyLong_AsLongLongAndOverflow(o.ptr(), &overflow);
        if (overflow) return o.cast<double>();
        return v;
    }
    if (PyUnicode_Check(o.ptr())) return o.cast<std::string>();
    if (PyDict_Check(o.ptr())) {
        nlohmann::json j = nlohmann::json::object();
        for (const auto& item : py::reinterpret_borrow<py::dict>(o)) {
            if (!PyUnicode_Check(item.first.ptr())) throw hes::InputError(path.empty() ? "vehicle" : path, "keys must be strings");
            const std::string key = item.first.cast<std::string>();
            j[key] = to_json(item.second, path.empty() ? key : path + "." + key);
        }
        return j;
    }
    if (PyList_Check(o.ptr()) || PyTuple_Check(o.ptr())) {
        nlohmann::json j = nlohmann::json::array();
        std::size_t i = 0;
        for (const auto& item : py::reinterpret_borrow<py::sequence>(o))
            j.push_back(to_json(item, path + "[" + std::to_string(i++) + "]"));
        return j;
    }
    if (py::hasattr(o, "tolist")) return to_json(o.attr("tolist")(), path);  // numpy scalars and arrays
    throw hes::InputError(path.empty() ? "vehicle" : path,
                          std::string("cannot be a JSON value (") + Py_TYPE(o.ptr())->tp_name + ")");
}

}  // namespace

void register_inputs(py::module_& m) {
    m.def("version", &hes::version);
    m.def("build_id", &hes::build_id);
    m.def("build_compiler", &hes::build_compiler);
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
        .def_property_readonly("rated_speed_rpm", [](const hes::Vehicle& v) { return v.engine.rated_speed * hes::kRadpsToRpm; })
        .def_property_readonly("max_power_kw", [](const hes::Vehicle& v) { return v.engine.max_power_w * 1e-3; })
        .def_property_readonly("gears", [](const hes::Vehicle& v) { return v.gearbox.gears.size(); })
        .def_property_readonly("final_drive_ratio", [](const hes::Vehicle& v) { return v.final_drive.ratio(); })
        .def_property_readonly("shift_thresholds", [](const hes::Vehicle& v) {
            std::vector<std::pair<double, double>> t;
            for (const auto& s : v.gearbox.shift) t.emplace_back(s.upshift_threshold, s.downshift_threshold);
            return t;
        });
    py::class_<hes::Cycle>(m, "Cycle")
        .def_property_readonly("steps", &hes::Cycle::steps)
        .def_readonly("phase_names", &hes::Cycle::phase_names);

    m.def("load_vehicle_json", &hes::load_vehicle_json, py::arg("text"));
    m.def(
        "load_vehicle_dict",
        [](const py::dict& d) {
            const nlohmann::json doc = to_json(d, "");
            py::gil_scoped_release release;
            // The digest recorded for the input: SHA-256 of the document's compact JSON form.
            return std::make_pair(hes::load_vehicle_document(doc), hes::sha256_hex(doc.dump()));
        },
        py::arg("vehicle"), "Validates a vehicle given as a dict (no JSON text in between); returns it and its digest.");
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
}

}  // namespace hes_python
