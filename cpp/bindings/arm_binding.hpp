// The arm as Python sees it: the immutable model plus one workspace for the
// calls made from Python (which hold the GIL, so one workspace suffices).
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <Eigen/Core>
#include <memory>
#include <string>

#include "flexarm/arm.hpp"
#include "flexarm/workspace.hpp"

namespace flexarm::python {

struct BoundArm {
  explicit BoundArm(Arm arm) : model(std::move(arm)), ws(model) {}
  Arm model;
  Workspace ws;
  // One shared copy of the (immutable) model for the steppers: every copy of
  // an environment reset with this arm reads the same Arm (one set of modal
  // integrals in the caches, not one per copy), made at the first call.
  std::shared_ptr<const Arm> shared() const {
    if (!shared_) shared_ = std::make_shared<const Arm>(model);
    return shared_;
  }

 private:
  mutable std::shared_ptr<const Arm> shared_;
};

// A 1-D float array argument of the expected length, or ValueError naming it.
inline Eigen::VectorXd as_vector(const pybind11::handle& obj, const char* name, Eigen::Index expected) {
  namespace py = pybind11;
  py::array_t<double, py::array::c_style | py::array::forcecast> a;
  try {
    a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(obj);
  } catch (const py::error_already_set&) {
  }
  if (!a) throw py::value_error(std::string(name) + " must be an array of numbers");
  if (a.ndim() != 1 || a.size() != expected)
    throw py::value_error(std::string(name) + " has shape " + std::string(py::str(py::tuple(py::cast(std::vector<py::ssize_t>(a.shape(), a.shape() + a.ndim()))))) +
                          ", expected (" + std::to_string(expected) + ",)");
  return Eigen::Map<const Eigen::VectorXd>(a.data(), expected);
}

}  // namespace flexarm::python
