// The recorded model (cpp/src/tape_model.hpp) as numpy arrays, for
// flexarm.casadi to replay on casadi.SX (docs/casadi.md). Internal.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "../src/tape_model.hpp"
#include "arm_binding.hpp"
#include "bindings.hpp"

namespace py = pybind11;

namespace flexarm::python {
namespace {
template <class T>
py::array_t<T> to_array(const std::vector<T>& v) {
  py::array_t<T> a(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}
}  // namespace

void bind_tape(py::module_& m) {
  m.def("_record_tape",
        [](const BoundArm& a, const std::string& what, bool with_parameters, int link, double x) {
          const detail::Tape t = detail::record_model(a.model, what, with_parameters, link, x);
          py::dict d;
          d["op"] = to_array(t.op);
          d["arg0"] = to_array(t.arg0);
          d["arg1"] = to_array(t.arg1);
          d["value"] = to_array(t.value);
          d["inputs"] = to_array(t.inputs);
          d["outputs"] = to_array(t.outputs);
          return d;
        },
        py::arg("arm"), py::arg("what"), py::arg("with_parameters") = false, py::arg("link") = 0,
        py::arg("x") = 0.0,
        "Internal: the model recorded as an operation tape (op, arg0, arg1, value, inputs, outputs arrays;\n"
        "op codes 0 input, 1 constant, 2 add, 3 sub, 4 mul, 5 div, 6 neg, 7 sin, 8 cos, 9 sqrt, 10 asin).");
}

}  // namespace flexarm::python
