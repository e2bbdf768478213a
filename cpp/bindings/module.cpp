#include "bindings.hpp"

PYBIND11_MODULE(_core, m) {
  m.doc() = "flexarm C++ core: link modes, arm dynamics, simulation (see flexarm for the Python API)";
  m.attr("__version__") = FLEXARM_VERSION;
  flexarm::python::bind_modes(m);
  flexarm::python::bind_arm(m);
  flexarm::python::bind_trajectory(m);
  flexarm::python::bind_simulate(m);
  flexarm::python::bind_batch(m);
  flexarm::python::bind_control(m);
  flexarm::python::bind_derivatives(m);
  flexarm::python::bind_tape(m);
  flexarm::python::bind_vector_stepper(m);
  flexarm::python::bind_settings(m);
  flexarm::python::bind_regressor(m);
  flexarm::python::bind_shooting(m);
  flexarm::python::bind_box_qp(m);
}
