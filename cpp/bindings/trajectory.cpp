// Bindings of inverse kinematics, joint trajectories and flexible inverse
// dynamics (inverse_kinematics.hpp, joint_trajectory.hpp, tracking.hpp).
#include <Python.h>
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "arm_binding.hpp"
#include "bindings.hpp"
#include "flexarm/inverse_kinematics.hpp"
#include "flexarm/joint_trajectory.hpp"
#include "flexarm/tracking.hpp"

namespace py = pybind11;

namespace flexarm::python {
namespace {

using Matrix = JointTrajectory::Matrix;

py::array_t<double, py::array::c_style | py::array::forcecast> as_array(const py::handle& obj, const char* name) {
  py::array_t<double, py::array::c_style | py::array::forcecast> a;
  try {
    a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(obj);
  } catch (const py::error_already_set&) {
  }
  if (!a) throw py::value_error(std::string(name) + " must be an array of numbers");
  return a;
}

std::string shape_text(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

// A 2-D array (rows × cols; cols < 0: any).
Matrix as_matrix(const py::handle& obj, const char* name, Eigen::Index cols = -1) {
  auto a = as_array(obj, name);
  if (a.ndim() != 2 || (cols >= 0 && a.shape(1) != cols))
    throw py::value_error(std::string(name) + " has shape " + shape_text(a) + ", expected a 2-D array (samples, " +
                          (cols >= 0 ? std::to_string(cols) : std::string("joints")) + ")");
  return Eigen::Map<const Matrix>(a.data(), a.shape(0), a.shape(1));
}

Eigen::VectorXd as_any_vector(const py::handle& obj, const char* name) {
  auto a = as_array(obj, name);
  if (a.ndim() != 1) throw py::value_error(std::string(name) + " has shape " + shape_text(a) + ", expected a 1-D array");
  return Eigen::Map<const Eigen::VectorXd>(a.data(), a.size());
}

// Points as (K, 2), and whether the input was a single point (2,).
std::pair<Matrix, bool> as_points(const py::handle& obj, const char* name) {
  auto a = as_array(obj, name);
  if (a.ndim() == 1 && a.size() == 2) return {Eigen::Map<const Matrix>(a.data(), 1, 2), true};
  if (a.ndim() == 2 && a.shape(1) == 2) return {Eigen::Map<const Matrix>(a.data(), a.shape(0), 2), false};
  throw py::value_error(std::string(name) + " has shape " + shape_text(a) + ", expected (2,) or (samples, 2)");
}

py::object rows_or_single(const Matrix& m, bool single) {
  if (single) return py::cast(Eigen::VectorXd(m.row(0).transpose()));
  return py::cast(m);
}

JointTrajectory make_trajectory(const py::object& times, const py::object& positions, const py::object& velocities,
                                const py::object& accelerations, const std::string& interpolation) {
  const Interpolation kind = interpolation_from_name(interpolation);
  Matrix p = as_matrix(positions, "positions");
  Matrix v = as_matrix(velocities, "velocities");
  Matrix a;
  if (accelerations.is_none()) {
    if (kind != Interpolation::cubic)
      throw py::value_error("accelerations = None is invalid for interpolation='" + interpolation_name(kind) +
                            "': give (samples, joints) accelerations or use 'cubic'");
  } else {
    a = as_matrix(accelerations, "accelerations");
  }
  return JointTrajectory(as_any_vector(times, "times"), p, v, a, kind);
}

}  // namespace

// Long by design: one pybind11 chain per bound class, an entry per bound name
// (declarative; split, a class's bindings would be spread over functions).
void bind_trajectory(py::module_& m) {
  m.def("rigid_end_effector", [](const py::object& lengths, const py::object& theta) {
        Eigen::VectorXd l = as_any_vector(lengths, "lengths");
        return Eigen::Vector2d(rigid_end_effector(l, as_vector(theta, "theta", l.size())));
      }, py::arg("lengths"), py::arg("theta"),
      "End effector [m] (2,) of the rigid arm with link lengths (n,) at joint angles theta (n,) [rad].");
  m.def("rigid_jacobian", [](const py::object& lengths, const py::object& theta) {
        Eigen::VectorXd l = as_any_vector(lengths, "lengths");
        return Eigen::MatrixXd(rigid_jacobian(l, as_vector(theta, "theta", l.size())));
      }, py::arg("lengths"), py::arg("theta"), "∂p/∂θ of the rigid arm, shape (2, n).");
  m.def("two_link_ik", [](double l0, double l1, const py::object& target, const std::string& elbow) {
        const Elbow e = elbow_from_name(elbow);
        auto [pts, single] = as_points(target, "target");
        Matrix out(pts.rows(), 2);
        for (Eigen::Index k = 0; k < pts.rows(); ++k) {
          try {
            out.row(k) = two_link_ik(l0, l1, pts.row(k).transpose(), e).transpose();
          } catch (const std::invalid_argument& err) {
            if (single) throw;
            throw py::value_error("target[" + std::to_string(k) + "]: " + err.what());
          }
        }
        return rows_or_single(out, single);
      }, py::arg("l0"), py::arg("l1"), py::arg("target"), py::arg("elbow") = "down",
      R"(Joint angles (θ_0, θ_1) [rad] of the rigid two-link arm with link lengths l0, l1 [m]
reaching target (2,) -> (2,), or (K, 2) -> (K, 2). elbow='down': θ_1 >= 0, 'up': θ_1 <= 0.
ValueError naming the target when it is out of reach.)");
  m.def("two_link_ik_motion", [](double l0, double l1, const py::object& position, const py::object& velocity,
                                 const py::object& acceleration, const std::string& elbow) {
        const Elbow e = elbow_from_name(elbow);
        auto [p, single] = as_points(position, "position");
        auto [v, sv] = as_points(velocity, "velocity");
        auto [a, sa] = as_points(acceleration, "acceleration");
        if (v.rows() != p.rows() || a.rows() != p.rows())
          throw py::value_error("position, velocity and acceleration must have the same shape (samples, 2)");
        Matrix th(p.rows(), 2), thd(p.rows(), 2), thdd(p.rows(), 2);
        for (Eigen::Index k = 0; k < p.rows(); ++k) {
          try {
            JointMotion jm = two_link_ik_motion(l0, l1, p.row(k).transpose(), v.row(k).transpose(), a.row(k).transpose(), e);
            th.row(k) = jm.position.transpose();
            thd.row(k) = jm.velocity.transpose();
            thdd.row(k) = jm.acceleration.transpose();
          } catch (const std::invalid_argument& err) {
            if (single) throw;
            throw py::value_error("sample " + std::to_string(k) + ": " + err.what());
          }
        }
        return py::make_tuple(rows_or_single(th, single), rows_or_single(thd, single), rows_or_single(thdd, single));
      }, py::arg("l0"), py::arg("l1"), py::arg("position"), py::arg("velocity"), py::arg("acceleration"),
      py::arg("elbow") = "down",
      R"((θ, θ̇, θ̈) of the rigid two-link arm for end-effector position [m], velocity [m/s] and
acceleration [m/s²], each (2,) or (K, 2); θ̇ = J⁻¹ṗ, θ̈ = J⁻¹(p̈ − J̇θ̇). ValueError when out of
reach or at a singular (stretched or folded) configuration.)");

  py::class_<DlsResult>(m, "DlsResult", "Result of dls_ik: theta (n,) [rad], residual [m], iterations.")
      .def_readonly("theta", &DlsResult::theta)
      .def_readonly("residual", &DlsResult::residual)
      .def_readonly("iterations", &DlsResult::iterations)
      .def("__repr__", [](const DlsResult& r) {
        return "DlsResult(residual=" + std::to_string(r.residual) + ", iterations=" + std::to_string(r.iterations) + ")";
      });
  m.def("dls_ik", [](const py::object& lengths, const py::object& target, const py::object& initial, double damping,
                     double tolerance, int max_iterations) {
        Eigen::VectorXd l = as_any_vector(lengths, "lengths");
        Eigen::VectorXd init = initial.is_none() ? Eigen::VectorXd::Constant(l.size(), 0.1) : as_vector(initial, "initial", l.size());
        return dls_ik(l, as_vector(target, "target", 2), init, DlsOptions{damping, tolerance, max_iterations});
      }, py::arg("lengths"), py::arg("target"), py::arg("initial") = py::none(), py::arg("damping") = 1e-3,
      py::arg("tolerance") = 1e-12, py::arg("max_iterations") = 500,
      R"(Damped-least-squares IK of the rigid n-link arm: joint angles reaching target (2,) from
`initial` (n,), default 0.1 rad each; converged when the residual is at most `tolerance` [m], then
polished to round-off (up to four more steps while they reduce it). ValueError when the target is
beyond the reach, RuntimeError
(with the residual) when it does not converge within max_iterations.)");

  py::class_<JointTrajectory>(m, "JointTrajectory", R"(Prescribed joint motion θ(t): piecewise Hermite
polynomials through knots (cubic: θ, θ̇ per knot; quintic: θ, θ̇, θ̈ per knot, C²; nonic: θ, θ̇, θ̈ per
knot with θ⃛ = θ⁗ = 0 there, C⁴, as inverse dynamics through elastic joints needs).

JointTrajectory(times (K,), positions (K, n), velocities (K, n), accelerations (K, n) or None, interpolation='quintic').
Times increase; an interior time given twice is a jump (the first row its left limit, the second its
right one), a breakpoint where track() ends its steps. See rest_to_rest, via_points and
flexarm.trajectories for builders.)")
      .def(py::init(&make_trajectory), py::arg("times"), py::arg("positions"), py::arg("velocities"),
           py::arg("accelerations") = py::none(), py::arg("interpolation") = "quintic")
      .def_static("rest_to_rest", [](const py::object& start, const py::object& end, double duration,
                                     const std::string& profile, double start_time) {
             Eigen::VectorXd s = as_any_vector(start, "start");
             return JointTrajectory::rest_to_rest(s, as_vector(end, "end", s.size()), duration,
                                                  interpolation_from_name(profile), start_time);
           }, py::arg("start"), py::arg("end"), py::arg("duration"), py::arg("profile") = "quintic",
           py::arg("start_time") = 0.0,
           "Rest-to-rest move from start (n,) to end (n,) [rad] over duration [s]: profile 'cubic', 'quintic' or 'nonic' (C⁴).")
      .def_static("via_points", [](const py::object& times, const py::object& points, const std::string& profile) {
             Matrix p = as_matrix(points, "points");
             return JointTrajectory::via_points(as_any_vector(times, "times"), p, interpolation_from_name(profile));
           }, py::arg("times"), py::arg("points"), py::arg("profile") = "quintic",
           "Through points (K, n) [rad] at times (K,) [s], at rest at each: rest-to-rest pieces.")
      .def_property_readonly("joints", &JointTrajectory::joints)
      .def_property_readonly("knots", &JointTrajectory::knots)
      .def_property_readonly("start_time", &JointTrajectory::start_time)
      .def_property_readonly("end_time", &JointTrajectory::end_time)
      .def_property_readonly("duration", [](const JointTrajectory& t) { return t.end_time() - t.start_time(); })
      .def_property_readonly("interpolation", [](const JointTrajectory& t) { return interpolation_name(t.interpolation()); })
      .def_property_readonly("continuity", &JointTrajectory::continuity,
                             "Highest derivative continuous everywhere: 1 (cubic), 2 (quintic), 4 (nonic).")
      .def_property_readonly("times", &JointTrajectory::times)
      .def_property_readonly("positions", &JointTrajectory::positions)
      .def_property_readonly("velocities", &JointTrajectory::velocities)
      .def_property_readonly("accelerations", &JointTrajectory::accelerations)
      .def_property_readonly("breakpoints", &JointTrajectory::breakpoints, "Interior knots where θ̈ may jump (cubic).")
      .def("evaluate", [](const JointTrajectory& tr, const py::object& t) -> py::tuple {
             const int n = tr.joints();
             auto ta = as_array(t, "t");
             if (ta.ndim() > 1) throw py::value_error("t must be a number or a 1-D array of times [s]");
             const Eigen::Index K = ta.size();
             Matrix th(K, n), thd(K, n), thdd(K, n);
             Eigen::VectorXd a(n), b(n), c(n);
             for (Eigen::Index k = 0; k < K; ++k) {
               tr.evaluate(ta.data()[k], a, b, c);
               th.row(k) = a.transpose();
               thd.row(k) = b.transpose();
               thdd.row(k) = c.transpose();
             }
             const bool single = ta.ndim() == 0;
             return py::make_tuple(rows_or_single(th, single), rows_or_single(thd, single), rows_or_single(thdd, single));
           }, py::arg("t"), "(θ, θ̇, θ̈) at t: each (n,) for a number, (len(t), n) for an array.")
      .def("__repr__", [](const JointTrajectory& t) {
        return "JointTrajectory(joints=" + std::to_string(t.joints()) + ", knots=" + std::to_string(t.knots()) +
               ", interpolation='" + interpolation_name(t.interpolation()) + "', start_time=" +
               std::to_string(t.start_time()) + ", end_time=" + std::to_string(t.end_time()) + ")";
      })
      .def(py::pickle(
          [](const JointTrajectory& t) {
            return py::make_tuple(t.times(), t.positions(), t.velocities(), t.accelerations(), interpolation_name(t.interpolation()));
          },
          [](const py::tuple& s) {
            return JointTrajectory(s[0].cast<Eigen::VectorXd>(), s[1].cast<Matrix>(), s[2].cast<Matrix>(),
                                   s[3].cast<Matrix>(), interpolation_from_name(s[4].cast<std::string>()));
          }));

  m.def("tracking_step_limit", [](const BoundArm& a, const py::object& trajectory) {
        if (trajectory.is_none()) return tracking_step_limit(a.model, Eigen::VectorXd::Zero(a.model.n_links()));
        if (py::isinstance<JointTrajectory>(trajectory))
          return tracking_step_limit(a.model, trajectory.cast<const JointTrajectory&>());
        return tracking_step_limit(a.model, as_vector(trajectory, "theta0", a.model.n_links()));
      }, py::arg("arm"), py::arg("joint_trajectory") = py::none(),
      R"(Largest RK4 step [s] track() accepts: 2.78/ω_max, ω_max the highest joints-locked modal
frequency over the straight arm and configurations sampled along joint_trajectory (or at joint
angles theta0 (n,); None: straight arm only). inf when every link is rigid.)");

  m.def("track", [](BoundArm& a, const JointTrajectory& trajectory, double dt, int record_every, const py::object& t_end,
                    const std::string& initial_modes, bool check_stability, const std::string& method,
                    double rho_inf, const py::object& cancel) {
        TrackingOptions o;
        o.dt = dt;
        o.method = method_from_name(method);
        o.rho_inf = rho_inf;
        o.record_every = record_every;
        if (!t_end.is_none()) o.t_end = t_end.cast<double>();
        o.initial_modes = initial_modes_from_name(initial_modes);
        o.check_stability = check_stability;
        // The loop runs without the GIL (so that threads and sweeps run in
        // parallel) on a workspace of its own; the poll hook takes the GIL
        // back to let Python handle signals such as Ctrl-C. Off the main thread
        // (a sweep's worker) signals never arrive: there `cancel`, an object
        // with is_set() (a threading.Event), stops the run as KeyboardInterrupt.
        // Held by pointer: the caller's reference keeps it alive, and copies of
        // the hook are made without the GIL.
        PyObject* const stop = cancel.is_none() ? nullptr : cancel.ptr();
        o.poll = [stop] {
          py::gil_scoped_acquire gil;
          if (PyErr_CheckSignals() != 0) throw py::error_already_set();
          if (stop != nullptr && py::handle(stop).attr("is_set")().cast<bool>()) {
            PyErr_SetString(PyExc_KeyboardInterrupt, "track: cancelled (the sweep it runs in was interrupted)");
            throw py::error_already_set();
          }
        };
        TrackingResult r;
        {
          Workspace ws(a.model);
          py::gil_scoped_release release;
          r = track(a.model, ws, trajectory, o);
        }
        py::dict d;
        d["t"] = r.t;
        d["q"] = r.q;
        d["qd"] = r.qd;
        d["qdd"] = r.qdd;
        d["tau"] = r.tau;
        d["link_torques"] = r.link_torques;
        d["motor_torque_error"] = r.motor_torque_error;
        d["reaction_forces"] = r.reaction_forces;
        d["tip_deflections"] = r.tip_deflections;
        d["end_effector"] = r.end_effector;
        d["end_effector_velocity"] = r.end_effector_velocity;
        d["end_effector_acceleration"] = r.end_effector_acceleration;
        d["commanded_end_effector"] = r.commanded_end_effector;
        d["com_position"] = r.com_position;
        d["com_velocity"] = r.com_velocity;
        d["com_acceleration"] = r.com_acceleration;
        d["dt"] = r.dt;
        d["record_every"] = r.record_every;
        d["steps"] = r.steps;
        d["stable_step"] = r.stable_step;
        d["static_iterations"] = r.static_iterations;
        d["method"] = method_name(o.method);
        d["rho_inf"] = o.method == Method::generalized_alpha ? o.rho_inf : 0.0;
        return d;
      }, py::arg("arm"), py::arg("joint_trajectory"), py::arg("dt"), py::arg("record_every") = 1,
      py::arg("t_end") = py::none(), py::arg("initial_modes") = "static", py::arg("check_stability") = true,
      py::arg("method") = "rk4", py::arg("rho_inf") = default_rho_inf, py::arg("cancel") = py::none(),
      "Flexible inverse dynamics (tracking.hpp) as a dict of arrays; use flexarm.track for a TrackingResult.");
}

}  // namespace flexarm::python
