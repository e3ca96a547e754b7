// Inputs: the vehicle (validated in C++), the cycle from CSV text or numpy columns, the embedded
// defaults and the digest used to record them.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <cstring>
#include <string_view>
#include <utility>
#include <vector>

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
// Where a value sits in the tree ("axles[1].tyre"), kept as a chain of the parents' keys and
// indices and written out only for an error message: building the text for each of a vehicle's
// thousands of map values cost more than the conversion itself.
struct TreePath {
    const TreePath* parent;
    std::string_view key;  // a dict entry's key, or
    std::size_t index;     // a list element's index
    bool is_index;

    std::string text() const {
        std::string parent_text = parent ? parent->text() : std::string();
        if (!is_index) return parent_text.empty() ? std::string(key) : parent_text + "." + std::string(key);
        return parent_text + "[" + std::to_string(index) + "]";
    }
    std::string field() const {  // the field an error names ("vehicle" at the root)
        const std::string t = text();
        return t.empty() ? "vehicle" : t;
    }
};

// A Python object tree (dict, list, str, number, bool, None; numpy scalars and arrays) as a JSON
// document, without writing JSON text.
nlohmann::json to_json(const py::handle& o, const TreePath* path) {
    PyObject* p = o.ptr();
    if (PyFloat_CheckExact(p)) return PyFloat_AS_DOUBLE(p);  // most values of a vehicle: map points
    if (p == Py_None) return nullptr;
    if (PyBool_Check(p)) return p == Py_True;
    if (PyFloat_Check(p)) return PyFloat_AS_DOUBLE(p);
    if (PyLong_Check(p)) {
        int overflow = 0;
        const long long v = PyLong_AsLongLongAndOverflow(p, &overflow);
        if (!overflow) return v;
        // Beyond a long long: as a double, or bad input when beyond a double too (10**400 gave a
        // RuntimeError "Unable to cast Python instance of type <class 'int'>"; in a file it is
        // "number overflow", exit 2).
        const double d = PyLong_AsDouble(p);
        if (d == -1.0 && PyErr_Occurred()) {
            PyErr_Clear();
            throw hes::InputError(path ? path->field() : "vehicle", "is a whole number beyond a double");
        }
        return d;
    }
    if (PyUnicode_Check(p)) {
        Py_ssize_t size = 0;
        const char* utf8 = PyUnicode_AsUTF8AndSize(p, &size);
        if (!utf8) {  // a lone surrogate (a file name's undecodable byte): not text
            PyErr_Clear();
            throw hes::InputError(path ? path->field() : "vehicle", "is not valid Unicode text (a lone surrogate)");
        }
        return std::string(utf8, static_cast<std::size_t>(size));
    }
    if (PyDict_Check(p)) {
        nlohmann::json j = nlohmann::json::object();
        PyObject* key_object = nullptr;
        PyObject* value = nullptr;
        Py_ssize_t at = 0;
        while (PyDict_Next(p, &at, &key_object, &value)) {
            if (!PyUnicode_Check(key_object)) throw hes::InputError(path ? path->field() : "vehicle", "keys must be strings");
            Py_ssize_t size = 0;
            const char* utf8 = PyUnicode_AsUTF8AndSize(key_object, &size);
            if (!utf8) {
                PyErr_Clear();
                throw hes::InputError(path ? path->field() : "vehicle", "a key is not valid Unicode text (a lone surrogate)");
            }
            const std::string_view key(utf8, static_cast<std::size_t>(size));
            const TreePath here{path, key, 0, false};
            j[std::string(key)] = to_json(value, &here);
        }
        return j;
    }
    if (PyList_Check(p) || PyTuple_Check(p)) {
        const Py_ssize_t n = PySequence_Fast_GET_SIZE(p);
        nlohmann::json j = nlohmann::json::array();
        j.get_ref<nlohmann::json::array_t&>().reserve(static_cast<std::size_t>(n));
        for (Py_ssize_t i = 0; i < n; ++i) {
            const TreePath here{path, {}, static_cast<std::size_t>(i), true};
            j.push_back(to_json(PySequence_Fast_GET_ITEM(p, i), &here));
        }
        return j;
    }
    if (py::hasattr(o, "tolist")) return to_json(o.attr("tolist")(), path);  // numpy scalars and arrays
    throw hes::InputError(path ? path->field() : "vehicle",
                          std::string("cannot be a JSON value (") + Py_TYPE(p)->tp_name + ")");
}

