// hes.InputError: the one exception type of bad input, with .field and .reason.
#include "hes/error.hpp"
#include "register.hpp"

namespace hes_python {

void register_errors(py::module_& m) {
    static py::exception<hes::InputError> input_error(m, "InputError", PyExc_ValueError);
    // An output that could not be written (exit 4) is an OSError; a diverged result (exit 3) a
    // RuntimeError (docs/robustness.md).
    py::register_exception<hes::OutputError>(m, "OutputError", PyExc_OSError);
    py::register_exception<hes::DivergedError>(m, "DivergedError", PyExc_RuntimeError);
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
    m.def(
        "raise_input_error", [](const std::string& field, const std::string& reason) { throw hes::InputError(field, reason); },
        "Raises hes.InputError from Python-side checks, so every input error has one type and shape.");
}

}  // namespace hes_python
