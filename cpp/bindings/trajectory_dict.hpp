// Hands a recorded simulation to Python: Eigen storage moved into NumPy
// arrays without copying, and the trajectory's metadata, as the dict that
// flexarm.Trajectory is built from (shared by simulate and simulate_batch).
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <Eigen/Core>

#include "flexarm/simulate.hpp"

namespace flexarm::python {

inline pybind11::array to_numpy(Eigen::VectorXd&& v) {
  namespace py = pybind11;
  auto* p = new Eigen::VectorXd(std::move(v));
  py::capsule owner(p, [](void* o) { delete static_cast<Eigen::VectorXd*>(o); });
  return py::array_t<double>({p->size()}, {static_cast<py::ssize_t>(sizeof(double))}, p->data(), owner);
}

inline pybind11::array to_numpy(RowMatrix&& m) {
  namespace py = pybind11;
  auto* p = new RowMatrix(std::move(m));
  py::capsule owner(p, [](void* o) { delete static_cast<RowMatrix*>(o); });
  const auto s = static_cast<py::ssize_t>(sizeof(double));
  return py::array_t<double>({p->rows(), p->cols()}, {p->cols() * s, s}, p->data(), owner);
}

inline pybind11::dict trajectory_dict(Trajectory&& tr, double t_end, const pybind11::object& torques) {
  pybind11::dict d;
  d["t"] = to_numpy(std::move(tr.t));
  d["q"] = to_numpy(std::move(tr.q));
  d["qd"] = to_numpy(std::move(tr.qd));
  d["tau"] = to_numpy(std::move(tr.tau));
  d["energy"] = to_numpy(std::move(tr.energy));
  d["end_effector"] = to_numpy(std::move(tr.end_effector));
  d["tip_deflections"] = to_numpy(std::move(tr.tip_deflections));
  d["method"] = tr.method;
  d["dt"] = tr.dt;
  d["t_end"] = t_end;
  d["record_every"] = tr.record_every;
  d["rtol"] = tr.rtol;
  d["atol"] = tr.atol;
  d["steps"] = tr.steps;
  d["rejected_steps"] = tr.rejected_steps;
  d["evaluations"] = tr.evaluations;
  d["rho_inf"] = tr.rho_inf;
  d["newton_iterations"] = tr.newton_iterations;
  d["factorizations"] = tr.factorizations;
  d["torques"] = torques;
  if (tr.tolerance > 0.0) {
    d["tolerance"] = tr.tolerance;
    d["output_dt"] = tr.output_dt;
    d["error_estimator"] = tr.error_estimator;
    pybind11::dict est, at, scale;
    for (std::size_t s = 0; s < tr.error_signals.size(); ++s) {
      const auto i = static_cast<Eigen::Index>(s);
      est[pybind11::str(tr.error_signals[s])] = tr.error_estimate[i];
      at[pybind11::str(tr.error_signals[s])] = tr.error_time[i];
      scale[pybind11::str(tr.error_signals[s])] = tr.signal_scale[i];
    }
    d["error_estimate"] = est;
    d["error_time"] = at;
    d["signal_scale"] = scale;
    d["run_steps"] = tr.run_steps;
    d["total_steps"] = tr.total_steps;
    d["total_evaluations"] = tr.total_evaluations;
  }
  return d;
}

}  // namespace flexarm::python
