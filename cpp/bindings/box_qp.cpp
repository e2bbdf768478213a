// The box-constrained QP solver (box_qp.hpp): argument conversion only.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>

#include "bindings.hpp"
#include "flexarm/box_qp.hpp"

namespace py = pybind11;

namespace flexarm::python {

void bind_box_qp(py::module_& m) {
  m.def(
      "box_qp",
      [](const Eigen::MatrixXd& H, const Eigen::VectorXd& g, const Eigen::VectorXd& lb, const Eigen::VectorXd& ub,
         const py::object& active, int max_iter) -> py::tuple {
        Eigen::VectorXi s;
        if (!active.is_none()) s = active.cast<Eigen::VectorXi>();
        BoxQPResult r;
        {
          py::gil_scoped_release release;
          r = box_qp(H, g, lb, ub, s, max_iter);
        }
        if (!r.converged) return py::make_tuple(py::none(), r.iterations, py::none());
        return py::make_tuple(r.u, r.iterations, r.active);
      },
      py::arg("H"), py::arg("g"), py::arg("lb"), py::arg("ub"), py::arg("active") = py::none(),
      py::arg("max_iter") = 50,
      "min ½ uᵀHu + gᵀu subject to lb ≤ u ≤ ub (H positive definite), exactly, by the primal–dual\n"
      "active-set method of Hintermüller, Ito and Kunisch (2002). active: a first guess of the sets\n"
      "(−1 lower, +1 upper, 0 free; another length is ignored). Returns (u, iterations, sets), or\n"
      "(None, iterations, None) when the sets do not settle in max_iter iterations or H is not\n"
      "positive definite on a free block.");
}

}  // namespace flexarm::python
