// The output tables as Python sees them, generated from hes/fields.hpp and hes/options.hpp: the
// step columns with their kinds (the DataFrame's dtypes follow), the ledger terms, the model
// option keys.
#include "hes/fields.hpp"
#include "hes/options.hpp"
#include "hes/run.hpp"
#include "register.hpp"

#include <pybind11/stl.h>

namespace hes_python {

void register_fields(py::module_& m) {
    std::vector<std::string> names, kinds, terms, options;
    for (int c = 0; c < hes::kStepColumnCount; ++c) {
        names.emplace_back(hes::step_column_name(c));
        const hes::ColumnKind k = hes::step_column_kind(c);
        kinds.emplace_back(k == hes::ColumnKind::Integer ? "int" : k == hes::ColumnKind::Phase ? "phase" : "float");
    }
    for (int t = 0; t < hes::kEnergyTermCount; ++t) terms.emplace_back(hes::energy_term_name(t));
    for (const auto& kv : hes::describe(hes::ModelOptions{})) options.push_back(kv.first);
    m.attr("STEP_COLUMNS") = py::tuple(py::cast(names));
    m.attr("STEP_COLUMN_KINDS") = py::tuple(py::cast(kinds));  // "float", "int" or "phase"
    m.attr("ENERGY_TERMS") = py::tuple(py::cast(terms));
    m.attr("MODEL_OPTIONS") = py::tuple(py::cast(options));
    // The numbers of a summary (HES_SUMMARY_DOCUMENT), flattened: the whole cycle's, a phase's.
    std::vector<std::string> total, phase;
    hes::summary_column_names(true, "", total);
    hes::summary_column_names(false, "", phase);
    m.attr("SUMMARY_COLUMNS") = py::tuple(py::cast(total));
    m.attr("PHASE_SUMMARY_COLUMNS") = py::tuple(py::cast(phase));
}

}  // namespace hes_python
