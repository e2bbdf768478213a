// VectorStepper (vector_stepper.hpp): the engine of flexarm.envs. step()
// releases the GIL while the copies run on the thread pool.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <memory>

#include "arm_binding.hpp"
#include "bindings.hpp"
#include "flexarm/env_batch.hpp"
#include "flexarm/vector_stepper.hpp"

namespace py = pybind11;

namespace flexarm::python {
namespace {

using Rows = py::array_t<double, py::array::c_style | py::array::forcecast>;

std::vector<StrainPoint> to_strain(const py::object& points) {
  std::vector<StrainPoint> out;
  if (points.is_none()) return out;
  std::size_t s = 0;
  for (auto item : points.cast<py::sequence>()) {
    py::sequence t;
    try {
      t = item.cast<py::sequence>();
    } catch (const py::cast_error&) {
      t = py::sequence();
    }
    if (!t || py::len(t) != 3)
      throw py::value_error("strain[" + std::to_string(s) + "] = " + std::string(py::repr(item)) +
                            " is invalid: expected (link, x [m], depth [m])");
    out.push_back(StrainPoint{t[0].cast<int>(), t[1].cast<double>(), t[2].cast<double>()});
    ++s;
  }
  return out;
}

// The stepper settings both bound classes take.
VectorStepperOptions stepper_options(double control_dt, const std::string& method, double safety, double rtol,
                                     double atol, const py::object& strain, int threads, double rho_inf,
                                     const std::string& tangent) {
  VectorStepperOptions o;
  o.control_dt = control_dt;
  o.method = method_from_name(method);
  o.safety = safety;
  o.rtol = rtol;
  o.atol = atol;
  o.rho_inf = rho_inf;
  o.tangent = newton_tangent_from_name(tangent);
  o.strain = to_strain(strain);
  o.threads = threads;
  return o;
}

py::array_t<int> statuses(const VectorStepper& v) {
  py::array_t<int> out(v.copies());
  for (int k = 0; k < v.copies(); ++k) out.mutable_at(k) = static_cast<int>(v.status(k));
  return out;
}

template <class T>
py::array_t<bool> flags(const std::vector<T>& v) {
  py::array_t<bool> out(static_cast<py::ssize_t>(v.size()));
  for (std::size_t k = 0; k < v.size(); ++k) out.mutable_at(static_cast<py::ssize_t>(k)) = v[k] != 0;
  return out;
}

EnvReward to_reward(const py::dict& d) {
  EnvReward r;
  for (auto item : d) {
    const std::string key = item.first.cast<std::string>();
    if (key == "terminate_on_success") {
      r.terminate_on_success = item.second.cast<bool>();
      continue;
    }
    const double v = item.second.cast<double>();
    if (key == "angle_error") r.angle_error = v;
    else if (key == "position_error") r.position_error = v;
    else if (key == "joint_rate") r.joint_rate = v;
    else if (key == "deflection") r.deflection = v;
    else if (key == "deflection_rate") r.deflection_rate = v;
    else if (key == "torque") r.torque = v;
    else if (key == "success") r.success = v;
    else if (key == "tol_angle") r.tol_angle = v;
    else if (key == "tol_position") r.tol_position = v;
    else if (key == "tol_joint_rate") r.tol_joint_rate = v;
    else if (key == "tol_deflection") r.tol_deflection = v;
    else if (key == "tol_deflection_rate") r.tol_deflection_rate = v;
    else throw py::value_error("reward: unknown key '" + key + "'");
  }
  return r;
}

}  // namespace

// Long by design: one pybind11 chain per bound class, an entry per bound name
// (declarative; split, a class's bindings would be spread over functions).
void bind_vector_stepper(py::module_& m) {
  py::class_<VectorStepper>(m, "VectorStepper", R"(Copies of an arm stepped one control interval per call, torques held.

VectorStepper(arm, copies, control_dt, method="rk4", substep_safety=0.25, rtol=1e-8, atol=1e-10,
clip_torques=False, strain=(), threads=0, rho_inf=0.8, tangent="exact"): `arm` sets the shape (links, modes) every copy must
have; strain: (link, x [m], depth [m]) points whose bending strain is an output. See
flexarm.envs and cpp/include/flexarm/vector_stepper.hpp; the output row of a copy is
q, qd, tau, end effector (x, y), tip deflections, their rates, strains.)")
      .def(py::init([](const BoundArm& arm, int copies, double control_dt, const std::string& method, double safety,
                       double rtol, double atol, bool clip, const py::object& strain, int threads, double rho_inf,
                       const std::string& tangent) {
             VectorStepperOptions o =
                 stepper_options(control_dt, method, safety, rtol, atol, strain, threads, rho_inf, tangent);
             o.clip_torques = clip;
             return VectorStepper(arm.model, copies, std::move(o));
           }),
           py::arg("arm"), py::arg("copies"), py::arg("control_dt"), py::arg("method") = "rk4",
           py::arg("substep_safety") = 0.25, py::arg("rtol") = 1e-8, py::arg("atol") = 1e-10,
           py::arg("clip_torques") = false, py::arg("strain") = py::none(), py::arg("threads") = 0,
           py::arg("rho_inf") = default_rho_inf, py::arg("tangent") = "exact")
      .def_property_readonly("copies", &VectorStepper::copies)
      .def_property_readonly("n_links", &VectorStepper::n_links)
      .def_property_readonly("dof", &VectorStepper::dof)
      .def_property_readonly("width", &VectorStepper::width, "columns of an output row")
      .def_property_readonly("control_dt", [](const VectorStepper& v) { return v.options().control_dt; })
      .def_property_readonly("method", [](const VectorStepper& v) { return method_name(v.options().method); })
      .def(
          "reset",
          [](VectorStepper& v, int k, const BoundArm& arm, const py::object& q, const py::object& qd, int substeps) {
            v.reset(k, arm.shared(), as_vector(q, "q", v.dof()), as_vector(qd, "qd", v.dof()),
                    substeps);
          },
          py::arg("copy"), py::arg("arm"), py::arg("q"), py::arg("qd"), py::arg("substeps") = 0,
          "Start copy `copy` afresh with this arm and state (substeps 0: from the arm's stable step).")
      .def(
          "step",
          [](VectorStepper& v, const Rows& tau, const py::object& active) {
            if (tau.ndim() != 2 || tau.shape(0) != v.copies() || tau.shape(1) != v.n_links())
              throw py::value_error("tau must have shape (" + std::to_string(v.copies()) + ", " +
                                    std::to_string(v.n_links()) + ")");
            std::vector<char> flags;
            if (!active.is_none()) {
              auto a = py::array_t<bool, py::array::c_style | py::array::forcecast>::ensure(active);
              if (!a || a.ndim() != 1 || a.shape(0) != v.copies())
                throw py::value_error("active must be a boolean array of shape (" + std::to_string(v.copies()) + ",)");
              flags.assign(a.data(), a.data() + a.size());
            }
            Eigen::Map<const RowMatrix> t(tau.data(), v.copies(), v.n_links());
            {
              py::gil_scoped_release release;
              v.step(t, flags);
            }
            return py::make_tuple(RowMatrix(v.outputs()), statuses(v));
          },
          py::arg("tau"), py::arg("active") = py::none(),
          "Advance the active copies by control_dt with tau (copies, n_links) held; returns "
          "(outputs (copies, width), status (copies,): 0 ok, 1 diverged, 2 never reset).")
      .def_property_readonly("outputs", [](const VectorStepper& v) { return RowMatrix(v.outputs()); })
      .def_property_readonly("status", &statuses)
      .def("error", &VectorStepper::error, py::arg("copy"), "why copy `copy` stopped ('' while it runs)")
      .def("substeps", &VectorStepper::substeps, py::arg("copy"))
      .def("substep", &VectorStepper::substep, py::arg("copy"), "its fixed substep control_dt/substeps [s]")
      .def("time", &VectorStepper::time, py::arg("copy"), "control steps since its reset × control_dt [s]")
      .def("state", &VectorStepper::state, py::arg("copy"), "x = (q, qd)")
      .def("evaluations", &VectorStepper::evaluations, py::arg("copy"),
           "right-hand-side evaluations since its reset");

  using FloatRows = EnvBatch::FloatRows;
  py::class_<EnvBatch>(m, "EnvBatch", R"(The per-step logic of flexarm.envs for many copies, in C++ (env_batch.hpp).

EnvBatch(arm, copies, control_dt, task, torque_limits, obs_columns, method="rk4", substep_safety=0.25,
rtol=1e-8, atol=1e-10, strain=None, threads=0, rate_action=False, torque_rate_limits=None,
action_delay=0, max_episode_steps=300, noise=None, reward={}, moving_target=False, rho_inf=0.8, tangent="exact").)")
      .def(py::init([](const BoundArm& arm, int copies, double control_dt, const std::string& task,
                       const Eigen::VectorXd& torque_limits, const std::vector<int>& obs_columns,
                       const std::string& method, double safety, double rtol, double atol, const py::object& strain,
                       int threads, bool rate_action, const py::object& rate_limits, int delay, long max_steps,
                       const py::object& noise, const py::dict& reward, bool moving, double rho_inf,
                       const std::string& tangent) {
             VectorStepperOptions o =
                 stepper_options(control_dt, method, safety, rtol, atol, strain, threads, rho_inf, tangent);
             EnvSpec spec;
             if (task == "rest_to_rest") spec.task = EnvTask::rest_to_rest;
             else if (task == "tip_reach") spec.task = EnvTask::tip_reach;
             else throw py::value_error("task = '" + task + "' is invalid: expected 'rest_to_rest' or 'tip_reach'");
             spec.torque_limits = torque_limits;
             spec.rate_action = rate_action;
             if (!rate_limits.is_none()) spec.torque_rate_limits = rate_limits.cast<Eigen::VectorXd>();
             spec.action_delay = delay;
             spec.max_episode_steps = max_steps;
             spec.obs_columns = obs_columns;
             if (!noise.is_none()) spec.noise = noise.cast<Eigen::VectorXd>();
             spec.reward = to_reward(reward);
             spec.moving_target = moving;
             return EnvBatch(arm.model, copies, std::move(o), std::move(spec));
           }),
           py::arg("arm"), py::arg("copies"), py::arg("control_dt"), py::arg("task"), py::arg("torque_limits"),
           py::arg("obs_columns"), py::arg("method") = "rk4", py::arg("substep_safety") = 0.25,
           py::arg("rtol") = 1e-8, py::arg("atol") = 1e-10, py::arg("strain") = py::none(), py::arg("threads") = 0,
           py::arg("rate_action") = false, py::arg("torque_rate_limits") = py::none(), py::arg("action_delay") = 0,
           py::arg("max_episode_steps") = 300, py::arg("noise") = py::none(), py::arg("reward") = py::dict(),
           py::arg("moving_target") = false, py::arg("rho_inf") = default_rho_inf, py::arg("tangent") = "exact")
      .def_property_readonly("copies", &EnvBatch::copies)
      .def_property_readonly("obs_size", &EnvBatch::obs_size)
      .def_property_readonly("goal_size", &EnvBatch::goal_size)
      .def_property_readonly("width", [](const EnvBatch& e) { return e.stepper().width(); })
      .def(
          "reset",
          [](EnvBatch& e, int k, const BoundArm& arm, const py::object& q, const py::object& qd, const py::object& goal,
             std::uint64_t seed, int substeps) {
            const int N = e.stepper().dof();
            e.reset(k, arm.shared(), as_vector(q, "q", N), as_vector(qd, "qd", N),
                    as_vector(goal, "goal", e.goal_size()), seed, substeps);
            return Eigen::Matrix<float, 1, Eigen::Dynamic>(e.observations().row(k));
          },
          py::arg("copy"), py::arg("arm"), py::arg("q"), py::arg("qd"), py::arg("goal"), py::arg("noise_seed"),
          py::arg("substeps") = 0, "Start an episode of one copy; returns its observation (float32).")
      .def(
          "step",
          [](EnvBatch& e, const Rows& actions, const py::object& active) {
            const int C = e.copies(), n = e.n_links();
            const bool single = actions.ndim() == 1 && C == 1 && actions.shape(0) == n;
            if (!single && (actions.ndim() != 2 || actions.shape(0) != C || actions.shape(1) != n)) {
              std::string got = "(";
              for (py::ssize_t d = 0; d < actions.ndim(); ++d) got += (d ? ", " : "") + std::to_string(actions.shape(d));
              got += actions.ndim() == 1 ? ",)" : ")";
              throw py::value_error("action has shape " + got + ", expected " +
                                    (C == 1 ? "(" + std::to_string(n) + ",): one value per joint"
                                            : "(" + std::to_string(C) + ", " + std::to_string(n) +
                                                  "): one value per joint and copy"));
            }
            std::vector<char> on;
            if (!active.is_none()) {
              auto a = py::array_t<bool, py::array::c_style | py::array::forcecast>::ensure(active);
              if (!a || a.ndim() != 1 || a.shape(0) != C)
                throw py::value_error("active must be a boolean array of shape (" + std::to_string(C) + ",)");
              on.assign(a.data(), a.data() + a.size());
            }
            Eigen::Map<const RowMatrix> act(actions.data(), C, n);
            {
              py::gil_scoped_release release;
              e.step(act, on);
            }
            return py::make_tuple(FloatRows(e.observations()), Eigen::VectorXd(e.rewards()), flags(e.terminated()),
                                  flags(e.truncated()), flags(e.diverged()));
          },
          py::arg("actions"), py::arg("active") = py::none(),
          "One step; returns (obs float32 (C, d), reward (C,), terminated, truncated, diverged (C,) bool).")
      .def_property_readonly("observations", [](const EnvBatch& e) { return FloatRows(e.observations()); })
      .def("steps", &EnvBatch::steps, py::arg("copy"))
      .def("command", &EnvBatch::command, py::arg("copy"), "the torque commanded in the last step [N m]")
      .def("goal", &EnvBatch::goal, py::arg("copy"))
      .def_property_readonly("outputs", [](const EnvBatch& e) { return RowMatrix(e.stepper().outputs()); })
      .def("state", [](const EnvBatch& e, int k) { return e.stepper().state(k); }, py::arg("copy"))
      .def("error", [](const EnvBatch& e, int k) { return e.stepper().error(k); }, py::arg("copy"))
      .def("substeps", [](const EnvBatch& e, int k) { return e.stepper().substeps(k); }, py::arg("copy"))
      .def("substep", [](const EnvBatch& e, int k) { return e.stepper().substep(k); }, py::arg("copy"))
      .def("evaluations", [](const EnvBatch& e, int k) { return e.stepper().evaluations(k); }, py::arg("copy"));
}

}  // namespace flexarm::python
