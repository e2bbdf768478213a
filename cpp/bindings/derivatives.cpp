// Exact derivatives of the dynamics, discrete-time steps and rollouts with
// sensitivities (derivatives.hpp, docs/theory.md §14), as methods of Arm.
// Each call builds its DerivativeWorkspace (the Python call overhead
// dominates at these sizes); rollouts loop in C++ with one workspace.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>

#include <string>

#include "arm_binding.hpp"
#include "bindings.hpp"
#include "flexarm/derivatives.hpp"
#include "flexarm/dynamics.hpp"

namespace py = pybind11;

namespace flexarm::python {
namespace {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// U: (K, n) torques, one row per interval.
Eigen::MatrixXd as_torques(const py::handle& obj, int n) {
  py::array_t<double, py::array::c_style | py::array::forcecast> a;
  try {
    a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(obj);
  } catch (const py::error_already_set&) {
  }
  if (!a) throw py::value_error("U must be an array of numbers");
  if (a.ndim() != 2 || a.shape(1) != n || a.shape(0) < 1) {
    std::string s = "(";
    for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
    s += a.ndim() == 1 ? ",)" : ")";
    throw py::value_error("U has shape " + s + ", expected (K, " + std::to_string(n) +
                          "): one row of joint torques per interval, K >= 1");
  }
  return Eigen::Map<const RowMatrix>(a.data(), a.shape(0), a.shape(1));
}

}  // namespace

void bind_derivatives(py::module_& m) {
  auto arm = py::reinterpret_borrow<py::class_<BoundArm>>(m.attr("Arm"));
  arm.def("inverse_dynamics_derivatives",
          [](const BoundArm& a, const py::object& q, const py::object& qd, const py::object& qdd) {
            const int N = a.model.dof();
            Eigen::VectorXd qv = as_vector(q, "q", N), qdv = as_vector(qd, "qd", N), qddv = as_vector(qdd, "qdd", N);
            DerivativeWorkspace dws(a.model);
            Eigen::MatrixXd dq(N, N), dqd(N, N);
            inverse_dynamics_derivatives(a.model, dws, qv, qdv, qddv, dq, dqd);
            return py::make_tuple(dq, dqd, mass_matrix(a.model, qv));
          },
          py::arg("q"), py::arg("qd"), py::arg("qdd"),
          "(∂f/∂q, ∂f/∂q̇, ∂f/∂q̈ = M), each (N, N), of the inverse dynamics f = M q̈ + h + K q + D q̇ + G\n"
          "at (q, qd, qdd); exact (forward-mode automatic differentiation), docs/theory.md §14.");
  arm.def("forward_dynamics_derivatives",
          [](const BoundArm& a, const py::object& q, const py::object& qd, const py::object& tau) {
            const int N = a.model.dof(), n = a.model.n_links();
            Eigen::VectorXd qv = as_vector(q, "q", N), qdv = as_vector(qd, "qd", N), tv = as_vector(tau, "tau", n);
            DerivativeWorkspace dws(a.model);
            Eigen::VectorXd qdd(N);
            Eigen::MatrixXd aq(N, N), av(N, N), au(N, n);
            forward_dynamics_derivatives(a.model, dws, qv, qdv, tv, qdd, aq, av, au);
            return py::make_tuple(aq, av, au);
          },
          py::arg("q"), py::arg("qd"), py::arg("tau"),
          "(∂q̈/∂q (N, N), ∂q̈/∂q̇ (N, N), ∂q̈/∂τ (N, n)) of the forward dynamics at (q, qd, tau); exact,\n"
          "docs/theory.md §14.");
  arm.def("step",
          [](const BoundArm& a, const py::object& x, const py::object& u, double dt, const std::string& method,
             bool check_stability) {
            const int N = a.model.dof();
            Eigen::VectorXd xv = as_vector(x, "x", 2 * N), uv = as_vector(u, "u", a.model.n_links());
            DerivativeWorkspace dws(a.model);
            Eigen::VectorXd xn(2 * N);
            step(a.model, dws, xv, uv, dt, method_from_name(method), xn, check_stability);
            return xn;
          },
          py::arg("x"), py::arg("u"), py::arg("dt"), py::arg("method") = "rk4", py::arg("check_stability") = true,
          "Next state x⁺ (2N,) of x = (q, q̇) after one step dt [s] with the torques u (n,) held constant:\n"
          "method 'rk4' or 'semi_implicit_euler'. check_stability: ValueError when dt exceeds the method's stable\n"
          "step for the arm's highest frequency.");
  arm.def("step_derivatives",
          [](const BoundArm& a, const py::object& x, const py::object& u, double dt, const std::string& method,
             bool check_stability) {
            const int N = a.model.dof(), n = a.model.n_links();
            Eigen::VectorXd xv = as_vector(x, "x", 2 * N), uv = as_vector(u, "u", n);
            DerivativeWorkspace dws(a.model);
            Eigen::VectorXd xn(2 * N);
            Eigen::MatrixXd A(2 * N, 2 * N), B(2 * N, n);
            step_derivatives(a.model, dws, xv, uv, dt, method_from_name(method), xn, A, B, check_stability);
            return py::make_tuple(A, B);
          },
          py::arg("x"), py::arg("u"), py::arg("dt"), py::arg("method") = "rk4", py::arg("check_stability") = true,
          "(A_d (2N, 2N), B_d (2N, n)) = (∂x⁺/∂x, ∂x⁺/∂u) of step(x, u, dt, method), exact for that map\n"
          "(chain rule through the stages), docs/theory.md §14.");
  arm.def("rollout",
          [](const BoundArm& a, const py::object& x0, const py::object& U, double dt, const std::string& method,
             int substeps, bool sensitivities, bool check_stability) -> py::object {
            const int N = a.model.dof(), n = a.model.n_links();
            Eigen::VectorXd xv = as_vector(x0, "x0", 2 * N);
            Eigen::MatrixXd Uv = as_torques(U, n);
            Rollout r = rollout(a.model, xv, Uv, dt, method_from_name(method), substeps, sensitivities, check_stability);
            if (!sensitivities) return py::cast(r.states);
            return py::make_tuple(r.states, r.dxK_dx0, r.dxK_dU);
          },
          py::arg("x0"), py::arg("U"), py::arg("dt"), py::arg("method") = "rk4", py::arg("substeps") = 0,
          py::arg("sensitivities") = true, py::arg("check_stability") = true,
          "Rollout of piecewise-constant torques U (K, n), row k acting over [k dt, (k+1) dt), from x0 = (q, q̇)\n"
          "(2N,): each interval is `substeps` steps of dt/substeps (0: the fewest stable steps).\n"
          "Returns (states (K+1, 2N), ∂x_K/∂x0 (2N, 2N), ∂x_K/∂U (2N, K·n)); column k·n + j of the last is\n"
          "∂x_K/∂U[k, j], so the gradient of a function g(x_K) is (dxK_dU.T @ ∇g).reshape(K, n).\n"
          "sensitivities=False returns the states only.");
}

}  // namespace flexarm::python
