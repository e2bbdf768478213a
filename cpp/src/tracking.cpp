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
#include "elastic_tracking.hpp"
#include "recursive_state.hpp"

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
    if (arm_.exact_geometry()) {
      unchecked::add_curvature_forces(arm_, q_, ws_.curvature_force);
      rhs -= ws_.curvature_force.tail(m_);
    }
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
    const bool exact = arm_.exact_geometry();
    if (exact) unchecked::add_curvature_forces(arm_, q_, ws_.curvature_force);
    for (int i = 0; i < m_; ++i) {
      const double kq = k[i] * d[i] + (exact ? ws_.curvature_force[n_ + i] : 0.0), dv = c[i] * dd[i];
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
    S.diagonal() += gamma_p * arm_.damping_diagonal().tail(m_);
    if (arm_.exact_geometry()) {  // the exact-curvature tangent (docs/theory.md §19)
      tangent_.setZero(arm_.dof(), arm_.dof());
      unchecked::add_tangent_stiffness(arm_, q_, tangent_);
      S += tangent_.bottomRightCorner(m_, m_);
    } else {
      S.diagonal() += arm_.stiffness_diagonal().tail(m_);
    }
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
  Eigen::MatrixXd tangent_;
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

namespace {

// The end time of the tracked motion: options.t_end (NaN: the trajectory's
// end) checked against the trajectory, the workspace and the step settings.
double checked_end_time(const Arm& arm, const Workspace& ws, const JointTrajectory& trajectory,
                        const TrackingOptions& options) {
  const int n = arm.n_links(), N = arm.dof();
  if (!ws.fits(arm))
    invalid("workspace", "a workspace for " + std::to_string(ws.dof()) + " coordinates",
            "Workspace(arm) of this arm (" + std::to_string(N) + " coordinates)");
  if (trajectory.joints() != n)
    invalid("joint_trajectory", "a trajectory of " + std::to_string(trajectory.joints()) + " joints",
            "one joint angle per link of the arm (" + std::to_string(n) + ")");
  require_positive("dt", options.dt);
  if (options.method != Method::rk4 && options.method != Method::generalized_alpha)
    invalid("method", "'" + method_name(options.method) + "'", "'rk4' or 'generalized_alpha' for tracking");
  GeneralizedAlphaParameters{options.rho_inf};  // checks rho_inf
  require_count("record_every", options.record_every, 1, std::numeric_limits<int>::max());
  const double t0 = trajectory.start_time();
  const double t_end = std::isnan(options.t_end) ? trajectory.end_time() : options.t_end;
  if (!std::isfinite(t_end) || !(t_end > t0) || t_end > trajectory.end_time() * (1.0 + 1e-12) + 1e-12)
    invalid("t_end", detail::format_value(t_end),
            "a time after the trajectory start " + detail::format_value(t0) + " s and not after its end " +
                detail::format_value(trajectory.end_time()) + " s (or None for its end)");
  return std::min(t_end, trajectory.end_time());
}

void check_stable_step(const TrackingOptions& options, double stable_step) {
  const bool implicit = options.method == Method::generalized_alpha;
  if (options.check_stability && !implicit && options.dt > stable_step)
    invalid("dt", detail::format_value(options.dt),
            "a step of at most " + detail::format_value(stable_step) +
                " s: RK4 is unstable above 2.78/omega_max for the highest mode with the joints locked (omega_max = " +
                detail::format_value(rk4_factor / stable_step) +
                " rad/s); use dt <= " + detail::format_value(stable_step) +
                ", method='generalized_alpha' (implicit, no stability limit), or check_stability=False at your "
                "own risk");
}

// The steps whose end is recorded: every record_every-th, and the last.
std::vector<long> recorded_steps(long steps, int record_every) {
  std::vector<long> record_steps;
  for (long k = 0; k <= steps; k += record_every) record_steps.push_back(k);
  if (record_steps.back() != steps) record_steps.push_back(steps);
  return record_steps;
}

// The arrays of K recorded rows for n links and N coordinates.
void allocate_rows(TrackingResult& res, Eigen::Index K, int n, int N) {
  res.t.resize(K);
  res.q.resize(K, N);
  res.qd.resize(K, N);
  res.qdd.resize(K, N);
  res.tau.resize(K, n);
  res.link_torques.resize(K, n);
  res.reaction_forces.resize(K, 2 * n);
  res.tip_deflections.resize(K, n);
  res.end_effector.resize(K, 2);
  res.end_effector_velocity.resize(K, 2);
  res.end_effector_acceleration.resize(K, 2);
  res.commanded_end_effector.resize(K, 2);
  res.com_position.resize(K, 2 * n);
  res.com_velocity.resize(K, 2 * n);
  res.com_acceleration.resize(K, 2 * n);
}

// Static start: δ = −K⁻¹ (M q̈ + h + G)_δ(δ) by fixed-point iteration; the
// gravity and inertial loads change with δ only through the geometry, a
// small fraction of K for any arm that is not about to buckle. Sets δ in y
// (δ̇ stays 0); returns the iterations taken.
int static_initial_modes(const Arm& arm, ModalRows& rows, const TrackingOptions& options, double t0,
                         Eigen::VectorXd& y) {
  const int m = rows.modes();
  const auto k_modal = arm.stiffness_diagonal().tail(m);
  int it = 0;
  for (; it < options.static_max_iterations; ++it) {
    rows.set_state(t0, y, false);
    rows.modal_bias();
    Eigen::VectorXd load = rows.force().tail(m);
    if (arm.exact_geometry()) {  // the exact-curvature force beyond K δ (docs/theory.md §19)
      Eigen::VectorXd qs = Eigen::VectorXd::Zero(arm.dof()), fc(arm.dof());
      qs.tail(m) = y.head(m);
      unchecked::add_curvature_forces(arm, qs, fc);
      load += fc.tail(m);
    }
    const Eigen::VectorXd next = -load.cwiseQuotient(k_modal);
    const double change = (next - y.head(m)).norm(), size = next.norm();
    y.head(m) = next;
    if (change <= options.static_tolerance * size || size == 0.0) break;
  }
  if (it == options.static_max_iterations)
    throw std::domain_error("the static equilibrium of the links at the start of the trajectory did not converge in " +
                            std::to_string(options.static_max_iterations) +
                            " iterations (the links may be too soft for the load): use initial_modes='zero'");
  return it + 1;
}

// Link i's reaction force, tip deflection and centre of mass (position,
// velocity, acceleration) in row `row`, from the kinematic state of a full pass.
void record_link(TrackingResult& res, Eigen::Index row, int i, const detail::PassFrame<double>& frame, const LinkModes& lm,
                 double density_scale, const Eigen::Vector2d& g) {
  const auto& st = frame;
  const Eigen::Vector2d r(st.r.x, st.r.y), vel(st.v.x, st.v.y), acc(st.a.x, st.a.y);
  Eigen::Matrix2d R;
  R << st.c, -st.s, st.s, st.c;
  res.reaction_forces.block<1, 2>(row, 2 * i) = Eigen::Vector2d(st.force.x, st.force.y).transpose();
  res.tip_deflections(row, i) = st.wl;
  // Centre of mass r + R[l/2 − ∫ρs/m, cᵀδ/m] and its rates (kinematics.cpp;
  // ∫ρs, the shortening's first moment, is zero in the linear model);
  // acc is r̈_i − g in a pass with gravity.
  const double mass = density_scale * (lm.mass_per_length() * lm.length());
  const double cy = st.cw / mass, cyd = st.cwd / mass, cydd = st.cwdd / mass;
  const double a1 = st.alpha_dot, a2 = st.alpha_ddot;
  if (st.sx == 0.0 && st.sxd == 0.0 && st.sxdd == 0.0) {
    const double cx = 0.5 * lm.length();
    res.com_position.block<1, 2>(row, 2 * i) = (r + R * Eigen::Vector2d(cx, cy)).transpose();
    res.com_velocity.block<1, 2>(row, 2 * i) = (vel + R * Eigen::Vector2d(-a1 * cy, a1 * cx + cyd)).transpose();
    res.com_acceleration.block<1, 2>(row, 2 * i) =
        (acc + g + R * Eigen::Vector2d(-a2 * cy - a1 * a1 * cx - 2.0 * a1 * cyd, a2 * cx - a1 * a1 * cy + cydd))
            .transpose();
    return;
  }
  const double cx = 0.5 * lm.length() - st.sx / mass, cxd = -st.sxd / mass, cxdd = -st.sxdd / mass;
  res.com_position.block<1, 2>(row, 2 * i) = (r + R * Eigen::Vector2d(cx, cy)).transpose();
  res.com_velocity.block<1, 2>(row, 2 * i) =
      (vel + R * Eigen::Vector2d(-a1 * cy + cxd, a1 * cx + cyd)).transpose();
  res.com_acceleration.block<1, 2>(row, 2 * i) =
      (acc + g +
       R * Eigen::Vector2d(-a2 * cy - a1 * a1 * cx - 2.0 * a1 * cyd + cxdd,
                              a2 * cx - a1 * a1 * cy + 2.0 * a1 * cxd + cydd))
          .transpose();
}

// Row `row` of the result at time t with modal state y: the state, the joint
// torques τ = (M q̈ + h + G)_θ + D_θ θ̇ and everything recorded per link and at the tip.
void record_row(TrackingResult& res, ModalRows& rows, const Arm& arm, const Workspace& ws, Eigen::Index row,
                double t, const Eigen::VectorXd& y) {
  const int n = arm.n_links();
  rows.set_state(t, y, false);
  if (rows.modes() > 0) rows.modal_acceleration();
  rows.full_pass();
  const auto& q = rows.q();
  const auto& qd = rows.qd();
  res.t[row] = t;
  res.q.row(row) = q.transpose();
  res.qd.row(row) = qd.transpose();
  res.qdd.row(row) = rows.qdd().transpose();
  res.tau.row(row) = (rows.force().head(n) + arm.damping_diagonal().head(n).cwiseProduct(qd.head(n))).transpose();
  res.link_torques.row(row) = res.tau.row(row);
  const Eigen::Vector2d g = arm.gravity();
  double a = 0.0;
  Eigen::Vector2d rigid = Eigen::Vector2d::Zero();
  for (int i = 0; i < n; ++i) {
    record_link(res, row, i, ws.pass().links[i], arm.modes(i), arm.parameters().density_scale(i), g);
    a += q[i];
    rigid += arm.modes(i).length() * Eigen::Vector2d(std::cos(a), std::sin(a));
  }
  res.end_effector.row(row) = Eigen::Vector2d(ws.pass().tip.r.x, ws.pass().tip.r.y).transpose();
  res.end_effector_velocity.row(row) = Eigen::Vector2d(ws.pass().tip.v.x, ws.pass().tip.v.y).transpose();
  res.end_effector_acceleration.row(row) = (Eigen::Vector2d(ws.pass().tip.a.x, ws.pass().tip.a.y) + g).transpose();
  res.commanded_end_effector.row(row) = rigid.transpose();
}

// RK4 on the modal state y = (δ, δ̇) with the joints prescribed; holds its
// stage buffers, so that a step never allocates.
class ModalIntegrator {
 public:
  ModalIntegrator(ModalRows& rows, const JointTrajectory& trajectory)
      : rows_(rows), breaks_(trajectory.breakpoints()), k1_(2 * rows.modes()), k2_(2 * rows.modes()),
        k3_(2 * rows.modes()), k4_(2 * rows.modes()), ys_(2 * rows.modes()) {}

  // Generalized-α (docs/theory.md §10) on the modal rows instead of RK4, from
  // the modal state y at t0; the stepper keeps its own state.
  void use_generalized_alpha(const Arm& arm, Workspace& ws, const JointTrajectory& trajectory, double rho_inf,
                             double t0, const Eigen::VectorXd& y) {
    const int m = rows_.modes();
    modal_ = std::make_unique<ModalResidual>(arm, ws, trajectory);
    GeneralizedAlphaSettings settings;
    settings.rho_inf = rho_inf;
    ga_ = std::make_unique<GeneralizedAlpha>(m, settings);
    ga_->initialize(*modal_, t0, y.head(m), y.tail(m));
  }

  // One step of the output grid from ta to tb, split at the breakpoints
  // strictly inside it; a breakpoint at its end takes the left limit there.
  // Returns the steps taken.
  long advance(Eigen::VectorXd& y, double ta, double tb, double dt) {
    long taken = 0;
    while (b_ < breaks_.size() && breaks_[b_] <= ta + 1e-12 * dt) ++b_;
    double t = ta;
    while (b_ < breaks_.size() && breaks_[b_] < tb - 1e-12 * dt) {
      step(y, t, breaks_[b_] - t, true);
      ++taken;
      t = breaks_[b_++];
    }
    const bool end_on_break = b_ < breaks_.size() && std::abs(breaks_[b_] - tb) <= 1e-12 * dt;
    step(y, t, tb - t, end_on_break);
    return taken + 1;
  }

 private:
  void step(Eigen::VectorXd& y, double t, double h, bool end_left) {
    if (!ga_) return rk4(y, t, h, end_left);
    const int m = rows_.modes();
    ga_->step(*modal_, t, h, end_left);
    if (end_left) ga_->initialize(*modal_, t + h, ga_->q(), ga_->qd());  // restart with the right limit
    y.head(m) = ga_->q();
    y.tail(m) = ga_->qd();
  }

  void rk4(Eigen::VectorXd& y, double t, double h, bool end_left) {
    rows_.derivative(t, y, k1_, false);
    ys_ = y + 0.5 * h * k1_;
    rows_.derivative(t + 0.5 * h, ys_, k2_, false);
    ys_ = y + 0.5 * h * k2_;
    rows_.derivative(t + 0.5 * h, ys_, k3_, false);
    ys_ = y + h * k3_;
    rows_.derivative(t + h, ys_, k4_, end_left);
    y += (h / 6.0) * (k1_ + 2.0 * k2_ + 2.0 * k3_ + k4_);
  }

  ModalRows& rows_;
  const std::vector<double> breaks_;
  std::size_t b_ = 0;
  Eigen::VectorXd k1_, k2_, k3_, k4_, ys_;
  std::unique_ptr<ModalResidual> modal_;
  std::unique_ptr<GeneralizedAlpha> ga_;
};

}  // namespace

TrackingResult track(const Arm& arm, Workspace& ws, const JointTrajectory& trajectory,
                     const TrackingOptions& options) {
  if (arm.n_elastic() > 0) return detail::track_elastic(arm, trajectory, options);
  const double t0 = trajectory.start_time();
  const double t_end = checked_end_time(arm, ws, trajectory, options);
  TrackingResult res;
  res.dt = options.dt;
  res.record_every = options.record_every;
  res.stable_step = tracking_step_limit(arm, trajectory);
  check_stable_step(options, res.stable_step);

  const long steps = step_count(t_end - t0, options.dt);
  const std::vector<long> record_steps = recorded_steps(steps, options.record_every);
  const Eigen::Index K = static_cast<Eigen::Index>(record_steps.size());
  allocate_rows(res, K, arm.n_links(), arm.dof());

  ModalRows rows(arm, ws, trajectory);
  const int m = rows.modes();
  Eigen::VectorXd y = Eigen::VectorXd::Zero(2 * m);
  if (m > 0 && options.initial_modes == InitialModes::static_equilibrium)
    res.static_iterations = static_initial_modes(arm, rows, options, t0, y);

  ModalIntegrator integrator(rows, trajectory);
  if (options.method == Method::generalized_alpha && m > 0)
    integrator.use_generalized_alpha(arm, ws, trajectory, options.rho_inf, t0, y);
  Eigen::Index next_row = 0;
  record_row(res, rows, arm, ws, next_row++, t0, y);
  for (long k = 1; k <= steps; ++k) {
    const double ta = t0 + static_cast<double>(k - 1) * options.dt;
    const double tb = (k == steps) ? t_end : t0 + static_cast<double>(k) * options.dt;
    if (m > 0) {
      res.steps += integrator.advance(y, ta, tb, options.dt);
      if (!y.allFinite())
        throw std::domain_error("the modal state became non-finite at t = " + detail::format_value(tb) +
                                " s: reduce dt (stable limit " + detail::format_value(res.stable_step) + " s)");
    }
    if (next_row < K && record_steps[next_row] == k) record_row(res, rows, arm, ws, next_row++, tb, y);
    if (options.poll && options.poll_interval > 0 && k % options.poll_interval == 0) options.poll();
  }
  return res;
}

TrackingResult track(const Arm& arm, const JointTrajectory& trajectory, const TrackingOptions& options) {
  Workspace ws(arm);
  return track(arm, ws, trajectory, options);
}

}  // namespace flexarm
