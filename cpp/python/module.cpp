// hes._core: the module, assembled from one registration function per area (register.hpp).
#include "register.hpp"

PYBIND11_MODULE(_core, m) {
    m.doc() = "HES simulation core (C++)";
    hes_python::register_errors(m);
    hes_python::register_fields(m);
    hes_python::register_inputs(m);
    hes_python::register_run(m);
    hes_python::register_prepared(m);
}
