// Prepared vehicles: hes.prepare(...) builds one (tables derived once), .simulate(...) runs it
// with a variant, .simulate_many(...) runs many on a C++ thread pool with the GIL released.
#include <cmath>
#include <memory>

#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "hes/error.hpp"
#include "hes/prepared.hpp"
#include "hes/run.hpp"
#include "register.hpp"

namespace hes_python {

namespace {

struct Prepared {
    std::shared_ptr<const hes::PreparedVehicle> prepared;
    hes::InputRecord vehicle_input;
};

double number(const py::handle& value, const std::string& field) {
    if (!py::isinstance<py::int_>(value) && !py::isinstance<py::float_>(value)) throw hes::InputError(field, "must be a number");
    const double v = value.cast<double>();
    if (!std::isfinite(v)) throw hes::InputError(field, "must be finite");
    return v;
}

// A variant from a dict of any of payload_fraction, passengers, cda_m2,
// rolling_resistance_coefficient, final_drive_ratio (None: keep).
hes::Variant variant_from(const py::dict& d, const std::string& where) {
    hes::Variant x;
    for (const auto& item : d) {
        const std::string key = py::str(item.first);
        const std::string field = where.empty() ? key : where + "." + key;
        if (item.second.is_none()) continue;
        if (key == "payload_fraction" || key == "passengers") {
            // The command lines' and hes.simulate's check and message (hes::check_loading).
            if (!py::isinstance<py::int_>(item.second) && !py::isinstance<py::float_>(item.second))
                throw hes::InputError(field, "must be a number");
            const double v = item.second.cast<double>();
            hes::LoadingOverride o;
            (key == "passengers" ? o.passengers : o.payload_fraction) = v;
            try {
                hes::check_loading(o);
            } catch (const hes::InputError& e) {
                throw hes::InputError(field, e.reason());
            }
            if (key == "passengers") x.passengers = static_cast<int>(v);
            else x.payload_fraction = v;
        } else if (key == "cda_m2") {
            x.cda_m2 = number(item.second, field);
            if (!(x.cda_m2 >= 0.1 && x.cda_m2 <= 30)) throw hes::InputError(field, "must lie in [0.1, 30]");
        } else if (key == "rolling_resistance_coefficient") {
            x.rolling_resistance_coefficient = number(item.second, field);
            if (!(x.rolling_resistance_coefficient >= 1e-4 && x.rolling_resistance_coefficient <= 0.1))
                throw hes::InputError(field, "must lie in [0.0001, 0.1]");
        } else if (key == "final_drive_ratio") {
            x.final_drive_ratio = number(item.second, field);
            if (!(x.final_drive_ratio > 0)) throw hes::InputError(field, "must be positive");
        } else {
            throw hes::InputError(field, "unknown variant field (payload_fraction, passengers, cda_m2, "
                                         "rolling_resistance_coefficient, final_drive_ratio)");
        }
    }
    return x;
}

}  // namespace

void register_prepared(py::module_& m) {
    py::class_<Prepared>(m, "PreparedVehicle")
        .def_property_readonly("vehicle", [](const Prepared& p) { return *p.prepared->vehicle; })
        .def_property_readonly("options", [](const Prepared& p) { return hes::describe(p.prepared->options.model); })
        .def(
            "run",
            [](const Prepared& p, const hes::Cycle& cycle, const InputTuple& cycle_input, const py::dict& variant,
               bool record_steps, const ModelOverrides& model_options) {
                const hes::Variant x = variant_from(variant, "");
                std::vector<hes::InputRecord> inputs{p.vehicle_input, record(cycle_input)};
                // Per-run model options (the driver, a shift strategy): a copy of the prepared
                // vehicle with them set, sharing every table.
                std::shared_ptr<const hes::PreparedVehicle> prepared = p.prepared;
                if (!model_options.empty()) {
                    auto copy = std::make_shared<hes::PreparedVehicle>(*p.prepared);
                    for (const auto& [key, value] : model_options) hes::set_model_option(copy->options.model, key, value);
                    prepared = copy;
                }
                py::gil_scoped_release release;
                return hes::run_prepared(*prepared, cycle, std::move(inputs), x, record_steps);
            },
            py::arg("cycle"), py::arg("cycle_input"), py::arg("variant") = py::dict(), py::arg("record_steps") = true,
            py::arg("model_options") = ModelOverrides{})
        .def(
            "summaries_many",
            [](const Prepared& p, const std::vector<const hes::Cycle*>& cycles, const std::vector<InputTuple>& cycle_inputs,
               const py::list& variants, unsigned threads, bool record_steps) {
                if (cycles.size() != cycle_inputs.size()) throw hes::InputError("cycles", "one input record per cycle");
                std::vector<hes::Variant> xs;
                for (std::size_t i = 0; i < variants.size(); ++i)
                    xs.push_back(variant_from(variants[i].cast<py::dict>(), "variants[" + std::to_string(i) + "]"));
                std::vector<hes::InputRecord> records;
                for (const auto& t : cycle_inputs) records.push_back(record(t));
                std::vector<std::string> out;
                {
                    py::gil_scoped_release release;
                    out = hes::summaries_many(*p.prepared, cycles, records, p.vehicle_input, xs, threads, record_steps);
                }
                return out;
            },
            py::arg("cycles"), py::arg("cycle_inputs"), py::arg("variants"), py::arg("threads") = 0,
            py::arg("record_steps") = false)
        .def(
            "summary_table",
            [](const Prepared& p, const std::vector<const hes::Cycle*>& cycles, const py::list& variants, unsigned threads,
               bool record_steps, bool warnings) {
                std::vector<hes::Variant> xs;  // one variant's fields are named as run() names them
                for (std::size_t i = 0; i < variants.size(); ++i)
                    xs.push_back(variant_from(variants[i].cast<py::dict>(),
                                              variants.size() == 1 ? "" : "variants[" + std::to_string(i) + "]"));
                hes::SummaryTable table;
                {
                    py::gil_scoped_release release;
                    table = hes::summary_table_many(*p.prepared, cycles, xs, threads, record_steps, warnings);
                }
                const py::ssize_t rows = static_cast<py::ssize_t>(table.rows);
                const py::ssize_t k = static_cast<py::ssize_t>(table.columns.size());
                auto* values = new std::vector<double>(std::move(table.values));
                py::capsule owner(values, [](void* v) { delete static_cast<std::vector<double>*>(v); });
                py::array_t<double> array({rows, k}, {k * static_cast<py::ssize_t>(sizeof(double)), static_cast<py::ssize_t>(sizeof(double))},
                                          values->data(), owner);
                // warnings=True: a third element, each run's warnings (summary.json's list)
                if (warnings) return py::tuple(py::make_tuple(table.columns, array, table.warnings));
                return py::tuple(py::make_tuple(table.columns, array));
            },
            py::arg("cycles"), py::arg("variants"), py::arg("threads") = 0, py::arg("record_steps") = false,
            py::arg("warnings") = false)
        .def_property_readonly("vehicle_name", [](const Prepared& p) { return p.prepared->vehicle->name; })
        .def_property_readonly("fuel", [](const Prepared& p) { return std::string(hes::to_string(p.prepared->vehicle->engine.fuel)); });

    m.def(
        "prepare",
        [](const hes::Vehicle& vehicle, const InputTuple& vehicle_input, std::tuple<double, double, double> whtc,
           const std::string& model, const ModelOverrides& model_options) {
            const hes::Options o = make_options(true, whtc, model, model_options);
            py::gil_scoped_release release;
            return Prepared{hes::prepare(vehicle, o), record(vehicle_input)};
        },
        py::arg("vehicle"), py::arg("vehicle_input"), py::arg("whtc_weights_outside_phases") = std::make_tuple(1.0 / 3, 1.0 / 3, 1.0 / 3),
        py::arg("model") = "paper", py::arg("model_options") = ModelOverrides{});
}

}  // namespace hes_python
