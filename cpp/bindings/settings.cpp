// flexarm.SimulationOptions: the one settings object of a simulation, bound
// once. Its defaults and checks are those of the C++ struct (simulate.hpp);
// Python entry points read their defaults from it, never from literals.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "bindings.hpp"
#include "flexarm/simulate.hpp"

namespace py = pybind11;

namespace flexarm::python {

SimulationOptions simulation_options(double t_end, double dt, const std::string& method, int record_every,
                                     double rtol, double atol, bool check_stability, double rho_inf,
                                     double tolerance, double output_dt) {
  SimulationOptions o;
  o.t_end = t_end;
  o.dt = dt;
  o.auto_method = method == "auto";  // the tolerance mode chooses the method
  o.method = o.auto_method ? Method::rk4 : method_from_name(method);
  o.tolerance = tolerance;
  o.output_dt = output_dt;
  o.record_every = record_every;
  o.rtol = rtol;
  o.atol = atol;
  o.check_stability = check_stability;
  o.rho_inf = rho_inf;
  return o;
}

void bind_settings(py::module_& m) {
  py::class_<SimulationOptions>(m, "SimulationOptions", R"(The settings of a simulation with their defaults.

SimulationOptions() holds the defaults that flexarm.simulate, simulate_batch, track, sweep, the model
file's [simulation] table and the CLI use for every setting not given; .check() raises ValueError naming
the field for a bad value; .fields() lists the settings' names; .to_dict() gives them as a dict.)")
      .def(py::init<>())
      .def_readwrite("t_end", &SimulationOptions::t_end, "duration [s], > 0")
      .def_readwrite("dt", &SimulationOptions::dt, "fixed step [s] (dopri5: output spacing), > 0")
      .def_property(
          "method", [](const SimulationOptions& o) { return method_name(o.method); },
          [](SimulationOptions& o, const std::string& name) { o.method = method_from_name(name); },
          "integration method (canonical name; any name of flexarm.method_names() is accepted)")
      .def_readwrite("record_every", &SimulationOptions::record_every, "record every k-th step, >= 1")
      .def_readwrite("rtol", &SimulationOptions::rtol, "dopri5 relative tolerance")
      .def_readwrite("atol", &SimulationOptions::atol, "dopri5 absolute tolerance")
      .def_readwrite("rho_inf", &SimulationOptions::rho_inf,
                     "generalized_alpha spectral radius at infinite frequency, in [0, 1]")
      .def_readwrite("newton_tolerance", &SimulationOptions::newton_tolerance,
                     "generalized_alpha Newton tolerance, relative, in (0, 1)")
      .def_readwrite("newton_increment_tolerance", &SimulationOptions::newton_increment_tolerance,
                     "generalized_alpha: stop Newton when the increment still to come is at most this, relative "
                     "to |q| + |h qd| + |h^2 qdd|, in [0, 1) (0: iterate to round-off)")
      .def_property(
          "tangent", [](const SimulationOptions& o) { return newton_tangent_name(o.tangent); },
          [](SimulationOptions& o, const std::string& name) { o.tangent = newton_tangent_from_name(name); },
          "generalized_alpha Newton matrix: 'exact' (every term differentiated) or 'modified' (without the "
          "inertial forces' tangent)")
      .def_readwrite("check_stability", &SimulationOptions::check_stability,
                     "refuse a fixed step of an explicit method above its stability limit")
      .def_readwrite("tolerance", &SimulationOptions::tolerance,
                     "accuracy target of the tolerance mode (fraction of each signal's range), 0: fixed dt")
      .def_readwrite("output_dt", &SimulationOptions::output_dt,
                     "tolerance mode: output spacing [s] (0: the default, flexarm._core.output_spacing)")
      .def_readwrite("angle_floor", &SimulationOptions::angle_floor,
                     "tolerance mode: smallest range [rad] a hub angle's error is relative to, > 0")
      .def_readwrite("length_floor", &SimulationOptions::length_floor,
                     "tolerance mode: smallest range [m] a deflection's or position's error is relative to, > 0")
      .def_readwrite("torque_floor", &SimulationOptions::torque_floor,
                     "tolerance mode: smallest range [N m] a torque's error is relative to, > 0")
      .def_readwrite("auto_method", &SimulationOptions::auto_method,
                     "tolerance mode: choose the base method (False: use `method`, rk4 or generalized_alpha)")
      .def_readwrite("max_steps", &SimulationOptions::max_steps, "tolerance mode: the most steps one run may take, >= 1")
      .def_readwrite("threads", &SimulationOptions::threads,
                     "tolerance mode: threads of its first three runs (0: two if the machine has them; 1: one), >= 0")
      .def_readwrite("monitor_interval", &SimulationOptions::monitor_interval,
                     "run-time stability monitor of rk4/semi_implicit_euler: steps between checks, 0: off")
      .def_readwrite("clip_torques", &SimulationOptions::clip_torques,
                     "clip every joint torque to the arm's limits (hubs[i].torque_limit) before it is applied")
      .def("check", &SimulationOptions::check, "ValueError naming the field for a bad value.")
      .def_static("fields", [] {
        return std::vector<std::string>{"t_end", "dt", "method", "record_every", "rtol", "atol", "rho_inf",
                                        "newton_tolerance", "newton_increment_tolerance", "tangent", "check_stability", "tolerance", "output_dt", "angle_floor",
                                        "length_floor", "torque_floor", "auto_method", "max_steps", "threads", "monitor_interval",
                                        "clip_torques"};
      }, "Names of the settings, in order.")
      .def("to_dict", [](const SimulationOptions& o) {
        py::dict d;
        py::object self = py::cast(o);
        for (const auto& name : py::cast<std::vector<std::string>>(self.attr("fields")())) d[name.c_str()] = self.attr(name.c_str());
        return d;
      }, "The settings as a dict (name → value).")
      .def("__repr__", [](const SimulationOptions& o) {
        return "SimulationOptions(method='" + method_name(o.method) + "', dt=" + std::to_string(o.dt) + ", ...)";
      });

  m.def("method_names", [] {
    py::dict d;
    for (const auto& [name, method] : method_names()) d[name.c_str()] = method_name(method);
    return d;
  }, "Every accepted integration method name (canonical names and aliases) → its canonical name: the one list "
     "the library, the Python API and the CLI use.");
}

}  // namespace flexarm::python
