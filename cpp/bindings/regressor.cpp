// The regressor form (regressor.hpp, docs/theory.md §17) as methods of Arm.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "arm_binding.hpp"
#include "bindings.hpp"
#include "flexarm/regressor.hpp"

namespace py = pybind11;

namespace flexarm::python {

void bind_regressor(py::module_& m) {
  auto arm = py::reinterpret_borrow<py::class_<BoundArm>>(m.attr("Arm"));
  arm.def("regressor",
          [](BoundArm& a, const py::object& q, const py::object& qd, const py::object& qdd) {
            const int N = a.model.dof();
            Eigen::VectorXd qv = as_vector(q, "q", N), qdv = as_vector(qd, "qd", N), qddv = as_vector(qdd, "qdd", N);
            Eigen::MatrixXd Y(N, a.model.parameters().size());
            regressor(a.model, a.ws, qv, qdv, qddv, Y);
            return py::make_tuple(Y, a.model.parameter_names());
          },
          py::arg("q"), py::arg("qd"), py::arg("qdd"),
          "(Y (N, P), names): the whole generalised force M q̈ + h + K q + D q̇ + G = Y @ parameters() at\n"
          "(q, qd, qdd) for the arm's fixed mode basis (docs/theory.md §17). Column k is the equations\n"
          "evaluated with the unit parameter vector e_k (exact, no differences); names[k] names it.");
  arm.def("energy_regressor",
          [](BoundArm& a, const py::object& q, const py::object& qd) {
            const int N = a.model.dof(), P = a.model.parameters().size();
            Eigen::VectorXd qv = as_vector(q, "q", N), qdv = as_vector(qd, "qd", N);
            Eigen::VectorXd t(P), u(P);
            energy_regressor(a.model, a.ws, qv, qdv, t, u);
            return py::make_tuple(t, u);
          },
          py::arg("q"), py::arg("qd"),
          "(t (P,), u (P,)) with kinetic energy T = t @ parameters() and potential energy (elastic plus\n"
          "gravity) U = u @ parameters() at (q, qd), for the arm's fixed mode basis (docs/theory.md §17).");
}

}  // namespace flexarm::python
