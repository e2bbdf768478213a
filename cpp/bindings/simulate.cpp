// Torque inputs and simulate(): argument conversion, the GIL, Ctrl-C.
//
// The C++ sources (profiles, JointPD, sampled arrays) run with the GIL
// released; a poll hook takes it back every few thousand steps to let Python
// handle signals. A Python callable runs with the GIL held throughout (it
// needs it for every call anyway); its exceptions propagate unchanged.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <memory>
#include <sstream>
#include <stdexcept>

#include "arm_binding.hpp"
#include "trajectory_dict.hpp"
#include "bindings.hpp"
#include "flexarm/joint_trajectory.hpp"
#include "flexarm/simulate.hpp"
#include "flexarm/state_feedback.hpp"
#include "flexarm/tolerance.hpp"
#include "flexarm/torque_inputs.hpp"

namespace py = pybind11;

namespace flexarm::python {

bool is_number(const py::handle& h) {
  if (py::isinstance<py::bool_>(h)) return false;
  if (py::isinstance<py::float_>(h) || py::isinstance<py::int_>(h) ||
      (py::isinstance<py::array>(h) && py::reinterpret_borrow<py::array>(h).ndim() == 0))
    return true;
  // numpy's scalars (float32, int64, ...) register as numbers.Real; numpy's bool does not.
  // Leaked on purpose: a static py::object would be released after the interpreter is gone.
  static const py::object* const real = new py::object(py::module_::import("numbers").attr("Real"));
  const int is_real = PyObject_IsInstance(h.ptr(), real->ptr());
  if (is_real < 0) PyErr_Clear();
  return is_real == 1;
}

TorqueProfile to_profile(const py::handle& h, const std::string& name) {
  if (is_number(h)) return Constant{h.cast<double>()};
  if (py::isinstance<JointPD>(h))
    throw py::value_error(name + " is a JointPD: expected a time profile (Constant, Step, "
                                 "BangBang, Sine, Table, Shaped) or a number");
  try {
    return h.cast<TorqueProfile>();
  } catch (const py::cast_error&) {
    throw py::value_error(name + " = " + std::string(py::repr(h)) +
                          " is invalid: expected a number or one of Constant, Step, BangBang, Sine, Table, Shaped");
  }
}

namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

bool is_torque_input(const py::handle& h) {
  return py::isinstance<Constant>(h) || py::isinstance<Step>(h) || py::isinstance<BangBang>(h) ||
         py::isinstance<Sine>(h) || py::isinstance<Table>(h) || py::isinstance<Shaped>(h) ||
         py::isinstance<JointPD>(h);
}

// A column of torques sampled at the output times, as a Table.
Table sampled_column(const Array& column, const std::vector<double>& times, const std::string& name) {
  if (column.ndim() != 1 || static_cast<std::size_t>(column.size()) != times.size())
    throw py::value_error(name + " has " + std::to_string(column.size()) + " samples: an array of torques must " +
                          "have one sample per output time (" + std::to_string(times.size()) +
                          " here, see flexarm.output_times(t_end, dt, record_every))");
  Table t;
  t.times = times;
  t.values.assign(column.data(), column.data() + column.size());
  return t;
}

// torques as given (list of per-joint entries or a (K, n) array) → sources.
std::vector<TorqueInput> to_inputs(const py::handle& torques, int n, const std::vector<double>& times) {
  std::vector<TorqueInput> inputs;
  if (py::isinstance<py::array>(torques) && py::reinterpret_borrow<py::array>(torques).ndim() == 2) {
    Array a = Array::ensure(torques);
    if (!a) throw py::value_error("torques must be an array of numbers");
    if (a.shape(1) != n || static_cast<std::size_t>(a.shape(0)) != times.size())
      throw py::value_error("torques has shape (" + std::to_string(a.shape(0)) + ", " + std::to_string(a.shape(1)) +
                            "): a torque array must have shape (K, n_links) = (" + std::to_string(times.size()) +
                            ", " + std::to_string(n) + "), one row per output time");
    for (int j = 0; j < n; ++j) {
      Table t;
      t.times = times;
      t.values.resize(times.size());
      for (std::size_t k = 0; k < times.size(); ++k) t.values[k] = a.at(k, j);
      inputs.emplace_back(std::move(t));
    }
    return inputs;
  }
  if (is_torque_input(torques) || is_number(torques) || !py::isinstance<py::sequence>(torques) ||
      py::isinstance<py::str>(torques))
    throw py::value_error("torques = " + std::string(py::repr(torques)) +
                          " is invalid: expected a list with one entry per joint (" + std::to_string(n) +
                          "), a (K, n_links) array, a StateFeedback, or a callable f(t, q, qd) -> tau");
  const auto seq = py::reinterpret_borrow<py::sequence>(torques);
  if (static_cast<int>(seq.size()) != n)
    throw py::value_error("torques has " + std::to_string(seq.size()) + " entries: expected one per joint (" +
                          std::to_string(n) + ")");
  for (int i = 0; i < n; ++i) {
    const std::string name = "torques[" + std::to_string(i) + "]";
    py::object e = seq[i];
    if (py::isinstance<JointPD>(e)) {
      inputs.emplace_back(e.cast<JointPD>());
    } else if (is_torque_input(e) || is_number(e)) {
      inputs.emplace_back(std::visit([](const auto& p) -> TorqueInput { return p; }, to_profile(e, name)));
    } else if (py::isinstance<StateFeedback>(e)) {
      throw py::value_error(name + " is a StateFeedback: it computes every joint's torque from the whole state; "
                                   "pass it as the whole torques argument, torques=K");
    } else if (PyCallable_Check(e.ptr())) {
      throw py::value_error(name + " is a callable: a Python function must compute all joints, pass it as "
                                   "torques=f with f(t, q, qd) -> tau (n_links values)");
    } else {
      Array column;
      try {
        column = Array::ensure(e);
      } catch (const py::error_already_set&) {
      }
      if (!column)
        throw py::value_error(name + " = " + std::string(py::repr(e)) +
                              " is invalid: expected a number, a profile (Constant, Step, BangBang, Sine, "
                              "Table, Shaped, JointPD) or an array of torques at the output times");
      inputs.emplace_back(sampled_column(column, times, name));
    }
  }
  return inputs;
}

// A callable's own jumps, as its attribute `breakpoints` (times [s]; none without it),
// the way scipy's solve_ivp reads an event's `terminal`.
std::vector<double> callable_breakpoints(const py::handle& f) {
  if (!py::hasattr(f, "breakpoints")) return {};
  const py::object b = f.attr("breakpoints");
  try {
    py::array_t<double, py::array::c_style | py::array::forcecast> a(b);
    if (a.ndim() > 1) throw py::cast_error();
    return std::vector<double>(a.data(), a.data() + a.size());
  } catch (const py::error_already_set&) {
  } catch (const py::cast_error&) {
  }
  throw py::value_error("torques.breakpoints = " + std::string(py::repr(b)) +
                        " is invalid: expected a sequence of times [s] where the callable jumps, e.g. "
                        "f.breakpoints = [0.5, 1.0]");
}

// f(t, q, qd) -> tau for the callable path (GIL held).
JointTorques::Function wrap_callable(py::function f, int n) {
  return [f = std::move(f), n](double t, const VectorRef& q, const VectorRef& qd, Eigen::Ref<Eigen::VectorXd> tau) {
    // A state that is no longer finite is the integration's divergence, not the callable's
    // fault: the same std::domain_error as a diverged run, which the tolerance mode repeats at a
    // finer step (a stiff callable PD at the stability limit used to stop the call, blaming it).
    if (!q.allFinite() || !qd.allFinite())
      throw std::domain_error("the state is not finite at t = " + std::to_string(t) +
                              " s: the integration diverged (a step too large for the closed loop of the "
                              "callable torques, whose gains no stability check can see); use a smaller dt");
    py::array_t<double> qa(q.size(), q.data()), qda(qd.size(), qd.data());
    py::object r = f(t, qa, qda);
    Array a;
    try {
      a = Array(r);  // not Array::ensure: it clears every error, a Ctrl-C during the conversion too
    } catch (py::error_already_set& e) {
      if (!e.matches(PyExc_TypeError) && !e.matches(PyExc_ValueError)) throw;  // KeyboardInterrupt, ...
    }
    if (!a || a.ndim() > 1 || a.size() != n)
      throw py::value_error("torques(t, q, qd) returned " + std::string(py::repr(r)) + " at t = " +
                            std::to_string(t) + ": expected " + std::to_string(n) + " torques (one per joint)");
    for (int i = 0; i < n; ++i) {
      tau[i] = a.data()[i];
      if (!std::isfinite(tau[i]))
        throw py::value_error("torques(t, q, qd) returned a non-finite torque for joint " + std::to_string(i) +
                              " at t = " + std::to_string(t));
    }
  };
}

// Whether `torques` holds an array sampled at the output times: a (K, n) array, or an entry of a
// sequence that is neither a number, a profile, a JointPD, a StateFeedback nor a callable.
bool has_sampled_torques(const py::object& torques) {
  if (py::isinstance<py::array>(torques)) return true;
  if (!py::isinstance<py::sequence>(torques) || py::isinstance<py::str>(torques)) return false;
  for (const py::handle e : py::reinterpret_borrow<py::sequence>(torques)) {
    const py::object o = py::reinterpret_borrow<py::object>(e);
    if (py::isinstance<JointPD>(o) || py::isinstance<StateFeedback>(o) || is_torque_input(o) || is_number(o) ||
        PyCallable_Check(o.ptr()))
      continue;
    return true;
  }
  return false;
}

py::dict run(const BoundArm& arm, const py::object& torques, double t_end, double dt, const py::object& q0,
             const py::object& qd0, const std::string& method, int record_every, double rtol, double atol,
             bool check_stability, double rho_inf, const std::string& jacobian_update, double tolerance,
             double output_dt, double angle_floor, double length_floor, double torque_floor, long monitor_interval,
             long max_steps, bool clip_torques, const std::string& tangent, int threads) {
  const Arm& model = arm.model;
  const int n = model.n_links();
  if (tolerance != 0.0) {  // the output times of the tolerance mode (sampled torque arrays)
    dt = output_spacing(t_end, output_dt);
    record_every = 1;
    // Sampled torques are taken at the output times j·H, H made to divide t_end: an array built on
    // output_times(t_end, output_dt) with a last, shorter interval would be shifted in time, silently.
    if (output_dt > 0.0 && std::abs(dt - output_dt) > 1e-12 * output_dt && has_sampled_torques(torques)) {
      std::ostringstream msg;
      msg.precision(12);
      msg << "output_dt = " << output_dt;
      msg.precision(17);
      msg << " is invalid with sampled torques: the tolerance mode's output times are "
          << "j*H with H = t_end/" << step_count(t_end, dt) << " = " << dt
          << " s (output_dt made to divide t_end), and the arrays are read at those times. Pass output_dt = " << dt
          << " and sample the torques at flexarm.output_times(t_end, " << dt << ")";
      throw py::value_error(msg.str());
    }
  }
  SimulationOptions o =
      simulation_options(t_end, dt, method, record_every, rtol, atol, check_stability, rho_inf, tolerance, output_dt);
  o.angle_floor = angle_floor;
  o.length_floor = length_floor;
  o.torque_floor = torque_floor;
  o.monitor_interval = monitor_interval;
  o.max_steps = max_steps;
  o.threads = threads;
  o.clip_torques = clip_torques;
  if (jacobian_update == "every_step") o.jacobian_update = JacobianUpdate::every_step;
  else if (jacobian_update == "when_slow") o.jacobian_update = JacobianUpdate::when_slow;
  else if (jacobian_update == "every_iteration") o.jacobian_update = JacobianUpdate::every_iteration;
  else throw py::value_error("jacobian_update = '" + jacobian_update +
                             "' is invalid: expected 'when_slow', 'every_step' or 'every_iteration'");
  o.tangent = newton_tangent_from_name(tangent);
  if (!q0.is_none()) o.q0 = as_vector(q0, "q0", model.dof());
  if (!qd0.is_none()) o.qd0 = as_vector(qd0, "qd0", model.dof());
  // Ctrl-C: take the GIL (held already on the callable path) and ask Python.
  o.poll = [] {
    py::gil_scoped_acquire gil;
    if (PyErr_CheckSignals() != 0) throw py::error_already_set();
  };
  o.poll_interval = 2048;

  const bool feedback = py::isinstance<StateFeedback>(torques);
  const bool callable = !feedback && !is_torque_input(torques) && !py::isinstance<py::sequence>(torques) &&
                        !py::isinstance<py::array>(torques) && PyCallable_Check(torques.ptr());
  std::unique_ptr<JointTorques> sources;
  std::vector<std::string> described;
  if (callable) {
    sources = std::make_unique<JointTorques>(n, wrap_callable(torques.cast<py::function>(), n),
                                             callable_breakpoints(torques));
    described.push_back("callable " + std::string(py::repr(torques)));
  } else if (feedback) {
    output_times(t_end, dt, record_every);  // checks t_end, dt, record_every
    sources = std::make_unique<JointTorques>(std::make_shared<const StateFeedback>(torques.cast<StateFeedback>()));
    described = sources->describe();
  } else {
    const std::vector<double> times = output_times(t_end, dt, record_every);  // checks t_end, dt, record_every
    sources = std::make_unique<JointTorques>(to_inputs(torques, n, times));
    sources->bind(model);
    described = sources->describe();
  }

  Trajectory tr;
  if (callable) {
    tr = simulate(model, *sources, o);
  } else {
    py::gil_scoped_release release;
    tr = simulate(model, *sources, o);
  }
  return trajectory_dict(std::move(tr), t_end, py::cast(described));
}

// Common methods of the profile classes: validation at construction,
// vectorised evaluation, breakpoints, repr, equality, pickling.
template <class T, class State, class FromState>
py::class_<T> profile_class(py::module_& m, const char* name, const char* doc, State state, FromState from_state) {
  py::class_<T> c(m, name, doc);
  c.def_property_readonly(
       "breakpoints", [](const T& p) { return breakpoints(TorqueInput(p)); },
       "Times [s] where the value or its slope jumps (the adaptive integrator stops on them).")
      .def("__repr__", [](const T& p) { return describe(TorqueInput(p)); })
      .def(py::pickle(state, from_state));
  return c;
}

template <class T>
void add_call(py::class_<T>& c) {
  c.def(
      "__call__",
      [](const T& p, const py::object& t) -> py::object {
        if (is_number(t)) return py::float_(profile_value(p, t.cast<double>()));
        Array ta = Array::ensure(t);
        if (!ta) throw py::value_error("t must be a number or an array of times");
        py::array_t<double> out(std::vector<py::ssize_t>(ta.shape(), ta.shape() + ta.ndim()));
        auto* o = out.mutable_data();
        for (py::ssize_t k = 0; k < ta.size(); ++k) o[k] = profile_value(p, ta.data()[k]);
        return std::move(out);
      },
      py::arg("t"), "Torque [N m] at time(s) t [s]: a float, or an array shaped like t.");
  c.def(
      "rate",
      [](const T& p, const py::object& t) -> py::object {
        if (is_number(t)) return py::float_(profile_rate(p, t.cast<double>()));
        Array ta = Array::ensure(t);
        if (!ta) throw py::value_error("t must be a number or an array of times");
        py::array_t<double> out(std::vector<py::ssize_t>(ta.shape(), ta.shape() + ta.ndim()));
        auto* o = out.mutable_data();
        for (py::ssize_t k = 0; k < ta.size(); ++k) o[k] = profile_rate(p, ta.data()[k]);
        return std::move(out);
      },
      py::arg("t"),
      "Time derivative at t (right derivative; jumps of Step/BangBang are not differentiated): the "
      "reference rate a JointPD uses when this profile is its target.");
}

template <class T>
T checked(T p, const char* name) {
  validate(TorqueInput(p), name);
  return p;
}

}  // namespace

