// simulate_batch(): many simulations on the C++ thread pool (batch.hpp) with
// the GIL released. The Python layer (flexarm/batch.py) has already turned
// every torque entry into a profile object; here they become C++ values, the
// batch runs without the GIL, and each case comes back as the same dict that
// _core.simulate returns, or as its error message.
//
// Ctrl-C: while the workers run, the calling thread takes the GIL every 50 ms
// to let Python check for signals; a KeyboardInterrupt cancels the batch.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <memory>
#include <stdexcept>

#include "arm_binding.hpp"
#include "trajectory_dict.hpp"
#include "bindings.hpp"
#include "flexarm/batch.hpp"
#include "flexarm/simulate.hpp"
#include "flexarm/state_feedback.hpp"
#include "flexarm/torque_inputs.hpp"

namespace py = pybind11;

namespace flexarm::python {
namespace {


TorqueInput to_input(const py::handle& e, const std::string& name) {
  if (py::isinstance<py::float_>(e) || py::isinstance<py::int_>(e)) return Constant{e.cast<double>()};
  try {
    return e.cast<TorqueInput>();
  } catch (const py::cast_error&) {
    throw py::value_error(name + " = " + std::string(py::repr(e)) +
                          " is invalid: expected a number or one of Constant, Step, BangBang, Sine, Table, Shaped, JointPD");
  }
}

// Thrown by the poll hook when Python has a pending signal exception.
struct Interrupted {};

py::list run_batch(const py::sequence& arms, const py::sequence& torques, double t_end, double dt,
                   const py::sequence& q0, const py::sequence& qd0, const std::string& method, int record_every,
                   double rtol, double atol, bool check_stability, int threads, double rho_inf, double tolerance,
                   double output_dt, bool clip_torques, const std::string& tangent_name, double angle_floor,
                   double length_floor, double torque_floor, long monitor_interval, long max_steps) {
  const NewtonTangent tangent = newton_tangent_from_name(tangent_name);  // checked once for all cases
  const std::size_t count = py::len(arms);
  if (py::len(torques) != count || py::len(q0) != count || py::len(qd0) != count)
    throw py::value_error("arms, torques, q0 and qd0 must have one entry per case (" + std::to_string(count) + ")");
  if (method != "auto") method_from_name(method);  // checks the name once, before any case ("auto": tolerance mode)
  batch_threads(threads, count);  // checks threads

  std::vector<BatchCase> cases;
  std::vector<std::vector<std::string>> described(count);
  cases.reserve(count);
  for (std::size_t k = 0; k < count; ++k) {
    const std::string case_name = "torques[" + std::to_string(k) + "]";
    const BoundArm* arm = nullptr;
    try {
      arm = &arms[k].cast<const BoundArm&>();
    } catch (const py::cast_error&) {
      throw py::value_error("arms[" + std::to_string(k) + "] = " + std::string(py::repr(arms[k])) +
                            " is invalid: expected a flexarm.Arm");
    }
    std::unique_ptr<JointTorques> sources;
    if (py::isinstance<StateFeedback>(torques[k])) {
      sources = std::make_unique<JointTorques>(std::make_shared<const StateFeedback>(torques[k].cast<StateFeedback>()));
    } else {
      py::sequence seq;
      try {
        seq = torques[k].cast<py::sequence>();
      } catch (const py::cast_error&) {
        throw py::value_error(case_name + " must be a list of per-joint torque inputs or a StateFeedback");
      }
      std::vector<TorqueInput> inputs;
      for (std::size_t i = 0; i < py::len(seq); ++i)
        inputs.push_back(to_input(seq[i], case_name + "[" + std::to_string(i) + "]"));
      sources = std::make_unique<JointTorques>(std::move(inputs));
      sources->bind(arm->model);
    }

    SimulationOptions o = simulation_options(t_end, dt, method, record_every, rtol, atol, check_stability, rho_inf,
                                             tolerance, output_dt);
    o.clip_torques = clip_torques;
    o.tangent = tangent;
    o.angle_floor = angle_floor;
    o.length_floor = length_floor;
    o.torque_floor = torque_floor;
    o.monitor_interval = monitor_interval;
    o.max_steps = max_steps;
    // Sizes are checked per case by simulate()'s validation (so that a
    // mismatch fails that case only); here only the conversion.
    auto vector_of = [](const py::handle& h, const std::string& name) -> Eigen::VectorXd {
      if (h.is_none()) return {};
      py::array_t<double, py::array::c_style | py::array::forcecast> a;
      try {
        a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(h);
      } catch (const py::error_already_set&) {
      }
      if (!a || a.ndim() != 1) throw py::value_error(name + " must be a 1-D array of numbers");
      return Eigen::Map<const Eigen::VectorXd>(a.data(), a.size());
    };
    o.q0 = vector_of(q0[k], "q0[" + std::to_string(k) + "]");
    o.qd0 = vector_of(qd0[k], "qd0[" + std::to_string(k) + "]");
    cases.push_back(BatchCase{&arm->model, std::move(*sources), std::move(o)});
    // Described as simulate() does: after JointPD joints are resolved.
    described[k] = cases.back().torques.describe();
  }

  BatchOptions options;
  options.threads = threads;
  options.poll = [] {
    py::gil_scoped_acquire gil;
    if (PyErr_CheckSignals() != 0) throw Interrupted{};  // the Python error stays set
  };
  std::vector<BatchResult> results;
  bool interrupted = false;
  {
    py::gil_scoped_release release;
    try {
      results = simulate_batch(cases, options);
    } catch (const Interrupted&) {
      interrupted = true;
    }
  }
  if (interrupted) throw py::error_already_set();

  py::list out;
  for (std::size_t k = 0; k < count; ++k) {
    BatchResult& r = results[k];
    if (!r.ok()) {
      out.append(py::str(r.error));
      continue;
    }
    Trajectory& tr = r.trajectory;
    out.append(trajectory_dict(std::move(tr), t_end, py::cast(described[k])));
  }
  return out;
}

}  // namespace

void bind_batch(py::module_& m) {
  const SimulationOptions defaults;
  m.def("simulate_batch", &run_batch, py::arg("arms"), py::arg("torques"), py::arg("t_end"), py::arg("dt"),
        py::arg("q0"), py::arg("qd0"), py::arg("method") = method_name(defaults.method),
        py::arg("record_every") = defaults.record_every, py::arg("rtol") = defaults.rtol,
        py::arg("atol") = defaults.atol, py::arg("check_stability") = defaults.check_stability,
        py::arg("threads") = 0, py::arg("rho_inf") = defaults.rho_inf, py::arg("tolerance") = defaults.tolerance,
        py::arg("output_dt") = defaults.output_dt, py::arg("clip_torques") = defaults.clip_torques,
        py::arg("tangent") = newton_tangent_name(defaults.tangent), py::arg("angle_floor") = defaults.angle_floor,
        py::arg("length_floor") = defaults.length_floor, py::arg("torque_floor") = defaults.torque_floor,
        py::arg("monitor_interval") = defaults.monitor_interval, py::arg("max_steps") = defaults.max_steps,
        "Low-level batch: one entry per case in arms, torques (lists of torque inputs), q0, qd0 "
        "(None or arrays); returns per case the dict of _core.simulate or the error message "
        "(use flexarm.simulate_batch).");
}

}  // namespace flexarm::python
