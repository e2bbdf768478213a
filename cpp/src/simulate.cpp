#include "flexarm/simulate.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "flexarm/dynamics.hpp"
#include "flexarm/exponential_rosenbrock.hpp"
#include "flexarm/stability_monitor.hpp"
#include "flexarm/tolerance.hpp"
#include "flexarm/validation.hpp"
#include "joint_pass.hpp"
#include "recursive_state.hpp"

namespace flexarm {

namespace {

// M q̈ = B τ(t, q, q̇) − h − K q − D q̇ − G (docs/theory.md §4), inputs checked once.
class ArmSystem final : public SecondOrderSystem {
 public:
  ArmSystem(const Arm& arm, Workspace& ws, const JointTorques& torques)
      : arm_(arm), ws_(ws), torques_(torques), tau_(arm.n_links()) {}
  int dof() const override { return arm_.dof(); }
  void acceleration(double t, const VectorRef& q, const VectorRef& qd, Eigen::Ref<Eigen::VectorXd> qdd) override {
    ++evaluations;
    torques_.evaluate(t, q, qd, tau_);
    try {
      unchecked::forward_dynamics(arm_, ws_, q, qd, tau_, qdd);
    } catch (const SlopeError& e) {
      // Outside the exact geometry (|w'| >= 1): stop with the time.
      throw std::domain_error("at t = " + detail::format_value(t) + " s: " + e.what());
    } catch (const std::domain_error& e) {
      // The state has diverged so far that M(q) cannot be factorised (its
      // entries overflow): report NaN, so that the fixed-step loop stops
      // with the time and dopri5 rejects the step; keep the reason.
      if (failure.empty()) failure = e.what();
      qdd.setConstant(std::numeric_limits<double>::quiet_NaN());
    }
  }
  long evaluations = 0;
  std::string failure;  // first forward-dynamics failure, if any

 private:
  const Arm& arm_;
  Workspace& ws_;
  const JointTorques& torques_;
  Eigen::VectorXd tau_;
};

// Fills row k of the trajectory from the state x = (q, q̇) at time t.
class Recorder {
 public:
  Recorder(const Arm& arm, Workspace& ws, const JointTorques& torques, Trajectory& traj)
      : arm_(arm), ws_(ws), torques_(torques), traj_(traj), tau_(arm.n_links()) {}
  void operator()(Eigen::Index k, double t, const Eigen::VectorXd& x) {
    const int N = arm_.dof(), n = arm_.n_links();
    const auto q = x.head(N), qd = x.tail(N);
    traj_.t[k] = t;
    traj_.q.row(k) = q.transpose();
    traj_.qd.row(k) = qd.transpose();
    torques_.evaluate(t, q, qd, tau_);
    traj_.tau.row(k) = tau_.transpose();
    const Energy e = unchecked::energy(arm_, ws_, q, qd);
    traj_.energy(k, 0) = e.kinetic;
    traj_.energy(k, 1) = e.potential;
    // energy() runs the position pass, which leaves the end effector in ws.pass().tip.
    traj_.end_effector.row(k) = Eigen::Vector2d(ws_.pass().tip.r.x, ws_.pass().tip.r.y).transpose();
    for (int i = 0; i < n; ++i)
      traj_.tip_deflections(k, i) = arm_.modes(i).tip_value().dot(q.segment(arm_.mode_index(i), arm_.mode_count(i)));
  }