// Long by design: one pybind11 chain per bound class, an entry per bound name
// (declarative; split, a class's bindings would be spread over functions).
void bind_simulate(py::module_& m) {
  auto constant = profile_class<Constant>(
      m, "Constant", "Constant(value): τ = value [N m] at all times.",
      [](const Constant& p) { return py::make_tuple(p.value); },
      [](const py::tuple& s) { return Constant{s[0].cast<double>()}; });
  constant.def(py::init([](double v) { return checked(Constant{v}, "Constant"); }), py::arg("value"))
      .def_readonly("value", &Constant::value);
  add_call(constant);

  auto step = profile_class<Step>(
      m, "Step", "Step(amplitude, time=0.0): τ = 0 for t < time, amplitude [N m] from time [s] on.",
      [](const Step& p) { return py::make_tuple(p.amplitude, p.time); },
      [](const py::tuple& s) { return Step{s[0].cast<double>(), s[1].cast<double>()}; });
  step.def(py::init([](double a, double t) { return checked(Step{a, t}, "Step"); }), py::arg("amplitude"),
           py::arg("time") = 0.0)
      .def_readonly("amplitude", &Step::amplitude)
      .def_readonly("time", &Step::time);
  add_call(step);

  auto bang = profile_class<BangBang>(
      m, "BangBang",
      R"(BangBang(amplitude, switch_time, end_time, start_time=0.0): τ = +amplitude on
[start_time, switch_time), −amplitude on [switch_time, end_time), 0 elsewhere [N m, s].
switch_time − start_time = end_time − switch_time gives a rest-to-rest pulse with zero net impulse.)",
      [](const BangBang& p) { return py::make_tuple(p.amplitude, p.switch_time, p.end_time, p.start_time); },
      [](const py::tuple& s) {
        return BangBang{s[0].cast<double>(), s[1].cast<double>(), s[2].cast<double>(), s[3].cast<double>()};
      });
  bang.def(py::init([](double a, double sw, double end, double start) {
             return checked(BangBang{a, sw, end, start}, "BangBang");
           }),
           py::arg("amplitude"), py::arg("switch_time"), py::arg("end_time"), py::arg("start_time") = 0.0)
      .def_readonly("amplitude", &BangBang::amplitude)
      .def_readonly("switch_time", &BangBang::switch_time)
      .def_readonly("end_time", &BangBang::end_time)
      .def_readonly("start_time", &BangBang::start_time);
  add_call(bang);

  auto sine = profile_class<Sine>(
      m, "Sine",
      "Sine(amplitude, frequency_hz, phase=0.0, offset=0.0): τ = offset + amplitude sin(2π frequency_hz t + phase).",
      [](const Sine& p) { return py::make_tuple(p.amplitude, p.frequency_hz, p.phase, p.offset); },
      [](const py::tuple& s) {
        return Sine{s[0].cast<double>(), s[1].cast<double>(), s[2].cast<double>(), s[3].cast<double>()};
      });
  sine.def(py::init([](double a, double f, double ph, double off) { return checked(Sine{a, f, ph, off}, "Sine"); }),
           py::arg("amplitude"), py::arg("frequency_hz"), py::arg("phase") = 0.0, py::arg("offset") = 0.0)
      .def_readonly("amplitude", &Sine::amplitude)
      .def_readonly("frequency_hz", &Sine::frequency_hz)
      .def_readonly("phase", &Sine::phase)
      .def_readonly("offset", &Sine::offset);
  add_call(sine);

  auto table = profile_class<Table>(
      m, "Table",
      R"(Table(times, values, hold=False): piecewise linear through the points (times strictly increasing
[s], values [N m]); held at the first value before times[0] and at the last after times[-1].
hold=True: a zero-order hold (piecewise constant) instead: values[k] on [times[k], times[k+1]), the
last value from times[-1] on (for sampled controllers and optimiser grids; every time is a breakpoint,
so the integrators stop on each switch).)",
      [](const Table& p) { return py::make_tuple(p.times, p.values, p.hold); },
      [](const py::tuple& s) {
        return Table{s[0].cast<std::vector<double>>(), s[1].cast<std::vector<double>>(),
                     s.size() > 2 ? s[2].cast<bool>() : false};
      });
  table.def(py::init([](const Array& times, const Array& values, const py::object& hold) {
              if (times.ndim() != 1) throw py::value_error("Table.times must be a 1-D array of times");
              if (values.ndim() != 1) throw py::value_error("Table.values must be a 1-D array of torques");
              if (!py::isinstance<py::bool_>(hold))
                throw py::value_error("Table.hold = " + std::string(py::repr(hold)) +
                                      " is invalid: expected True (zero-order hold) or False (linear)");
              Table t{{times.data(), times.data() + times.size()}, {values.data(), values.data() + values.size()},
                      hold.cast<bool>()};
              return checked(std::move(t), "Table");
            }),
            py::arg("times"), py::arg("values"), py::arg("hold") = false)
      .def_property_readonly("times", [](const Table& t) { return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(t.times.data(), t.times.size())); })
      .def_property_readonly("values", [](const Table& t) { return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(t.values.data(), t.values.size())); })
      .def_readonly("hold", &Table::hold, "True: zero-order hold (piecewise constant); False: linear");
  add_call(table);

  auto shaped = profile_class<Shaped>(
      m, "Shaped",
      R"(A profile convolved with an input shaper (build it with InputShaper.shape(profile)):
value(t) = Σ_i amplitudes[i] · base(t − times[i]). Usable as a torque or as a JointPD target.)",
      [](const Shaped& p) { return py::make_tuple(py::cast(p.base->profile), p.times, p.amplitudes); },
      [](const py::tuple& s) {
        Shaped p{std::make_shared<const ShapedBase>(ShapedBase{s[0].cast<TorqueProfile>()}),
                 s[1].cast<std::vector<double>>(), s[2].cast<std::vector<double>>()};
        return checked(std::move(p), "Shaped");
      });
  shaped.def_property_readonly("base", [](const Shaped& p) { return py::cast(p.base->profile); },
                               "The unshaped profile.")
      .def_property_readonly("times", [](const Shaped& p) {
        return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(p.times.data(), p.times.size()));
      }, "Impulse times [s].")
      .def_property_readonly("amplitudes", [](const Shaped& p) {
        return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(p.amplitudes.data(), p.amplitudes.size()));
      }, "Impulse amplitudes (sum 1).");
  add_call(shaped);

  auto pd = profile_class<JointPD>(
      m, "JointPD",
      R"(JointPD(kp, kd, target=0.0, feedforward=None, joint=None): a joint PD controller,
τ = kp (θ_ref(t) − θ_j) + kd (θ̇_ref(t) − θ̇_j) + feedforward(t) [N m], with kp [N m/rad] >= 0,
kd [N m s/rad] >= 0. target: a constant angle [rad] (θ̇_ref = 0: τ = kp (target − θ_j) − kd θ̇_j),
a time profile θ_ref(t) (Step, Table, Shaped, Sine ...; θ̇_ref is its rate(), 0 across jumps), or a
JointTrajectory of all joints (θ_ref, θ̇_ref of column j, held at rest before its start and after its
end). feedforward: a time profile or a number. θ_j is the joint the controller drives (its position
in the torques list) unless `joint` is given.
High gains stiffen the system: keep kd·dt/J and dt·sqrt(kp/J) small for fixed steps.)",
      [](const JointPD& p) {
        py::object ff = p.feedforward ? py::cast(*p.feedforward) : py::none();
        py::object target = p.trajectory ? py::cast(*p.trajectory)
                            : p.reference ? py::cast(*p.reference)
                                          : py::cast(p.target);
        return py::make_tuple(p.kp, p.kd, target, ff, p.joint);
      },
      [](const py::tuple& s) {
        JointPD p{s[0].cast<double>(), s[1].cast<double>(), 0.0, std::nullopt, s[4].cast<int>()};
        if (!s[3].is_none()) p.feedforward = s[3].cast<TorqueProfile>();
        if (py::isinstance<JointTrajectory>(s[2]))
          p.trajectory = std::make_shared<const JointTrajectory>(s[2].cast<JointTrajectory>());
        else if (is_number(s[2]))
          p.target = s[2].cast<double>();
        else
          p.reference = s[2].cast<TorqueProfile>();
        return p;
      });
  pd.def(py::init([](double kp, double kd, const py::object& target, const py::object& ff, const py::object& joint) {
           JointPD p{kp, kd, 0.0, std::nullopt, -1};
           if (py::isinstance<JointTrajectory>(target))
             p.trajectory = std::make_shared<const JointTrajectory>(target.cast<JointTrajectory>());
           else if (is_number(target))
             p.target = target.cast<double>();
           else if (py::isinstance<JointPD>(target) || !(py::isinstance<Constant>(target) ||
                    py::isinstance<Step>(target) || py::isinstance<BangBang>(target) || py::isinstance<Sine>(target) ||
                    py::isinstance<Table>(target) || py::isinstance<Shaped>(target)))
             throw py::value_error("JointPD.target = " + std::string(py::repr(target)) +
                                   " is invalid: expected an angle [rad], a time profile (Constant, Step, BangBang, "
                                   "Sine, Table, Shaped) or a JointTrajectory");
           else
             p.reference = to_profile(target, "JointPD.target");
           if (!ff.is_none()) p.feedforward = to_profile(ff, "JointPD.feedforward");
           if (!joint.is_none()) {
             p.joint = joint.cast<int>();
             if (p.joint < 0) throw py::value_error("JointPD.joint = " + std::to_string(p.joint) +
                                                    " is invalid: expected a joint index >= 0 or None");
           }
           return checked(std::move(p), "JointPD");
         }),
         py::arg("kp"), py::arg("kd"), py::arg("target") = py::float_(0.0), py::arg("feedforward") = py::none(),
         py::arg("joint") = py::none())
      .def_readonly("kp", &JointPD::kp)
      .def_readonly("kd", &JointPD::kd)
      .def_property_readonly("target", [](const JointPD& p) -> py::object {
        if (p.trajectory) return py::cast(*p.trajectory);
        if (p.reference) return py::cast(*p.reference);
        return py::cast(p.target);
      }, "The reference: an angle [rad], a profile or a JointTrajectory.")
      .def_property_readonly("feedforward", [](const JointPD& p) -> py::object {
        return p.feedforward ? py::cast(*p.feedforward) : py::none();
      })
      .def_property_readonly("joint", [](const JointPD& p) -> py::object {
        return p.joint >= 0 ? py::cast(p.joint) : py::none();
      });
  pd.def(
      "__call__",
      [](const JointPD& p, double t, const Array& q, const Array& qd) {
        const int j = p.joint >= 0 ? p.joint : 0;
        if (q.ndim() != 1 || qd.ndim() != 1 || q.size() <= j || qd.size() <= j)
          throw py::value_error("q and qd must be 1-D arrays with more than " + std::to_string(j) + " entries");
        JointPD resolved = p;
        resolved.joint = j;
        if (resolved.trajectory && resolved.trajectory->joints() <= j)
          throw py::value_error("the target JointTrajectory has no column for joint " + std::to_string(j));
        return torque_value(TorqueInput(resolved), t, Eigen::Map<const Eigen::VectorXd>(q.data(), q.size()),
                            Eigen::Map<const Eigen::VectorXd>(qd.data(), qd.size()));
      },
      py::arg("t"), py::arg("q"), py::arg("qd"),
      "Torque [N m] at time t for the state (q, qd) (joint = 0 unless set explicitly).");

  m.def("output_times", [](double t_end, double dt, int record_every) {
          std::vector<double> t = output_times(t_end, dt, record_every);
          return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(t.data(), t.size()));
        },
        py::arg("t_end"), py::arg("dt"), py::arg("record_every") = 1,
        R"(The times [s] at which simulate() records the state: every record_every-th step of the
