// Flexible inverse dynamics along a prescribed joint motion; see tracking.hpp.
#include "flexarm/tracking.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <vector>

#include "flexarm/dynamics.hpp"
#include "flexarm/generalized_alpha.hpp"
#include "flexarm/linear_analysis.hpp"
#include "flexarm/validation.hpp"

namespace flexarm {

InitialModes initial_modes_from_name(const std::string& name) {
  if (name == "static") return InitialModes::static_equilibrium;
  if (name == "zero") return InitialModes::zero;
  invalid("initial_modes", "'" + name + "'", "'static' (equilibrium under gravity at the start) or 'zero'");
}

namespace {
constexpr double rk4_factor = 2.78;  // ω h limit of RK4 with a margin below 2√2

// The modal rows with the joints prescribed. Holds every buffer, so that
// evaluating them never allocates.
class ModalRows {
 public:
  ModalRows(const Arm& arm, Workspace& ws, const JointTrajectory& traj)
      : arm_(arm), ws_(ws), traj_(traj), n_(arm.n_links()), m_(arm.dof() - arm.n_links()),
        q_(arm.dof()), qd_(arm.dof()), qdd_(arm.dof()), force_(arm.dof()), mdd_(m_, m_), llt_(m_) {}

  int modes() const { return m_; }
  const Eigen::VectorXd& q() const { return q_; }
  const Eigen::VectorXd& qd() const { return qd_; }
  const Eigen::VectorXd& qdd() const { return qdd_; }
  const Eigen::VectorXd& force() const { return force_; }

  // Joint motion at t into q_, qd_, qdd_ (joint rows), modal state y = (δ, δ̇).
  void set_state(double t, const Eigen::Ref<const Eigen::VectorXd>& y, bool left_limit) {
    traj_.evaluate(t, q_.head(n_), qd_.head(n_), qdd_.head(n_), left_limit);
    q_.tail(m_) = y.head(m_);
    qd_.tail(m_) = y.tail(m_);
  }

  // (M q̈ + h + G)_δ with δ̈ = 0, i.e. everything of the modal rows but M_δδ δ̈
  // and the K, D terms: into force_.
  void modal_bias() {
    qdd_.tail(m_).setZero();
    unchecked::inertial_forces(arm_, ws_, q_, qd_, qdd_, true, force_);
  }

  // δ̈ for the current state into qdd_.tail(m_).
  void modal_acceleration() {
    modal_bias();
    unchecked::mass_matrix(arm_, ws_, q_, ws_.mass);
    mdd_ = ws_.mass.bottomRightCorner(m_, m_);
    llt_.compute(mdd_);
    if (llt_.info() != Eigen::Success)
      throw std::domain_error("the modal mass matrix is not positive definite along the trajectory");
    auto rhs = qdd_.tail(m_);
    rhs = -(force_.tail(m_) + arm_.stiffness_diagonal().tail(m_).cwiseProduct(q_.tail(m_)) +
            arm_.damping_diagonal().tail(m_).cwiseProduct(qd_.tail(m_)));
    llt_.solveInPlace(rhs);
  }

  // y' = (δ̇, δ̈) at (t, y).
  void derivative(double t, const Eigen::Ref<const Eigen::VectorXd>& y, Eigen::Ref<Eigen::VectorXd> dy,
                  bool left_limit) {
    set_state(t, y, left_limit);
    modal_acceleration();
    dy.head(m_) = y.tail(m_);
    dy.tail(m_) = qdd_.tail(m_);
  }

  // Full inverse dynamics at the current state with the current q̈: fills
  // force_ = M q̈ + h + G and the kinematic state of ws.
  void full_pass() { unchecked::inertial_forces(arm_, ws_, q_, qd_, qdd_, true, force_); }