 private:
  const Arm& arm_;
  Workspace& ws_;
  const JointTorques& torques_;
  Trajectory& traj_;
  Eigen::VectorXd tau_;
};

[[noreturn]] void diverged(double t, const SimulationOptions& o, double omega_max, const std::string& reason) {
  std::ostringstream s;
  s.precision(6);
  s << "the state became non-finite (NaN or inf) at t = " << t << " s with method " << method_name(o.method)
    << " and dt = " << o.dt << " s: the integration diverged. Try a smaller dt";
  const double limit = stable_step_limit(Method::rk4, omega_max);
  if (std::isfinite(limit)) s << " (the highest mode alone needs dt <= " << limit << " s with rk4)";
  s << ", method='dopri5', or check that the torques (e.g. JointPD gains) are not too stiff for the step";
  if (!reason.empty()) s << " (forward dynamics: " << reason << ")";
  throw std::domain_error(s.str());
}

// Time tolerance for matching breakpoints to grid times: far below any step,
// far above the rounding of k·dt.
double time_tolerance(double t_end, double dt) { return std::min(1e-12 * std::max(1.0, t_end), 1e-6 * dt); }

// The fixed grid t_k = k dt (the last step ending on t_end) with every step
// split at the breakpoints strictly inside it: step(s, t1, left) advances the
// state from s to t1, left: t1 is a breakpoint (use the inputs' left limit
// there); after(tb) checks the state at the grid time tb, which is then
// recorded every record_every-th step and at t_end.
template <class Step, class After>
long march_fixed_grid(const SimulationOptions& o, const std::vector<double>& breaks, Recorder& record,
                      const Eigen::VectorXd& x, Step&& step, After&& after) {
  const long n_steps = step_count(o.t_end, o.dt);
  const double eps = time_tolerance(o.t_end, o.dt);
  auto grid = [&](long k) { return k == n_steps ? o.t_end : static_cast<double>(k) * o.dt; };
  std::size_t p = 0;
  Eigen::Index row = 1;
  for (long k = 0; k < n_steps; ++k) {
    const double ta = grid(k), tb = grid(k + 1);
    // A breakpoint within eps of a grid time is on it: k·dt can miss it by
    // rounding (0.4 = 1200 · (1 ms/3) + 5.6e-17), and the stages must then
    // see the inputs' right limit at the step's start and their left limit at
    // its end, or a jump enters the step with an O(h) error.
    double s = ta;
    for (; p < breaks.size() && breaks[p] <= s + eps; ++p) s = std::max(s, breaks[p]);
    while (p < breaks.size() && breaks[p] < tb - eps) {
      step(s, breaks[p], true);
      s = breaks[p++];
    }
    const bool end_on_break = p < breaks.size() && std::abs(breaks[p] - tb) <= eps;
    step(s, end_on_break ? std::min(tb, breaks[p]) : tb, end_on_break);
    after(tb);
    if ((k + 1) % o.record_every == 0 || k + 1 == n_steps) record(row++, tb, x);
    if (o.poll && (k + 1) % o.poll_interval == 0) o.poll();
  }
  return n_steps;
}

template <class Stepper>
void run_fixed(Stepper& stepper, ArmSystem& system, Recorder& record, const SimulationOptions& o,
               const std::vector<double>& breaks, Eigen::VectorXd& x, double omega_max, Trajectory& traj,
               StabilityMonitor* monitor) {
  long k = 0;
  const double h = std::min(o.dt, o.t_end);
  // At the start, every monitor_interval steps (a run shorter than that: every quarter of
  // it) and at the end: a short run that blows up without reaching inf is caught too.
  const long steps = step_count(o.t_end, o.dt);
  const long interval = steps < o.monitor_interval ? std::max(1L, steps / 4) : o.monitor_interval;
  double last_check = 0.0;
  if (monitor) monitor->check(0.0, x, h);
  traj.steps = march_fixed_grid(
      o, breaks, record, x, [&](double s, double t1, bool left) { stepper.step(system, s, t1 - s, x, left); },
      [&](double tb) {
        if (!x.allFinite()) diverged(tb, o, omega_max, system.failure);
        if (monitor && ++k % interval == 0) {
          monitor->check(tb, x, h);
          last_check = tb;
        }
      });
  if (monitor && last_check < o.t_end && k > 0) monitor->check(o.t_end, x, h);
}

void run_adaptive(ArmSystem& system, Recorder& record, const SimulationOptions& o,
                  const std::vector<double>& breaks, const std::vector<double>& times, Eigen::VectorXd& x,
                  double omega_max, Trajectory& traj) {
  AdaptiveSettings settings;
  settings.rtol = o.rtol;
  settings.atol = o.atol;
  settings.poll = o.poll;
  settings.poll_interval = o.poll_interval;
  DormandPrince54 dp(system.dof(), settings);
  const double eps = time_tolerance(o.t_end, o.dt);
  double t = 0.0;
  std::size_t p = 0;
  for (std::size_t j = 1; j < times.size(); ++j) {
    const double target = times[j];
    for (; p < breaks.size() && breaks[p] < target - eps; ++p)
      if (breaks[p] > t + eps) dp.advance(system, t, breaks[p], x, true);
    const bool end_on_break = p < breaks.size() && std::abs(breaks[p] - target) <= eps;
    if (end_on_break) ++p;
    dp.advance(system, t, target, x, end_on_break);
    if (!x.allFinite()) diverged(target, o, omega_max, system.failure);
    record(static_cast<Eigen::Index>(j), target, x);
  }
  traj.steps = dp.accepted_steps();
  traj.rejected_steps = dp.rejected_steps();
}

// The fixed-step loop of run_fixed for the implicit method, which carries its
// own state (q, q̇, q̈, a) and restarts at every breakpoint with the right limit.
void run_generalized_alpha(ArmResidual& system, Recorder& record, const SimulationOptions& o,
                           const std::vector<double>& breaks, Eigen::VectorXd& x, double omega_max,
                           Trajectory& traj) {
  const int N = system.dof();
  GeneralizedAlphaSettings settings;
  settings.rho_inf = o.rho_inf;
  settings.tolerance = o.newton_tolerance;
  settings.increment_tolerance = o.newton_increment_tolerance;
  settings.jacobian_update = o.jacobian_update;
  GeneralizedAlpha ga(N, settings);
  ga.initialize(system, 0.0, x.head(N), x.tail(N));
  // After a breakpoint the method restarts with the inputs' right limit.
  traj.steps = march_fixed_grid(
      o, breaks, record, x,
      [&](double s, double t1, bool left) {
        ga.step(system, s, t1 - s, left);
        if (left) ga.initialize(system, t1, ga.q(), ga.qd());
      },
      [&](double tb) {
        x.head(N) = ga.q();
        x.tail(N) = ga.qd();
        if (!x.allFinite()) diverged(tb, o, omega_max, "");
      });
  traj.rho_inf = o.rho_inf;
  traj.newton_iterations = ga.iterations();
  traj.factorizations = ga.factorizations();
}

}  // namespace

ArmResidual::ArmResidual(const Arm& arm, Workspace& ws, const JointTorques& torques, NewtonTangent tangent)
    : arm_(arm), ws_(ws), torques_(torques), tangent_(tangent), tau_(arm.n_links()), force_(arm.dof()),
      dtau_dq_(arm.n_links(), arm.dof()), dtau_dqd_(arm.n_links(), arm.dof()) {}

ArmResidual::~ArmResidual() = default;

double ArmResidual::residual(double t, const VectorRef& q, const VectorRef& qd, const VectorRef& qdd,
                             Eigen::Ref<Eigen::VectorXd> r, bool left_limit) {
  ++evaluations;
  const int n = arm_.n_links();
  torques_.evaluate(left_limit ? std::nextafter(t, -std::numeric_limits<double>::infinity()) : t, q, qd, tau_);
  unchecked::inertial_forces(arm_, ws_, q, qd, qdd, true, force_);  // M q̈ + h + G
  const auto& k = arm_.stiffness_diagonal();
  const auto& d = arm_.damping_diagonal();
  double size = std::max(force_.lpNorm<Eigen::Infinity>(), tau_.lpNorm<Eigen::Infinity>());
  const bool exact = arm_.exact_geometry();
  if (exact) unchecked::add_curvature_forces(arm_, q, ws_.curvature_force);
  for (Eigen::Index i = 0; i < r.size(); ++i) {
    const double kq = k[i] * q[i] + (exact ? ws_.curvature_force[i] : 0.0), dv = d[i] * qd[i];
    size = std::max(size, std::max(std::abs(kq), std::abs(dv)));
    r[i] = force_[i] + kq + dv;
  }
  if (arm_.n_elastic() == 0) {
    r.head(n) -= tau_;
    return size;
  }
  // Elastic joints (docs/theory.md §21): springs, dampers, the torque on q_m.
  force_.setZero();
  detail::add_joint_forces(arm_, arm_.parameters(), q.data(), qd.data(), force_.data());
  r += force_;
  for (int i = 0; i < n; ++i) r[arm_.input_index(i)] -= tau_[i];
  return std::max(size, force_.lpNorm<Eigen::Infinity>());
}

void ArmResidual::mass_matrix(double /*t*/, const VectorRef& q, Eigen::Ref<Eigen::MatrixXd> M) {
  unchecked::mass_matrix(arm_, ws_, q, M);
}

void ArmResidual::iteration_matrix(double t, const VectorRef& q, const VectorRef& qd, const VectorRef& qdd,
                                   double beta_p, double gamma_p, Eigen::Ref<Eigen::MatrixXd> S) {
  const int n = arm_.n_links();
  if (tangent_ == NewtonTangent::exact) {
    // ∂f/∂q + γ' ∂f/∂q̇ + β' M of f = M q̈ + h + K q + D q̇ + G (+ the joints), by dual numbers.
    if (!dws_) dws_ = std::make_unique<DerivativeWorkspace>(arm_);
    unchecked::inverse_dynamics_tangent(arm_, *dws_, q, qd, qdd, gamma_p, beta_p, S);
  } else {
    unchecked::mass_matrix(arm_, ws_, q, S);
    S *= beta_p;
    if (arm_.n_elastic() == 0)
      S.diagonal() += gamma_p * arm_.damping_diagonal();
    else
      S += gamma_p * arm_.damping_matrix();  // joint dampers couple q_m and θ
    unchecked::add_tangent_stiffness(arm_, q, S);  // K, or the exact-curvature tangent (docs/theory.md §19)
  }
  // −B ∂τ/∂q and −B ∂τ/∂q̇ (a Python callable reports none: zero).
  torques_.gradient(t, q, qd, dtau_dq_, dtau_dqd_);
  for (int i = 0; i < n; ++i) S.row(arm_.input_index(i)) -= dtau_dq_.row(i) + gamma_p * dtau_dqd_.row(i);
}

NewtonTangent newton_tangent_from_name(const std::string& name) {
  if (name == "exact") return NewtonTangent::exact;
  if (name == "modified") return NewtonTangent::modified;
  invalid("tangent", "'" + name + "'",
          "'exact' (the Newton matrix of every term, the default) or 'modified' (without the inertial forces' "
          "tangent)");
}

std::string newton_tangent_name(NewtonTangent tangent) {
  return tangent == NewtonTangent::exact ? "exact" : "modified";
}

long step_count(double t_end, double dt) {
  const double ratio = t_end / dt;
  // Beyond 1e15 steps no run ends (and the count would overflow a long).
  if (!(ratio <= 1e15))
    invalid("dt", detail::format_value(dt),
            "a step of at least t_end / 1e15 (t_end / dt = " + detail::format_value(ratio) +
                " steps would never end): a larger dt, or a shorter t_end");
  const double nearest = std::round(ratio);
  if (nearest >= 1.0 && std::abs(ratio - nearest) <= 1e-9 * nearest) return static_cast<long>(nearest);
  return std::max(1L, static_cast<long>(std::ceil(ratio)));
}

std::vector<double> output_times(double t_end, double dt, int record_every) {
  require_positive("t_end", t_end);
  require_positive("dt", dt);
  if (record_every < 1) invalid("record_every", std::to_string(record_every), "a whole number >= 1");
  const long n_steps = step_count(t_end, dt);
  // Before any memory is taken: every recorded sample holds at least 9 doubles, so beyond
  // 5.6e7 samples the recording exceeds validate()'s 4 GB for any arm.
  const double rows = static_cast<double>(n_steps / record_every + 2);
  if (rows > 5.6e7)
    invalid("t_end", detail::format_value(t_end),
            "a run of at most 5.6e7 recorded samples: t_end / (dt record_every) = " + detail::format_value(rows) +
                " samples would not fit in memory; a shorter t_end, a larger output spacing (dt or output_dt) "
                "or a larger record_every");
  std::vector<double> times;
  times.reserve(static_cast<std::size_t>(n_steps / record_every + 2));
  for (long k = 0; k < n_steps; k += record_every) times.push_back(static_cast<double>(k) * dt);
  times.push_back(t_end);
  return times;
}

void SimulationOptions::check() const {
  require_positive("t_end", t_end);
  require_positive("dt", dt);
  if (record_every < 1)
    invalid("record_every", std::to_string(record_every), "a whole number >= 1 (1 records every step)");
  if (method == Method::dopri5) check_adaptive_tolerances(rtol, atol);
  GeneralizedAlphaParameters{rho_inf};  // checks rho_inf
  if (!(newton_tolerance > 0.0 && newton_tolerance < 1.0))
    invalid("newton_tolerance", detail::format_value(newton_tolerance), "a relative tolerance in (0, 1), e.g. 1e-9");
  if (!(newton_increment_tolerance >= 0.0 && newton_increment_tolerance < 1.0))
    invalid("newton_increment_tolerance", detail::format_value(newton_increment_tolerance),
            "a relative tolerance in [0, 1), e.g. 1e-12 (0: iterate to round-off)");
  if (poll_interval < 1) invalid("poll_interval", std::to_string(poll_interval), "a whole number >= 1");
  if (tolerance != 0.0 && !(tolerance >= minimum_tolerance && tolerance < 1.0))  // NaN and < 0 too
    invalid("tolerance", detail::format_value(tolerance),
            "a relative accuracy in [1e-8, 1), e.g. 1e-3 (0.1 % of each signal's range), or 0 for a fixed dt; "
            "below 1e-8 the round-off of a long run is as large as the target");
  if (!(output_dt >= 0.0 && std::isfinite(output_dt)))
    invalid("output_dt", detail::format_value(output_dt), "an output spacing > 0 [s] (or 0 for the default)");
  require_positive("angle_floor", angle_floor);
  require_positive("length_floor", length_floor);
  require_positive("torque_floor", torque_floor);
  if (max_steps < 1) invalid("max_steps", std::to_string(max_steps), "a whole number >= 1");
  if (threads < 0)
    invalid("threads", std::to_string(threads), "a whole number >= 0 (0: two if the machine has them, 1: one)");
  if (monitor_interval < 0)
    invalid("monitor_interval", std::to_string(monitor_interval), "a whole number >= 0 (0 turns the monitor off)");
}

void validate(const Arm& arm, const JointTorques& torques, const SimulationOptions& o) {
  o.check();
  if (o.q0.size() != 0) require_vector("q0", o.q0, arm.dof());
  if (o.qd0.size() != 0) require_vector("qd0", o.qd0, arm.dof());
  torques.validate(arm.n_links(), "torques", arm.dof());
  if (!torques.bound_to(arm))
    invalid("torques", "a JointPD on an elastic joint that still measures the link angle",
            "torques.bind(arm) first: a joint PD of an elastic joint measures its motor angle (docs/theory.md §21)");

  const double step = std::min(o.dt, o.t_end);
  if (o.check_stability && is_explicit_fixed_step(o.method)) {
    const double limit = stable_step(arm, torques, o.method);
    if (step > limit) {
      const double omega = max_angular_frequency(arm, torques);
      const bool pd = std::any_of(torques.inputs().begin(), torques.inputs().end(), [](const TorqueInput& in) {
        const auto* p = std::get_if<JointPD>(&in);
        return p && (p->kp > 0.0 || p->kd > 0.0);
      });
      const std::string loop = torques.is_state_feedback() ? " in closed loop with the StateFeedback K"
                               : pd                         ? " in closed loop with the JointPD gains"
                                                            : "";
      invalid("dt", detail::format_value(o.dt),
              "dt <= " + detail::format_value(limit) + " s, the largest stable step of " + method_name(o.method) +
                  " for the arm's fastest mode" + loop + " (|λ|_max = " + detail::format_value(omega) +
                  " rad/s, linearised at the start); use a smaller dt, method='generalized_alpha' (implicit, no "
                  "stability limit), method='dopri5', or check_stability=False to integrate anyway");
    }
  }
  const long n_steps = step_count(o.t_end, o.dt);
  const double rows = static_cast<double>(n_steps / o.record_every + 2);
  const double doubles = rows * (2.0 * arm.dof() + 2.0 * arm.n_links() + 5.0);
  if (doubles > 5e8)
    invalid("record_every", std::to_string(o.record_every),
            "a larger record_every, a larger dt or a shorter t_end: recording " + detail::format_value(rows) +
                " samples would need " + detail::format_value(std::round(doubles * 8e-9)) + " GB");
}

Trajectory simulate(const Arm& arm, Workspace& ws, const JointTorques& torques, const SimulationOptions& o) {
  if (o.clip_torques && !torques.is_clipped()) {
    const Eigen::VectorXd limits = arm.torque_limits();
    if (!limits.array().isFinite().any())
      invalid("clip_torques", "true for an arm without torque limits",
              "torque limits on the arm (hubs[i].torque_limit, Arm.with_torque_limits, or torque_limit in the model "
              "file's [[hubs]] tables), or clip_torques = false");
    torques.validate(arm.n_links(), "torques", arm.dof());  // before clipped() checks the count
    return simulate(arm, ws, torques.clipped(limits, "torque_limit"), o);
  }
  if (o.tolerance != 0.0) return simulate_to_tolerance(arm, ws, torques, o);  // NaN and < 0 are refused there
  validate(arm, torques, o);
  if (!ws.fits(arm))
    invalid("workspace", "a workspace for " + std::to_string(ws.dof()) + " coordinates",
            "Workspace(arm) of this arm (" + std::to_string(arm.dof()) + " coordinates)");
  const int N = arm.dof(), n = arm.n_links();
  const std::vector<double> times = output_times(o.t_end, o.dt, o.record_every);
  // A jump at t_end itself (a bang-bang profile switched off at the end of the run) is a breakpoint
  // too: the last step must see the inputs' left limit there, as a longer run would. Without it the
  // last stages took the right limit, and DOPRI5 at rtol 1e-12 retried the step onto t_end for ever.
  const std::vector<double> breaks = torques.breakpoints(0.0, o.t_end + time_tolerance(o.t_end, o.dt));
  const auto K = static_cast<Eigen::Index>(times.size());

  Trajectory traj;
  traj.method = method_name(o.method);
  traj.dt = o.dt;
  traj.record_every = o.record_every;
  traj.rtol = o.rtol;
  traj.atol = o.atol;
  traj.t.resize(K);
  traj.q.resize(K, N);
  traj.qd.resize(K, N);
  traj.tau.resize(K, n);
  traj.energy.resize(K, 2);
  traj.end_effector.resize(K, 2);
  traj.tip_deflections.resize(K, n);

  Eigen::VectorXd x = Eigen::VectorXd::Zero(2 * N);
  if (o.q0.size() != 0) x.head(N) = o.q0;
  if (o.qd0.size() != 0) x.tail(N) = o.qd0;

  ArmSystem system(arm, ws, torques);
  Recorder record(arm, ws, torques, traj);
  record(0, 0.0, x);
  const double omega_max = o.method == Method::generalized_alpha || o.method == Method::dopri5 ||
                                   o.method == Method::exponential_rosenbrock
                               ? arm.max_angular_frequency()
                               : max_angular_frequency(arm, torques);
  // The run-time stability monitor of the explicit fixed-step methods
  // (stability_monitor.hpp); a Python callable's gains are not seen by it.
  std::unique_ptr<StabilityMonitor> monitor;
  if (o.check_stability && o.monitor_interval > 0 && is_explicit_fixed_step(o.method))
    monitor = std::make_unique<StabilityMonitor>(arm, torques, o.method);
  switch (o.method) {
    case Method::rk4: {
      Rk4 stepper(N);
      run_fixed(stepper, system, record, o, breaks, x, omega_max, traj, monitor.get());
      break;
    }
    case Method::semi_implicit_euler: {
      SemiImplicitEuler stepper(N);
      run_fixed(stepper, system, record, o, breaks, x, omega_max, traj, monitor.get());
      break;
    }
    case Method::rk8: {
      Rk8 stepper(N);
      run_fixed(stepper, system, record, o, breaks, x, omega_max, traj, monitor.get());
      break;
    }
    case Method::dopri5: run_adaptive(system, record, o, breaks, times, x, omega_max, traj); break;
    case Method::exponential_rosenbrock: {
      ExponentialRosenbrock stepper(arm, torques);
      traj.steps = march_fixed_grid(
          o, breaks, record, x,
          [&](double s, double t1, bool left) { stepper.step(system, s, t1 - s, x, left); },
          [&](double tb) {
            if (!x.allFinite()) diverged(tb, o, omega_max, system.failure);
          });
      system.evaluations += stepper.jacobians();  // the first stage's q̈ comes with the Jacobian
      break;
    }
    case Method::generalized_alpha: {
      ArmResidual residual(arm, ws, torques, o.tangent);
      run_generalized_alpha(residual, record, o, breaks, x, omega_max, traj);
      system.evaluations = residual.evaluations;
      break;
    }
  }
  traj.evaluations = system.evaluations;
  return traj;
}

Trajectory simulate(const Arm& arm, const JointTorques& torques, const SimulationOptions& options) {
  Workspace ws(arm);
  return simulate(arm, ws, torques, options);
}

}  // namespace flexarm
