// One binding file per concept; each adds its classes and functions to the
// module. Bindings stay thin: argument conversion and docstrings only.
#pragma once

#include <pybind11/pybind11.h>

namespace flexarm::python {
void bind_modes(pybind11::module_& m);
void bind_arm(pybind11::module_& m);
void bind_trajectory(pybind11::module_& m);
void bind_simulate(pybind11::module_& m);
void bind_batch(pybind11::module_& m);
void bind_derivatives(pybind11::module_& m);
}  // namespace flexarm::python
