// hes._core: the thin pybind11 layer over the C++ core, one registration file per area
// (errors, inputs, fields, runs, prepared vehicles). Validation and every number come from C++;
// Python only moves data in and out.
#pragma once

#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <pybind11/pybind11.h>

#include "hes/options.hpp"
#include "hes/run.hpp"

namespace hes_python {

namespace py = pybind11;

void register_errors(py::module_& m);    // hes.InputError and raise_input_error
void register_inputs(py::module_& m);    // Vehicle, Cycle, their loaders, the embedded defaults
void register_fields(py::module_& m);    // step columns and their kinds, energy terms, model options
void register_run(py::module_& m);       // RunOutput, run_loaded, run_files
void register_prepared(py::module_& m);  // PreparedVehicle, prepare, simulate_many

using ModelOverrides = std::vector<std::pair<std::string, std::string>>;
using InputTuple = std::tuple<std::string, std::string, std::string>;  // role, source, sha256

inline hes::Options make_options(bool record_steps, std::tuple<double, double, double> whtc, const std::string& model,
                                 const ModelOverrides& overrides) {
    hes::Options o;
    o.record_steps = record_steps;
    hes::set_whtc_weights(o, std::get<0>(whtc), std::get<1>(whtc), std::get<2>(whtc));
    hes::set_model(o, model, overrides);
    return o;
}

inline hes::InputRecord record(const InputTuple& t) { return {std::get<0>(t), std::get<1>(t), std::get<2>(t)}; }

}  // namespace hes_python
