// One binding file per concept; each adds its classes and functions to the
// module. Bindings stay thin: argument conversion and docstrings only.
#pragma once

#include <pybind11/pybind11.h>

#include <string>

#include "flexarm/simulate.hpp"
#include "flexarm/torque_inputs.hpp"

namespace flexarm::python {
void bind_modes(pybind11::module_& m);
void bind_arm(pybind11::module_& m);
void bind_trajectory(pybind11::module_& m);
void bind_simulate(pybind11::module_& m);
void bind_batch(pybind11::module_& m);
void bind_control(pybind11::module_& m);

// A number (→ Constant) or a profile object as a TorqueProfile; ValueError
// naming `name` otherwise (defined in simulate.cpp).
TorqueProfile to_profile(const pybind11::handle& h, const std::string& name);
bool is_number(const pybind11::handle& h);
void bind_derivatives(pybind11::module_& m);
void bind_tape(pybind11::module_& m);
void bind_vector_stepper(pybind11::module_& m);
void bind_settings(pybind11::module_& m);

// The settings a binding receives as arguments, as the one settings object
// (defined in settings.cpp; method by any name of method_names(), or "auto":
// chosen by the tolerance mode).
SimulationOptions simulation_options(double t_end, double dt, const std::string& method, int record_every,
                                     double rtol, double atol, bool check_stability, double rho_inf,
                                     double tolerance, double output_dt);
void bind_regressor(pybind11::module_& m);
void bind_shooting(pybind11::module_& m);
void bind_box_qp(pybind11::module_& m);
}  // namespace flexarm::python
