// The horizon linearisation of multiple shooting (shooting.hpp) as a method
// of Arm: argument conversion and the (K, 2N, 2N) / (K, 2N, n) arrays only.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>

#include <limits>
#include <string>
#include <vector>

#include "arm_binding.hpp"
#include "bindings.hpp"
#include "flexarm/shooting.hpp"

namespace py = pybind11;

namespace flexarm::python {
namespace {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// A 2-D float array (rows, cols) or ValueError naming it.
Eigen::MatrixXd as_matrix(const py::handle& obj, const char* name, Eigen::Index cols, const char* what) {
  py::array_t<double, py::array::c_style | py::array::forcecast> a;
  try {
    a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(obj);
  } catch (const py::error_already_set&) {
  }
  if (!a) throw py::value_error(std::string(name) + " must be an array of numbers");
  if (a.ndim() != 2 || a.shape(1) != cols || a.shape(0) < 1) {
    std::string s = "(";
    for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
    s += a.ndim() == 1 ? ",)" : ")";
    throw py::value_error(std::string(name) + " has shape " + s + ", expected (K, " + std::to_string(cols) + "): " + what);
  }
  return Eigen::Map<const RowMatrix>(a.data(), a.shape(0), a.shape(1));
}

// K matrices of rows × cols as one (K, rows, cols) array; NaN where not computed.
py::array_t<double> stack(const std::vector<Eigen::MatrixXd>& Ms, Eigen::Index rows, Eigen::Index cols) {
  const auto K = static_cast<py::ssize_t>(Ms.size());
  py::array_t<double> out({K, static_cast<py::ssize_t>(rows), static_cast<py::ssize_t>(cols)});
  double* p = out.mutable_data();
  for (const auto& M : Ms) {
    Eigen::Map<RowMatrix> dst(p, rows, cols);
    if (M.size() == 0)
      dst.setConstant(std::numeric_limits<double>::quiet_NaN());
    else
      dst = M;
    p += rows * cols;
  }
  return out;
}

// A (K, rows, cols) float array as K matrices, or ValueError naming it.
std::vector<Eigen::MatrixXd> as_stack(const py::handle& obj, const char* name) {
  py::array_t<double, py::array::c_style | py::array::forcecast> a;
  try {
    a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(obj);
  } catch (const py::error_already_set&) {
  }
  if (!a || a.ndim() != 3)
    throw py::value_error(std::string(name) + " must be a 3-D array of numbers (one matrix per interval)");
  std::vector<Eigen::MatrixXd> out;
  const auto rows = a.shape(1), cols = a.shape(2);
  for (py::ssize_t k = 0; k < a.shape(0); ++k)
    out.emplace_back(Eigen::Map<const RowMatrix>(a.data() + k * rows * cols, rows, cols));
  return out;
}

}  // namespace

void bind_shooting(py::module_& m) {
  auto arm = py::reinterpret_borrow<py::class_<BoundArm>>(m.attr("Arm"));
  arm.def(
      "linearize_horizon",
      [](const BoundArm& a, const py::object& X, const py::object& U, double dt, const std::string& method,
         int substeps, const py::object& sensitivities, int threads, bool check_stability) -> py::object {
        const int N = a.model.dof(), n = a.model.n_links();
        const Eigen::MatrixXd Xm = as_matrix(X, "X", 2 * N, "one node state (q, qd) per interval");
        const Eigen::MatrixXd Um = as_matrix(U, "U", n, "one row of joint torques per interval");
        std::vector<bool> flags;
        bool any = true;
        if (py::isinstance<py::bool_>(sensitivities)) {
          any = sensitivities.cast<bool>();
          if (!any) flags.assign(static_cast<std::size_t>(Xm.rows()), false);
        } else {
          if (!py::isinstance<py::iterable>(sensitivities))
            throw py::value_error("sensitivities must be True, False or one bool per interval");
          try {
            for (const auto& f : py::iterable(sensitivities)) flags.push_back(f.cast<bool>());
          } catch (const py::error_already_set&) {
            throw py::value_error("sensitivities must be True, False or one bool per interval");
          } catch (const py::cast_error&) {
            throw py::value_error("sensitivities must be True, False or one bool per interval");
          }
        }
        HorizonOptions o;
        o.method = method_from_name(method);
        o.substeps = substeps;
        o.threads = threads;
        o.check_stability = check_stability;
        HorizonLinearization r;
        {
          py::gil_scoped_release release;
          r = linearize_horizon(a.model, Xm, Um, dt, flags, o);
        }
        py::object ends = py::cast(RowMatrix(r.end_states));
        if (!any) return ends;
        return py::make_tuple(ends, stack(r.A, 2 * N, 2 * N), stack(r.B, 2 * N, n));
      },
      py::arg("X"), py::arg("U"), py::arg("dt"), py::arg("method") = "rk4", py::arg("substeps") = 0,
      py::arg("sensitivities") = true, py::arg("threads") = 1, py::arg("check_stability") = true,
      "Linearisation of a multiple-shooting horizon: for every interval k, from its own node state X[k]\n"
      "(X (K, 2N)) with the torques U[k] held (U (K, n)) for dt [s] in `substeps` steps (0: the fewest\n"
      "stable steps), the end state Φ(X[k], U[k]) and its exact Jacobians A[k] = ∂Φ/∂x (2N, 2N) and\n"
      "B[k] = ∂Φ/∂u (2N, n) — the same map and chain rule as rollout() of that interval alone.\n"
      "sensitivities: True (every interval), False (end states only: returns just those), or one bool per\n"
      "interval (A[k], B[k] are NaN where False). threads: worker threads over blocks of intervals (0: one\n"
      "per hardware thread); the result does not depend on it. Returns (end_states (K, 2N), A, B).");
  m.def(
      "condense_horizon",
      [](const py::object& A, const py::object& B, const py::object& d, const py::object& dx0, const py::object& W,
         const py::object& R, const py::object& e, const py::object& r) {
        const auto As = as_stack(A, "A"), Bs = as_stack(B, "B"), Ws = as_stack(W, "W");
        const Eigen::Index nx = As.empty() ? 0 : As[0].rows();
        const Eigen::Index n = Bs.empty() ? 0 : Bs[0].cols();
        const Eigen::MatrixXd dm = as_matrix(d, "d", nx, "one defect per interval");
        const Eigen::MatrixXd em = as_matrix(e, "e", nx, "one state offset per interval");
        const Eigen::MatrixXd rm = as_matrix(r, "r", n, "one torque offset per interval");
        const Eigen::MatrixXd Rm = as_matrix(R, "R", n, "the n x n torque weight");
        const Eigen::VectorXd x0 = as_vector(dx0, "dx0", nx);
        CondensedHorizon c = condense_horizon(As, Bs, dm, x0, Ws, Rm, em, rm);
        const auto K = static_cast<py::ssize_t>(As.size());
        py::array_t<double> G({K, static_cast<py::ssize_t>(nx), static_cast<py::ssize_t>(K * n)});
        Eigen::Map<RowMatrix>(G.mutable_data(), K * nx, K * n) = c.G;
        return py::make_tuple(c.H, c.g, G, RowMatrix(c.c));
      },
      py::arg("A"), py::arg("B"), py::arg("d"), py::arg("dx0"), py::arg("W"), py::arg("R"), py::arg("e"), py::arg("r"),
      "The condensed QP of a linearised horizon δx_{k+1} = A[k] δx_k + B[k] δu_k + d[k] from dx0: with\n"
      "δx_{k+1} = c_k + G_k δU, ½ Σ_k (|e[k] + δx_{k+1}|²_{W[k]} + |r[k] + δu_k|²_R) = ½ δUᵀ H δU + gᵀ δU + const.\n"
      "A, W (K, 2N, 2N), B (K, 2N, n), d, e (K, 2N), R (n, n), r (K, n). Returns (H (K n, K n), g (K n),\n"
      "G (K, 2N, K n), c (K, 2N)); O(K²) backward recursions (shooting.hpp).");
}

}  // namespace flexarm::python