 private:
  const Arm& arm_;
  Workspace& ws_;
  const JointTrajectory& traj_;
  int n_, m_;
  Eigen::VectorXd q_, qd_, qdd_, force_;
  Eigen::MatrixXd mdd_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
};

// The modal rows as a residual for generalized-α: unknowns δ (m entries),
// the joint motion read from the trajectory at each time.
class ModalResidual final : public ResidualSystem {
 public:
  ModalResidual(const Arm& arm, Workspace& ws, const JointTrajectory& traj)
      : arm_(arm), ws_(ws), traj_(traj), n_(arm.n_links()), m_(arm.dof() - arm.n_links()), q_(arm.dof()),
        qd_(arm.dof()), qdd_(arm.dof()), force_(arm.dof()) {}
  int dof() const override { return m_; }
  double residual(double t, const VectorRef& d, const VectorRef& dd, const VectorRef& ddd,
                  Eigen::Ref<Eigen::VectorXd> r, bool left_limit) override {
    set(t, d, dd, left_limit);
    qdd_.tail(m_) = ddd;
    unchecked::inertial_forces(arm_, ws_, q_, qd_, qdd_, true, force_);
    const auto k = arm_.stiffness_diagonal().tail(m_);
    const auto c = arm_.damping_diagonal().tail(m_);
    double size = force_.tail(m_).lpNorm<Eigen::Infinity>();
    for (int i = 0; i < m_; ++i) {
      const double kq = k[i] * d[i], dv = c[i] * dd[i];
      size = std::max(size, std::max(std::abs(kq), std::abs(dv)));
      r[i] = force_[n_ + i] + kq + dv;
    }
    return size;
  }
  void mass_matrix(double t, const VectorRef& d, Eigen::Ref<Eigen::MatrixXd> M) override {
    set(t, d, d, false);
    unchecked::mass_matrix(arm_, ws_, q_, ws_.mass);
    M = ws_.mass.bottomRightCorner(m_, m_);
  }
  void iteration_matrix(double t, const VectorRef& d, const VectorRef& dd, const VectorRef& /*ddd*/, double beta_p,
                        double gamma_p, Eigen::Ref<Eigen::MatrixXd> S) override {
    mass_matrix(t, d, S);
    S *= beta_p;
    S.diagonal() += gamma_p * arm_.damping_diagonal().tail(m_) + arm_.stiffness_diagonal().tail(m_);
    (void)dd;
  }