// SHA-256 in hex by Python's hashlib (OpenSSL's vectorised code: about half the instructions of
// hes::sha256_hex, whose digests are the same; the C++ front ends use that one). Needs the GIL.
std::string hashlib_sha256_hex(const char* data, std::size_t size) {
    static const py::object* sha256 = new py::object(py::module_::import("hashlib").attr("sha256"));  // kept to exit
    return (*sha256)(py::memoryview::from_memory(data, static_cast<py::ssize_t>(size))).attr("hexdigest")().cast<std::string>();
}

// A vehicle dict as its document and the digest its input record carries: SHA-256 of the
// document's CBOR encoding (RFC 8949 as nlohmann::json writes it: object keys sorted, numbers in
// binary). Writing 4,700 numbers as JSON text for the digest had cost twice the validation.
std::pair<nlohmann::json, std::string> dict_document(const py::dict& d) {
    nlohmann::json doc = to_json(d, nullptr);
    const std::vector<std::uint8_t> cbor = nlohmann::json::to_cbor(doc);
    std::string digest = hashlib_sha256_hex(reinterpret_cast<const char*>(cbor.data()), cbor.size());
    return {std::move(doc), std::move(digest)};
}

struct VehicleDocument {  // a converted, not yet validated vehicle dict (load_vehicle_document)
    nlohmann::json doc;
};

// A vehicle dict seen before, recognised without its digest: hes.load_vehicle keeps a snapshot
// of a dict it loaded (its dicts and lists copied, its leaves shared) and compares the dict with
// it on the next call. Only exact dict, list, tuple, str, int, float, bool and None take part:
// the leaves are then immutable, so an edit in place shows as a changed container or another
// leaf object. Equal means the same document, hence the same CBOR form and digest: floats are
// compared bit for bit (0.0 and -0.0 differ), ints by value, a list and a tuple alike (both are
// JSON arrays), dict keys in any order.
constexpr int kSnapshotDepth = 64;  // deeper trees are not snapshotted (they take the digest path)

bool plain_leaf(PyObject* p) {
    return p == Py_None || p == Py_True || p == Py_False || PyFloat_CheckExact(p) || PyLong_CheckExact(p) ||
           PyUnicode_CheckExact(p);
}

// A new reference to the snapshot, or an empty object when the tree holds another type.
py::object snapshot(PyObject* p, int depth) {
    if (plain_leaf(p)) return py::reinterpret_borrow<py::object>(p);
    if (depth > kSnapshotDepth) return py::object();
    if (PyDict_CheckExact(p)) {
        py::dict out;
        PyObject* key = nullptr;
        PyObject* value = nullptr;
        Py_ssize_t at = 0;
        while (PyDict_Next(p, &at, &key, &value)) {
            if (!PyUnicode_CheckExact(key)) return py::object();
            py::object copy = snapshot(value, depth + 1);
            if (!copy) return py::object();
            if (PyDict_SetItem(out.ptr(), key, copy.ptr()) != 0) throw py::error_already_set();
        }
        return std::move(out);
    }
    if (PyList_CheckExact(p) || PyTuple_CheckExact(p)) {
        const Py_ssize_t n = PySequence_Fast_GET_SIZE(p);
        py::list out(n);
        for (Py_ssize_t i = 0; i < n; ++i) {
            py::object copy = snapshot(PySequence_Fast_GET_ITEM(p, i), depth + 1);
            if (!copy) return py::object();
            PyList_SET_ITEM(out.ptr(), i, copy.release().ptr());
        }
        return std::move(out);
    }
    return py::object();
}

