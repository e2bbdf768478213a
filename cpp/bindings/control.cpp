// Bindings of the vibration-control sources: input shapers (input_shaper.hpp)
// and whole-arm state feedback (state_feedback.hpp). Argument conversion and
// docstrings only.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <memory>

#include "bindings.hpp"
#include "flexarm/input_shaper.hpp"
#include "flexarm/joint_trajectory.hpp"
#include "flexarm/state_feedback.hpp"

namespace py = pybind11;

namespace flexarm::python {
namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

Array as_array(const py::handle& obj, const std::string& name) {
  Array a;
  try {
    a = Array::ensure(obj);
  } catch (const py::error_already_set&) {
  }
  if (!a) throw py::value_error(name + " = " + std::string(py::repr(obj)) + " is invalid: expected an array of numbers");
  return a;
}

std::string shape_text(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

double as_double(const py::handle& h, const std::string& name) {
  if (!is_number(h))
    throw py::value_error(name + " = " + std::string(py::repr(h)) + " is invalid: expected a number");
  return h.cast<double>();
}

Eigen::VectorXd as_vector1(const py::handle& h, const std::string& name) {
  Array a = as_array(h, name);
  if (a.ndim() != 1) throw py::value_error(name + " has shape " + shape_text(a) + ": expected a 1-D array");
  return Eigen::Map<const Eigen::VectorXd>(a.data(), a.size());
}

std::vector<double> as_list(const py::handle& h, const std::string& name) {
  const Eigen::VectorXd v = as_vector1(h, name);
  return {v.data(), v.data() + v.size()};
}

Eigen::MatrixXd as_matrix(const py::handle& h, const std::string& name) {
  Array a = as_array(h, name);
  if (a.ndim() != 2) throw py::value_error(name + " has shape " + shape_text(a) + ": expected a 2-D array");
  using RM = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  return Eigen::Map<const RM>(a.data(), a.shape(0), a.shape(1));
}

std::vector<TorqueProfile> as_feedforward(const py::object& ff) {
  std::vector<TorqueProfile> out;
  if (ff.is_none()) return out;
  if (!py::isinstance<py::sequence>(ff) || py::isinstance<py::str>(ff))
    throw py::value_error("StateFeedback.feedforward = " + std::string(py::repr(ff)) +
                          " is invalid: expected None or a list with one profile (or number) per joint");
  const auto seq = py::reinterpret_borrow<py::sequence>(ff);
  for (std::size_t i = 0; i < seq.size(); ++i)
    out.push_back(to_profile(seq[i], "StateFeedback.feedforward[" + std::to_string(i) + "]"));
  return out;
}

StateFeedback make_feedback(const py::object& K, const py::object& reference, const py::object& feedforward,
                            const py::object& reference_times) {
  Eigen::MatrixXd gain = as_matrix(K, "StateFeedback.K");
  std::vector<TorqueProfile> ff = as_feedforward(feedforward);
  if (reference_times.is_none()) {
    Eigen::VectorXd ref;
    if (!reference.is_none()) {
      Array a = as_array(reference, "StateFeedback.reference");
      if (a.ndim() != 1)
        throw py::value_error("StateFeedback.reference has shape " + shape_text(a) +
                              ": expected a state x = (q, qd) of 2·dof entries, or a (T, 2·dof) table with "
                              "reference_times");
      ref = Eigen::Map<const Eigen::VectorXd>(a.data(), a.size());
    }
    return StateFeedback(std::move(gain), std::move(ref), std::move(ff));
  }
  if (reference.is_none())
    throw py::value_error("StateFeedback.reference is None but reference_times is given: expected a (T, 2·dof) "
                          "table of states, one row per time");
  std::vector<double> times = as_list(reference_times, "StateFeedback.reference_times");
  StateFeedback::RowMatrix states = as_matrix(reference, "StateFeedback.reference");
  return StateFeedback(std::move(gain), std::move(times), std::move(states), std::move(ff));
}

}  // namespace

// Long by design: one pybind11 chain per bound class, an entry per bound name
// (declarative; split, a class's bindings would be spread over functions).
void bind_control(py::module_& m) {
  py::class_<InputShaper>(m, "InputShaper", R"(InputShaper(kind, frequency_hz, damping_ratio=0.0, tolerance=0.05)

An input shaper (docs/theory.md §9): impulses of amplitudes A_i (sum 1) at times t_i that cancel
the residual vibration of a mode of frequency_hz [Hz] (> 0) and damping ratio (0 <= ζ < 1) when
convolved with a command. kind: "zv", "zvd", "zvdd" or "ei" (extra-insensitive, tolerable residual
vibration `tolerance` in (0, 1); for ζ > 0 its ζ = 0 amplitudes are placed on the damped period).
Several modes: a.convolve(b). shape(profile) gives the shaped profile (or JointTrajectory).)")
      .def(py::init([](const py::object& kind, const py::object& f, const py::object& zeta, const py::object& tol) {
             if (!py::isinstance<py::str>(kind))
               throw py::value_error("kind = " + std::string(py::repr(kind)) +
                                     " is invalid: expected one of 'zv', 'zvd', 'zvdd', 'ei'");
             return InputShaper(shaper_kind_from_name(kind.cast<std::string>()), as_double(f, "frequency_hz"),
                                as_double(zeta, "damping_ratio"), as_double(tol, "tolerance"));
           }),
           py::arg("kind"), py::arg("frequency_hz"), py::arg("damping_ratio") = 0.0, py::arg("tolerance") = 0.05)
      .def_static("from_impulses",
                  [](const py::object& times, const py::object& amplitudes) {
                    return InputShaper::from_impulses(as_list(times, "times"), as_list(amplitudes, "amplitudes"));
                  },
                  py::arg("times"), py::arg("amplitudes"),
                  "A shaper from explicit impulses: times >= 0 strictly increasing [s], amplitudes summing to 1.")
      .def_property_readonly("times", [](const InputShaper& s) {
        return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(s.times().data(), s.size()));
      }, "Impulse times [s], ascending, the first 0 for a designed shaper.")
      .def_property_readonly("amplitudes", [](const InputShaper& s) {
        return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(s.amplitudes().data(), s.size()));
      }, "Impulse amplitudes (sum 1).")
      .def_property_readonly("duration", &InputShaper::duration, "Last minus first impulse time [s]: the delay added.")
      .def_property_readonly("description", &InputShaper::description)
      .def("__len__", &InputShaper::size)
      .def("convolve", &InputShaper::convolve, py::arg("other"),
           "The shaper for both modes: all pairwise sums of times, products of amplitudes (equal times merged).")
      .def("sensitivity", [](const InputShaper& s, const py::object& f, double zeta) -> py::object {
             if (is_number(f)) {
               Eigen::VectorXd one(1);
               one[0] = f.cast<double>();
               return py::float_(s.sensitivity(one, zeta)[0]);
             }
             return py::cast(s.sensitivity(as_vector1(f, "frequencies_hz"), zeta));
           },
           py::arg("frequencies_hz"), py::arg("damping_ratio") = 0.0,
           R"(Residual vibration ratio V(f) of a mode of frequency f [Hz] (> 0) and damping ratio ζ driven by
the shaped command, relative to the unshaped one (the percentage-vibration formula):
V = exp(−ζωt_N) sqrt((Σ A_i e^{ζωt_i} cos ω_d t_i)² + (Σ A_i e^{ζωt_i} sin ω_d t_i)²).)")
      .def("shape", [](const InputShaper& s, const py::object& command) -> py::object {
             if (py::isinstance<JointTrajectory>(command)) return py::cast(shape(s, command.cast<const JointTrajectory&>()));
             return py::cast(shape(s, to_profile(command, "profile")));
           },
           py::arg("profile"),
           R"(The shaped command Σ_i A_i c(t − t_i): a Shaped profile for a profile or a number (usable as a torque
or as a JointPD target), or a JointTrajectory for a JointTrajectory (which must start and end at rest).)")
      .def("__repr__", [](const InputShaper& s) {
        return "InputShaper(" + s.description() + ", " + std::to_string(s.size()) + " impulses over " +
               std::to_string(s.duration()) + " s)";
      })
      .def(py::pickle(
          [](const InputShaper& s) { return py::make_tuple(s.times(), s.amplitudes(), s.description()); },
          [](const py::tuple& t) {
            return InputShaper::from_impulses(t[0].cast<std::vector<double>>(), t[1].cast<std::vector<double>>(),
                                              t[2].cast<std::string>());
          }));

  py::class_<StateFeedback>(m, "StateFeedback", R"(StateFeedback(K, reference=None, feedforward=None, reference_times=None)

Whole-arm state feedback τ = τ_ff(t) − K (x − x_ref(t)) with x = (q, q̇) (2·dof entries), evaluated
in C++ (docs/theory.md §15). Pass it as the whole `torques` argument of simulate / simulate_batch.
K: (n_links, 2·dof) gain (e.g. flexarm.lqr). reference: None (x_ref = 0), a state (2·dof,), or with
reference_times (T,) a (T, 2·dof) table of states, linear in between and held outside.
feedforward: None or one time profile (or number) per joint [N m].)")
      .def(py::init(&make_feedback), py::arg("K"), py::arg("reference") = py::none(),
           py::arg("feedforward") = py::none(), py::arg("reference_times") = py::none())
      .def_property_readonly("K", &StateFeedback::gain)
      .def_property_readonly("reference", [](const StateFeedback& s) -> py::object {
        if (s.reference_times().empty()) return py::cast(Eigen::VectorXd(s.reference_states().row(0).transpose()));
        return py::cast(s.reference_states());
      })
      .def_property_readonly("reference_times", [](const StateFeedback& s) -> py::object {
        if (s.reference_times().empty()) return py::none();
        return py::cast(s.reference_times());
      })
      .def_property_readonly("feedforward", [](const StateFeedback& s) -> py::object {
        if (s.feedforward().empty()) return py::none();
        py::list l;
        for (const auto& p : s.feedforward()) l.append(py::cast(p));
        return std::move(l);
      })
      .def_property_readonly("breakpoints", &StateFeedback::breakpoints)
      .def("__call__", [](const StateFeedback& s, double t, const py::object& q, const py::object& qd) {
             const Eigen::Index N = s.states() / 2;
             Eigen::VectorXd qv = as_vector1(q, "q"), qdv = as_vector1(qd, "qd");
             if (qv.size() != N || qdv.size() != N)
               throw py::value_error("q and qd must have " + std::to_string(N) + " entries (K has 2·" +
                                     std::to_string(N) + " columns)");
             Eigen::VectorXd tau(s.joints());
             s.evaluate(t, qv, qdv, tau);
             return tau;
           },
           py::arg("t"), py::arg("q"), py::arg("qd"), "Torques [N m] at time t for the state (q, qd).")
      .def("__repr__", &StateFeedback::describe)
      .def(py::pickle(
          [](const StateFeedback& s) {
            py::list ff;
            for (const auto& p : s.feedforward()) ff.append(py::cast(p));
            return py::make_tuple(s.gain(), s.reference_states(),
                                  s.feedforward().empty() ? py::object(py::none()) : py::object(ff),
                                  s.reference_times().empty() ? py::object(py::none()) : py::cast(s.reference_times()));
          },
          [](const py::tuple& t) {
            py::object ref = t[3].is_none() ? py::object(py::cast(Eigen::VectorXd(
                                                  t[1].cast<StateFeedback::RowMatrix>().row(0).transpose())))
                                            : py::object(t[1]);
            return make_feedback(t[0], ref, t[2], t[3]);
          }));
}

}  // namespace flexarm::python