grid k·dt (k = 0 … round(t_end/dt)) and t_end itself. Torque arrays are sampled at these times.)");

  m.def("output_spacing", &output_spacing, py::arg("t_end"), py::arg("output_dt") = 0.0,
        "Output spacing [s] of the tolerance mode: output_dt (0: 1 ms, or t_end/100 below 0.1 s) made "
        "slightly smaller when needed so that t_end is a whole number of spacings.");
  m.attr("minimum_tolerance") = minimum_tolerance;
  m.attr("default_tolerance") = default_tolerance;

  m.def("climb_to_tolerance",
        [](const py::function& run, long k0, int order, double tolerance, const Eigen::VectorXd& floors,
           const std::vector<std::string>& names, double output_dt, long intervals, long max_steps,
           const std::string& what, int min_runs) {
          ClimbProblem pb;
          pb.run = [&run](long k) {
            const py::tuple got = run(k);
            ClimbRun r;
            r.k = k;
            r.t = got[0].cast<Eigen::VectorXd>();
            r.y = got[1].cast<RowMatrix>();
            return r;
          };
          pb.order = order;
          pb.k0 = k0;
          pb.tolerance = tolerance;
          pb.floors = floors;
          pb.names = names;
          pb.output_dt = output_dt;
          pb.intervals = intervals;
          pb.max_steps = max_steps;
          pb.what = what;
          pb.min_runs = min_runs;
          const ClimbOutcome out = climb_to_tolerance(pb);
          return py::make_tuple(out.k, out.estimate.relative, out.estimate.time, out.estimate.scale, out.ks);
        },
        py::arg("run"), py::arg("k0"), py::arg("order"), py::arg("tolerance"), py::arg("floors"), py::arg("names"),
        py::arg("output_dt"), py::arg("intervals"), py::arg("max_steps") = 20000000, py::arg("what") = "rk4",
        py::arg("min_runs") = 3,
        R"(The tolerance mode's climb (docs/theory.md §11.1) for a fixed-step loop driven from Python:
run(k) -> (t (K,), signals (K, S)) of a run at output_dt/k; returns (k of the run whose error is
estimated, relative estimate (S,), time of each signal's largest difference (S,), scale (S,), every
k run). ValueError naming the signal, its estimate and the step when a run would exceed max_steps.)");

  m.def("stable_step", [](const BoundArm& arm, const std::string& method, const py::object& torques) {
          const Method mm = method_from_name(method);
          const int n = arm.model.n_links();
          if (torques.is_none()) return stable_step(arm.model, JointTorques(std::vector<TorqueInput>(n, Constant{})), mm);
          if (py::isinstance<StateFeedback>(torques)) {
            JointTorques sources(std::make_shared<const StateFeedback>(torques.cast<StateFeedback>()));
            sources.validate(n, "torques", arm.model.dof());
            return stable_step(arm.model, sources, mm);
          }
          // Only the JointPD gains matter; profiles, arrays and callables add no stiffness it can see.
          std::vector<TorqueInput> inputs(n, Constant{});
          if (py::isinstance<py::sequence>(torques) && !py::isinstance<py::str>(torques) &&
              !py::isinstance<py::array>(torques)) {
            const auto seq = py::reinterpret_borrow<py::sequence>(torques);
            if (static_cast<int>(seq.size()) != n)
              throw py::value_error("torques has " + std::to_string(seq.size()) + " entries: expected one per joint (" +
                                    std::to_string(n) + ")");
            for (int i = 0; i < n; ++i)
              if (py::isinstance<JointPD>(seq[i])) inputs[i] = seq[i].cast<JointPD>();
          }
          JointTorques sources(std::move(inputs));
          sources.bind(arm.model).validate(n);
          return stable_step(arm.model, sources, mm);
        },
        py::arg("arm"), py::arg("method") = "rk4", py::arg("torques") = py::none(),
        R"(Largest fixed step [s] that simulate() accepts for `method` (check_stability); inf for dopri5
and generalized_alpha. `torques`: None, one entry per joint, or a StateFeedback. Every linear feedback
(JointPD gains kp, kd; a StateFeedback's K) is seen through the eigenvalues λ of the closed loop
A + B ∂τ/∂x, linearised exactly about a StateFeedback's reference (at t = 0) or q = 0, q̇ = 0
(D and the gravity stiffness included). rk4: 0.983 (= 2.78/2√2) times the largest h with every
h λ inside RK4's stability region; rk8: 5.86/5.96 times the same for RK8's region; inf for
exponential_rosenbrock; semi_implicit_euler: 2/|λ|_max. Without damping, gravity or feedback
this is 2.78/ω_max, 5.86/ω_max and 2/ω_max of the straight arm. A linearisation at the start: a
limit that changes along the motion, and a Python callable's gains, are not seen.)");

  m.def("generalized_alpha_parameters", [](double rho_inf) {
          const GeneralizedAlphaParameters p(rho_inf);
          py::dict d;
          d["alpha_m"] = p.alpha_m;
          d["alpha_f"] = p.alpha_f;
          d["gamma"] = p.gamma;
          d["beta"] = p.beta;
          return d;
        },
        py::arg("rho_inf") = default_rho_inf,
        "The Chung–Hulbert parameters alpha_m, alpha_f, gamma, beta of generalized_alpha for a spectral "
        "radius rho_inf in [0, 1] (ValueError otherwise).");

  const SimulationOptions defaults;
  m.def("simulate", &run, py::arg("arm"), py::arg("torques"), py::arg("t_end"), py::arg("dt"),
        py::arg("q0") = py::none(), py::arg("qd0") = py::none(), py::arg("method") = method_name(defaults.method),
        py::arg("record_every") = defaults.record_every, py::arg("rtol") = defaults.rtol,
        py::arg("atol") = defaults.atol, py::arg("check_stability") = defaults.check_stability,
        py::arg("rho_inf") = defaults.rho_inf, py::arg("jacobian_update") = "when_slow",
        py::arg("tolerance") = defaults.tolerance, py::arg("output_dt") = defaults.output_dt,
        py::arg("angle_floor") = defaults.angle_floor, py::arg("length_floor") = defaults.length_floor,
        py::arg("torque_floor") = defaults.torque_floor, py::arg("monitor_interval") = defaults.monitor_interval,
        py::arg("max_steps") = defaults.max_steps, py::arg("clip_torques") = defaults.clip_torques,
        py::arg("tangent") = newton_tangent_name(defaults.tangent), py::arg("threads") = defaults.threads,
        "Low-level simulate: returns a dict of arrays and run information (use flexarm.simulate).");
}

}  // namespace flexarm::python
