// One run from loaded inputs or files, and its output (summary JSON, step table, files).
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <cmath>
#include <cstdint>
#include <optional>

#include "hes/error.hpp"
#include "hes/summary_document.hpp"
#include "register.hpp"

namespace hes_python {

namespace {

// A UTF-8 text as str; bytes that are not UTF-8 (a recorded file name's) become U+FFFD, as in
// summary.json's text.
py::str text(const std::string& s) {
    PyObject* o = PyUnicode_DecodeUTF8(s.data(), static_cast<Py_ssize_t>(s.size()), "replace");
    if (!o) throw py::error_already_set();
    return py::reinterpret_steal<py::str>(o);
}

// The JSON value as the objects json.loads(summary_json()) gives: the same keys in the same
// order, the same doubles (the text holds each double's shortest round-trip form), null for a
// number that is not finite (as the text writes it).
py::object to_python(const nlohmann::ordered_json& j) {
    switch (j.type()) {
        case nlohmann::ordered_json::value_t::object: {
            py::dict d;
            for (const auto& [key, value] : j.items()) d[text(key)] = to_python(value);
            return std::move(d);
        }
        case nlohmann::ordered_json::value_t::array: {
            py::list l(j.size());
            std::size_t i = 0;
            for (const auto& value : j) l[i++] = to_python(value);
            return std::move(l);
        }
        case nlohmann::ordered_json::value_t::string: return text(j.get_ref<const std::string&>());
        case nlohmann::ordered_json::value_t::boolean: return py::bool_(j.get<bool>());
        case nlohmann::ordered_json::value_t::number_integer: return py::int_(j.get<std::int64_t>());
        case nlohmann::ordered_json::value_t::number_unsigned: return py::int_(j.get<std::uint64_t>());
        case nlohmann::ordered_json::value_t::number_float: {
            const double x = j.get<double>();
            if (!std::isfinite(x)) return py::none();
            return py::float_(x);
        }
        default: return py::none();
    }
}

}  // namespace

void register_run(py::module_& m) {
    py::class_<hes::RunOutput>(m, "RunOutput")
        .def("summary_json", &hes::summary_json)
        // summary.json's content as Python objects, equal to json.loads(summary_json()) without the
        // text between (a quarter of a hes.simulate call's time went to writing and parsing it).
        .def("summary_document", [](const hes::RunOutput& o) { return to_python(hes::summary_document(o)); })
        .def("summary_text", &hes::summary_text)
        .def("steps_csv", &hes::steps_csv)
        .def(
            "write",
            [](const hes::RunOutput& o, const std::string& dir, const std::vector<std::pair<std::string, std::string>>& after) {
                std::vector<hes::OutputFile> files;
                for (const auto& [name, text] : after) files.push_back({name, text});
                hes::write_outputs(dir, o, files);
            },
            py::arg("dir"), py::arg("after") = std::vector<std::pair<std::string, std::string>>{},
            "summary.json and steps.csv, then the files `after` ((name, text) pairs), renamed in that order "
            "after every one was written (hes::write_outputs)")
        // The step table as a numpy view (steps x columns, each column contiguous) that keeps this
        // output alive: no copy. Writable, so a DataFrame over it can be edited in place (which
        // also edits what write() puts in steps.csv).
        .def_property_readonly("steps",
                               [](py::object self) {
                                   const hes::StepTable& s = self.cast<const hes::RunOutput&>().result.steps;
                                   const auto rows = static_cast<py::ssize_t>(s.rows());
                                   py::array_t<double> a({rows, static_cast<py::ssize_t>(s.cols())},
                                                         {static_cast<py::ssize_t>(sizeof(double)),
                                                          static_cast<py::ssize_t>(sizeof(double)) * rows},
                                                         s.data(), self);
                                   return a;
                               })
        .def_readonly("phase_names", &hes::RunOutput::phase_names)
        .def_readonly("warnings", &hes::RunOutput::warnings)
        .def_property_readonly("step_columns", [](const hes::RunOutput&) { return py::module_::import("hes._core").attr("STEP_COLUMNS"); });

    m.def(
        "run_loaded",
        [](const hes::Vehicle& vehicle, const hes::Cycle& cycle, const std::vector<InputTuple>& inputs,
           std::optional<double> payload_fraction, std::optional<double> passengers, bool record_steps, std::tuple<double, double, double> whtc, const std::string& model,
           const ModelOverrides& model_options) {
            std::vector<hes::InputRecord> records;
            for (const auto& t : inputs) records.push_back(record(t));
            const hes::Options o = make_options(record_steps, whtc, model, model_options);
            py::gil_scoped_release release;  // the simulation touches no Python object
            return hes::run_loaded(vehicle, cycle, std::move(records), {payload_fraction, passengers}, o);
        },
        py::arg("vehicle"), py::arg("cycle"), py::arg("inputs"), py::arg("payload_fraction") = py::none(),
        py::arg("passengers") = py::none(), py::arg("record_steps") = true,
        py::arg("whtc_weights_outside_phases") = std::make_tuple(1.0 / 3, 1.0 / 3, 1.0 / 3), py::arg("model") = "paper",
        py::arg("model_options") = ModelOverrides{});
    m.def("check_strict", &hes::check_strict, py::arg("output"),
          "strict=True / --strict: hes.InputError for the first warning of a run (docs/robustness.md).");
    m.def("check_strict_warnings", &hes::check_strict_warnings, py::arg("warnings"),
          "check_strict for a list of warnings (hes.batch strict=True): the same InputError, none when empty.");
    m.attr("MAX_INPUT_BYTES") = py::int_(hes::kMaxInputBytes);
    m.def(
        "check_loading",
        [](std::optional<double> payload_fraction, std::optional<double> passengers) {
            hes::check_loading({payload_fraction, passengers});
        },
        py::arg("payload_fraction") = py::none(), py::arg("passengers") = py::none(),
        "The loading overrides' rule (payload_fraction in [0, 1], passengers whole in [0, 1000]); InputError otherwise.");
    m.def(
        "run_files",
        [](std::optional<std::string> vehicle_path, std::optional<std::string> cycle_path,
           std::optional<double> payload_fraction, std::optional<double> passengers, bool record_steps, const std::string& model, const ModelOverrides& model_options, const std::vector<double>& whtc,
           std::optional<std::string> acceleration_limits_path) {
            hes::RunRequest rq;
            rq.acceleration_limits_path = acceleration_limits_path;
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
        py::arg("vehicle_path") = py::none(), py::arg("cycle_path") = py::none(), py::arg("payload_fraction") = py::none(),
        py::arg("passengers") = py::none(), py::arg("record_steps") = true, py::arg("model") = "paper",
        py::arg("model_options") = ModelOverrides{}, py::arg("whtc_weights_outside_phases") = std::vector<double>{},
        py::arg("acceleration_limits_path") = py::none());
}

}  // namespace hes_python