bool same_as_snapshot(PyObject* a, PyObject* s, int depth) {
    if (a == s) return plain_leaf(a);  // the snapshot's containers are its own: only a leaf is shared
    if (plain_leaf(a)) {
        if (Py_TYPE(a) != Py_TYPE(s)) return false;
        if (PyFloat_CheckExact(a)) {
            const double x = PyFloat_AS_DOUBLE(a), y = PyFloat_AS_DOUBLE(s);
            return std::memcmp(&x, &y, sizeof x) == 0;
        }
        if (PyLong_CheckExact(a) || PyUnicode_CheckExact(a)) {
            const int equal = PyObject_RichCompareBool(a, s, Py_EQ);
            if (equal < 0) PyErr_Clear();
            return equal == 1;
        }
        return false;  // None, True, False: equal only as the same object
    }
    if (depth > kSnapshotDepth) return false;
    if (PyDict_CheckExact(a)) {
        if (!PyDict_CheckExact(s) || PyDict_GET_SIZE(a) != PyDict_GET_SIZE(s)) return false;
        PyObject* key = nullptr;
        PyObject* value = nullptr;
        Py_ssize_t at = 0;
        while (PyDict_Next(a, &at, &key, &value)) {
            if (!PyUnicode_CheckExact(key)) return false;
            PyObject* other = PyDict_GetItemWithError(s, key);  // borrowed
            if (!other) {
                PyErr_Clear();
                return false;
            }
            if (!same_as_snapshot(value, other, depth + 1)) return false;
        }
        return true;
    }
    if (PyList_CheckExact(a) || PyTuple_CheckExact(a)) {
        const Py_ssize_t n = PySequence_Fast_GET_SIZE(a);
        if (!PyList_CheckExact(s) || PyList_GET_SIZE(s) != n) return false;
        for (Py_ssize_t i = 0; i < n; ++i)
            if (!same_as_snapshot(PySequence_Fast_GET_ITEM(a, i), PyList_GET_ITEM(s, i), depth + 1)) return false;
        return true;
    }
    return false;
}

}  // namespace