 private:
  void set(double t, const VectorRef& d, const VectorRef& dd, bool left_limit) {
    traj_.evaluate(t, q_.head(n_), qd_.head(n_), qdd_.head(n_), left_limit);
    q_.tail(m_) = d;
    qd_.tail(m_) = dd;
  }
  const Arm& arm_;
  Workspace& ws_;
  const JointTrajectory& traj_;
  int n_, m_;
  Eigen::VectorXd q_, qd_, qdd_, force_;
};

double locked_omega_max(const Arm& arm, const Eigen::VectorXd& q) {
  const Eigen::VectorXd f = natural_frequencies(arm, q, Joints::locked);
  return f.size() ? 2.0 * M_PI * f.maxCoeff() : 0.0;
}

long step_count(double span, double dt) {
  const double ratio = span / dt;
  const double whole = std::round(ratio);
  if (std::abs(ratio - whole) <= 1e-9 * std::max(1.0, whole)) return std::max(1L, static_cast<long>(whole));
  return static_cast<long>(std::ceil(ratio));
}

}  // namespace

double tracking_step_limit(const Arm& arm, const Eigen::Ref<const Eigen::VectorXd>& theta0) {
  require_vector("theta0", theta0, arm.n_links());
  if (arm.dof() == arm.n_links()) return std::numeric_limits<double>::infinity();
  Eigen::VectorXd q = Eigen::VectorXd::Zero(arm.dof());
  double w = locked_omega_max(arm, q);
  q.head(arm.n_links()) = theta0;
  w = std::max(w, locked_omega_max(arm, q));
  return rk4_factor / w;
}

double tracking_step_limit(const Arm& arm, const JointTrajectory& trajectory) {
  const int n = arm.n_links();
  if (trajectory.joints() != n)
    invalid("joint_trajectory", "a trajectory of " + std::to_string(trajectory.joints()) + " joints",
            "one joint angle per link of the arm (" + std::to_string(n) + ")");
  if (arm.dof() == n) return std::numeric_limits<double>::infinity();
  Eigen::VectorXd q = Eigen::VectorXd::Zero(arm.dof()), thd(n), thdd(n);
  double w = locked_omega_max(arm, q);
  constexpr int samples = 33;
  for (int k = 0; k < samples; ++k) {
    const double t = trajectory.start_time() +
                     (trajectory.end_time() - trajectory.start_time()) * static_cast<double>(k) / (samples - 1);
    trajectory.evaluate(t, q.head(n), thd, thdd);
    w = std::max(w, locked_omega_max(arm, q));
  }
  return rk4_factor / w;
}

TrackingResult track(const Arm& arm, Workspace& ws, const JointTrajectory& trajectory,
                     const TrackingOptions& options) {
  const int n = arm.n_links(), N = arm.dof(), m = N - n;
  if (ws.dof() != N || static_cast<int>(ws.links.size()) != n)
    invalid("workspace", "a workspace for " + std::to_string(ws.dof()) + " coordinates",
            "Workspace(arm) of this arm (" + std::to_string(N) + " coordinates)");
  if (trajectory.joints() != n)
    invalid("joint_trajectory", "a trajectory of " + std::to_string(trajectory.joints()) + " joints",
            "one joint angle per link of the arm (" + std::to_string(n) + ")");
  require_positive("dt", options.dt);
  if (options.method != Method::rk4 && options.method != Method::generalized_alpha)
    invalid("method", "'" + method_name(options.method) + "'", "'rk4' or 'generalized_alpha' for tracking");
  const bool implicit = options.method == Method::generalized_alpha;
  GeneralizedAlphaParameters{options.rho_inf};  // checks rho_inf
  require_count("record_every", options.record_every, 1, std::numeric_limits<int>::max());
  const double t0 = trajectory.start_time();
  double t_end = std::isnan(options.t_end) ? trajectory.end_time() : options.t_end;
  if (!std::isfinite(t_end) || !(t_end > t0) || t_end > trajectory.end_time() * (1.0 + 1e-12) + 1e-12)
    invalid("t_end", detail::format_value(t_end),
            "a time after the trajectory start " + detail::format_value(t0) + " s and not after its end " +
                detail::format_value(trajectory.end_time()) + " s (or None for its end)");
  t_end = std::min(t_end, trajectory.end_time());

  TrackingResult res;
  res.dt = options.dt;
  res.record_every = options.record_every;
  res.stable_step = tracking_step_limit(arm, trajectory);
  if (options.check_stability && !implicit && options.dt > res.stable_step)
    invalid("dt", detail::format_value(options.dt),
            "a step of at most " + detail::format_value(res.stable_step) +
                " s: RK4 is unstable above 2.78/omega_max for the highest mode with the joints locked (omega_max = " +
                detail::format_value(rk4_factor / res.stable_step) +
                " rad/s); use dt <= " + detail::format_value(res.stable_step) +
                ", method='generalized_alpha' (implicit, no stability limit), or check_stability=False at your "
                "own risk");

  const long steps = step_count(t_end - t0, options.dt);
  std::vector<long> record_steps;
  for (long k = 0; k <= steps; k += options.record_every) record_steps.push_back(k);
  if (record_steps.back() != steps) record_steps.push_back(steps);
  const Eigen::Index K = static_cast<Eigen::Index>(record_steps.size());
  res.t.resize(K);
  res.q.resize(K, N);
  res.qd.resize(K, N);
  res.qdd.resize(K, N);
  res.tau.resize(K, n);
  res.reaction_forces.resize(K, 2 * n);
  res.tip_deflections.resize(K, n);
  res.end_effector.resize(K, 2);
  res.end_effector_velocity.resize(K, 2);
  res.end_effector_acceleration.resize(K, 2);
  res.commanded_end_effector.resize(K, 2);
  res.com_position.resize(K, 2 * n);
  res.com_velocity.resize(K, 2 * n);
  res.com_acceleration.resize(K, 2 * n);

  ModalRows rows(arm, ws, trajectory);
  Eigen::VectorXd y = Eigen::VectorXd::Zero(2 * m);

  // Static start: δ = −K⁻¹ (M q̈ + h + G)_δ(δ) by fixed-point iteration; the
  // gravity and inertial loads change with δ only through the geometry, a
  // small fraction of K for any arm that is not about to buckle.
  if (m > 0 && options.initial_modes == InitialModes::static_equilibrium) {
    const auto k_modal = arm.stiffness_diagonal().tail(m);
    int it = 0;
    for (; it < options.static_max_iterations; ++it) {
      rows.set_state(t0, y, false);
      rows.modal_bias();
      const Eigen::VectorXd next = -rows.force().tail(m).cwiseQuotient(k_modal);
      const double change = (next - y.head(m)).norm(), size = next.norm();
      y.head(m) = next;
      if (change <= options.static_tolerance * size || size == 0.0) break;
    }
    if (it == options.static_max_iterations)
      throw std::domain_error("the static equilibrium of the links at the start of the trajectory did not converge in " +
                              std::to_string(options.static_max_iterations) +
                              " iterations (the links may be too soft for the load): use initial_modes='zero'");
    res.static_iterations = it + 1;
  }

  const Eigen::Vector2d g = arm.gravity();
  auto record = [&](Eigen::Index row, double t) {
    rows.set_state(t, y, false);
    if (m > 0) rows.modal_acceleration();
    rows.full_pass();
    const auto& q = rows.q();
    const auto& qd = rows.qd();
    res.t[row] = t;
    res.q.row(row) = q.transpose();
    res.qd.row(row) = qd.transpose();
    res.qdd.row(row) = rows.qdd().transpose();
    res.tau.row(row) = (rows.force().head(n) + arm.damping_diagonal().head(n).cwiseProduct(qd.head(n))).transpose();
    double a = 0.0;
    Eigen::Vector2d rigid = Eigen::Vector2d::Zero();
    for (int i = 0; i < n; ++i) {
      const auto& st = ws.links[i];
      const LinkModes& lm = arm.modes(i);
      res.reaction_forces.block<1, 2>(row, 2 * i) = st.force.transpose();
      res.tip_deflections(row, i) = st.wl;
      // Centre of mass r + R[l/2, cᵀδ/m] and its rates (kinematics.cpp);
      // st.acc is r̈_i − g in a pass with gravity.
      const double mass = lm.mass_per_length() * lm.length();
      const double cx = 0.5 * lm.length(), cy = st.cw / mass, cyd = st.cwd / mass, cydd = st.cwdd / mass;
      const double a1 = st.alpha_dot, a2 = st.alpha_ddot;
      res.com_position.block<1, 2>(row, 2 * i) = (st.r + st.R * Eigen::Vector2d(cx, cy)).transpose();
      res.com_velocity.block<1, 2>(row, 2 * i) =
          (st.vel + st.R * Eigen::Vector2d(-a1 * cy, a1 * cx + cyd)).transpose();
      res.com_acceleration.block<1, 2>(row, 2 * i) =
          (st.acc + g + st.R * Eigen::Vector2d(-a2 * cy - a1 * a1 * cx - 2.0 * a1 * cyd, a2 * cx - a1 * a1 * cy + cydd))
              .transpose();
      a += q[i];
      rigid += lm.length() * Eigen::Vector2d(std::cos(a), std::sin(a));
    }
    res.end_effector.row(row) = ws.tip.transpose();
    res.end_effector_velocity.row(row) = ws.tip_vel.transpose();
    res.end_effector_acceleration.row(row) = (ws.tip_acc + g).transpose();
    res.commanded_end_effector.row(row) = rigid.transpose();
  };

  const std::vector<double> breaks = trajectory.breakpoints();
  Eigen::VectorXd k1(2 * m), k2(2 * m), k3(2 * m), k4(2 * m), ys(2 * m);
  auto rk4 = [&](double t, double h, bool end_left) {
    rows.derivative(t, y, k1, false);
    ys = y + 0.5 * h * k1;
    rows.derivative(t + 0.5 * h, ys, k2, false);
    ys = y + 0.5 * h * k2;
    rows.derivative(t + 0.5 * h, ys, k3, false);
    ys = y + h * k3;
    rows.derivative(t + h, ys, k4, end_left);
    y += (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    ++res.steps;
  };

  // generalized-α on the modal rows (m > 0), state kept by the stepper.
  std::unique_ptr<ModalResidual> modal;
  std::unique_ptr<GeneralizedAlpha> ga;
  if (implicit && m > 0) {
    modal = std::make_unique<ModalResidual>(arm, ws, trajectory);
    GeneralizedAlphaSettings settings;
    settings.rho_inf = options.rho_inf;
    ga = std::make_unique<GeneralizedAlpha>(m, settings);
    ga->initialize(*modal, t0, y.head(m), y.tail(m));
  }
  auto implicit_step = [&](double t, double h, bool end_left) {
    ga->step(*modal, t, h, end_left);
    if (end_left) ga->initialize(*modal, t + h, ga->q(), ga->qd());  // restart with the right limit
    y.head(m) = ga->q();
    y.tail(m) = ga->qd();
    ++res.steps;
  };
  auto advance = [&](double t, double h, bool end_left) {
    if (implicit) implicit_step(t, h, end_left);
    else rk4(t, h, end_left);
  };

  Eigen::Index next_row = 0;
  record(next_row++, t0);
  std::size_t b = 0;
  for (long k = 1; k <= steps; ++k) {
    const double ta = t0 + static_cast<double>(k - 1) * options.dt;
    const double tb = (k == steps) ? t_end : t0 + static_cast<double>(k) * options.dt;
    if (m > 0) {
      while (b < breaks.size() && breaks[b] <= ta + 1e-12 * options.dt) ++b;
      double t = ta;
      // Split at breakpoints strictly inside the step; a breakpoint at its
      // end takes the left limit there.
      while (b < breaks.size() && breaks[b] < tb - 1e-12 * options.dt) {
        advance(t, breaks[b] - t, true);
        t = breaks[b++];
      }
      const bool end_on_break = b < breaks.size() && std::abs(breaks[b] - tb) <= 1e-12 * options.dt;
      advance(t, tb - t, end_on_break);
      if (!y.allFinite())
        throw std::domain_error("the modal state became non-finite at t = " + detail::format_value(tb) +
                                " s: reduce dt (stable limit " + detail::format_value(res.stable_step) + " s)");
    }
    if (next_row < K && record_steps[next_row] == k) record(next_row++, tb);
    if (options.poll && options.poll_interval > 0 && k % options.poll_interval == 0) options.poll();
  }
  return res;
}

TrackingResult track(const Arm& arm, const JointTrajectory& trajectory, const TrackingOptions& options) {
  Workspace ws(arm);
  return track(arm, ws, trajectory, options);
}

}  // namespace flexarm