void register_inputs(py::module_& m) {
    m.def("version", &hes::version);
    m.def("build_id", &hes::build_id);
    m.def("build_compiler", &hes::build_compiler);
    m.def("sha256_hex", [](const py::bytes& b) {
        char* data = nullptr;
        py::ssize_t size = 0;
        PyBytes_AsStringAndSize(b.ptr(), &data, &size);
        return hashlib_sha256_hex(data, static_cast<std::size_t>(size));
    }, py::arg("data"), "SHA-256 of the bytes in hex (the digest every input record carries).");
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
        .def_readonly("phase_names", &hes::Cycle::phase_names)
        .def_property_readonly("distance_based", &hes::Cycle::distance_based)
        // Distance cycles: the rows after VECTO's preprocessing (merged rows, stop rows) and the length.
        .def_property_readonly("length_m", [](const hes::Cycle& c) { return c.distance ? c.distance->length_m() : 0.0; })
        .def_property_readonly("rows", [](const hes::Cycle& c) {
            py::dict d;
            if (!c.distance) return d;
            std::vector<double> v, approach;
            for (double x : c.distance->speed_mps) v.push_back(x * 3.6);
            for (double x : c.distance->approach_mps) approach.push_back(x * 3.6);
            d["distance_m"] = c.distance->distance_m;
            d["speed_kmh"] = v;
            d["approach_kmh"] = approach;
            d["stop_s"] = c.distance->stop_s;
            d["altitude_m"] = c.distance->altitude_m;
            return d;
        })
        .def_property_readonly("acceleration_limits", [](const hes::Cycle& c) -> py::object {
            if (!c.distance) return py::none();
            const hes::AccelerationLimits& a = c.acceleration ? *c.acceleration : hes::declaration_truck_acceleration();
            return py::cast(a);
        });
    py::class_<hes::AccelerationLimits>(m, "AccelerationLimits")
        .def_readonly("source", &hes::AccelerationLimits::source)
        .def("acc", &hes::AccelerationLimits::acc, py::arg("speed_mps"))
        .def("dec", &hes::AccelerationLimits::dec, py::arg("speed_mps"))
        .def("braking_distance", &hes::AccelerationLimits::braking_distance, py::arg("from_mps"), py::arg("to_mps"))
        .def("acceleration_distance", &hes::AccelerationLimits::acceleration_distance, py::arg("from_mps"), py::arg("to_mps"));
    m.def("declaration_truck_acceleration", [] { return hes::declaration_truck_acceleration(); });
    m.def("parse_vacc", &hes::parse_vacc_csv, py::arg("text"), py::arg("source") = "acceleration_limits");
    m.def(
        "build_acceleration_limits",
        [](const DoubleArray& v, const DoubleArray& acc, const DoubleArray& dec, const std::string& source) {
            return hes::build_acceleration_limits(to_vector(v), to_vector(acc), to_vector(dec), source);
        },
        py::arg("speed_kmh"), py::arg("acc_mps2"), py::arg("dec_mps2"), py::arg("source") = "acceleration_limits");
    m.def(
        "with_acceleration_limits",
        [](const hes::Cycle& c, const hes::AccelerationLimits& a) {
            if (!c.distance) throw hes::InputError("acceleration_limits", "apply to distance-based cycles (.vdri) only");
            hes::Cycle out = c;
            out.acceleration = std::make_shared<const hes::AccelerationLimits>(a);
            return out;
        },
        py::arg("cycle"), py::arg("limits"), "The distance cycle with the driver's acceleration limits.");
    m.def("parse_vdri", [](const std::string& text, const std::string& source) { return hes::distance_cycle(hes::parse_vdri_csv(text, source)); },
          py::arg("text"), py::arg("source") = "cycle");
    m.def("parse_cycle_text", &hes::parse_cycle_text, py::arg("text"), py::arg("path"), py::arg("source") = "cycle",
          "A cycle file's text by its name: .vdri is VECTO's distance-based format, else our CSV.");
    m.def(
        "build_distance_cycle",
        [](const DoubleArray& s, const DoubleArray& v, const DoubleArray& grade, const DoubleArray& altitude, const DoubleArray& stop,
           const DoubleArray& padd, const std::string& source) {
            hes::DistanceCycleColumns c{to_vector(s), to_vector(v), to_vector(grade), to_vector(altitude), to_vector(stop), to_vector(padd)};
            return hes::distance_cycle(hes::build_distance_cycle(c, source));
        },
        py::arg("distance_m"), py::arg("speed_kmh"), py::arg("grade_percent"), py::arg("altitude_m"), py::arg("stop_s"),
        py::arg("padd_kw"), py::arg("source") = "cycle");
    m.def(
        "time_trace",
        [](const hes::Cycle& c) {
            if (!c.distance) throw hes::InputError("cycle", "is already time-based");
            return hes::time_trace(*c.distance, c.acceleration ? *c.acceleration : hes::declaration_truck_acceleration());
        },
        py::arg("cycle"), "A distance cycle as the time trace the driver \"trace\" follows.");

    m.def("load_vehicle_json", &hes::load_vehicle_json, py::arg("text"));
    py::class_<VehicleDocument>(m, "VehicleDocument");
    m.def(
        "vehicle_dict_document",
        [](const py::dict& d) {
            auto [doc, digest] = dict_document(d);
            return std::make_pair(VehicleDocument{std::move(doc)}, std::move(digest));
        },
        py::arg("vehicle"),
        "A vehicle dict converted (no JSON text in between) and its digest, before validation: a digest "
        "seen before needs no second validation (hes.load_vehicle).");
    m.def(
        "vehicle_dict_snapshot",
        [](const py::dict& d) -> py::object {
            py::object s = snapshot(d.ptr(), 0);
            return s ? s : py::none();
        },
        py::arg("vehicle"),
        "A copy of a vehicle dict's containers sharing its leaves, for same_vehicle_dict; None when the dict "
        "holds a type other than dict, list, tuple, str, int, float, bool or None (exact types).");
    m.def(
        "same_vehicle_dict",
        [](const py::dict& d, const py::object& snapshot_of) { return same_as_snapshot(d.ptr(), snapshot_of.ptr(), 0); },
        py::arg("vehicle"), py::arg("snapshot"),
        "Whether the dict holds the document of the snapshot (vehicle_dict_snapshot): then its digest is the "
        "snapshot's. Floats compare bit for bit; a list and a tuple alike; keys in any order.");
    m.def(
        "load_vehicle_document",
        [](const VehicleDocument& d) {
            py::gil_scoped_release release;
            return hes::load_vehicle_document(d.doc);
        },
        py::arg("document"), "Validates a converted vehicle dict (vehicle_dict_document).");
    m.def(
        "load_vehicle_dict",
        [](const py::dict& d) {
            auto [doc, digest] = dict_document(d);
            py::gil_scoped_release release;
            return std::make_pair(hes::load_vehicle_document(doc), digest);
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
