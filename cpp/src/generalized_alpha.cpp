// Generalized-α (docs/theory.md §10); see generalized_alpha.hpp.
#include "flexarm/generalized_alpha.hpp"

#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "flexarm/validation.hpp"

namespace flexarm {

GeneralizedAlphaParameters::GeneralizedAlphaParameters(double rho_inf) {
  if (!(rho_inf >= 0.0 && rho_inf <= 1.0))
    invalid("rho_inf", detail::format_value(rho_inf),
            "a spectral radius in [0, 1] (1: no numerical damping, 0: the most; default " +
                detail::format_value(default_rho_inf) + ")");
  alpha_m = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0);
  alpha_f = rho_inf / (rho_inf + 1.0);
  gamma = 0.5 + alpha_f - alpha_m;
  beta = 0.25 * (gamma + 0.5) * (gamma + 0.5);
}

namespace {
GeneralizedAlphaSettings checked(GeneralizedAlphaSettings s) {
  if (!(s.tolerance > 0.0 && s.tolerance < 1.0))
    invalid("newton_tolerance", detail::format_value(s.tolerance), "a relative tolerance in (0, 1), e.g. 1e-9");
  if (!(s.increment_tolerance >= 0.0 && s.increment_tolerance < 1.0))
    invalid("increment_tolerance", detail::format_value(s.increment_tolerance), "a relative tolerance in [0, 1)");
  if (s.max_iterations < 1)
    invalid("max_iterations", std::to_string(s.max_iterations), "a whole number >= 1");
  if (s.max_halvings < 0) invalid("max_halvings", std::to_string(s.max_halvings), "a whole number >= 0");
  if (s.max_rebuilds < 0) invalid("max_rebuilds", std::to_string(s.max_rebuilds), "a whole number >= 0");
  if (!(s.slow_rate > 0.0 && s.slow_rate < 1.0))
    invalid("slow_rate", detail::format_value(s.slow_rate), "a contraction rate in (0, 1)");
  return s;
}
}  // namespace

GeneralizedAlpha::GeneralizedAlpha(int dof, GeneralizedAlphaSettings settings)
    : n_(dof), s_(checked(settings)), p_(settings.rho_inf), q_(Eigen::VectorXd::Zero(dof)),
      qd_(Eigen::VectorXd::Zero(dof)), qdd_(Eigen::VectorXd::Zero(dof)), a_(Eigen::VectorXd::Zero(dof)),
      q0_(dof), qd0_(dof), qdd0_(dof), a0_(dof), start_q_(dof), start_qd_(dof), start_qdd_(dof), start_a_(dof),
      r_(dof), dq_(dof), S_(dof, dof), lu_(dof) {}

void GeneralizedAlpha::initialize(ResidualSystem& system, double t, const VectorRef& q, const VectorRef& qd) {
  q_ = q;
  qd_ = qd;
  qdd_.setZero();
  system.residual(t, q_, qd_, qdd_, r_, false);
  ++residuals_;
  system.mass_matrix(t, q_, S_);
  lu_.compute(S_);
  h_factored_ = 0.0;  // lu_ now holds M, not S
  qdd_.noalias() = lu_.solve(r_);
  qdd_ = -qdd_;
  a_ = qdd_;
}

void GeneralizedAlpha::predict(double h) {
  const double am = p_.alpha_m, g = p_.gamma, b = p_.beta;
  // Constant-acceleration predictor q̈_{k+1} = q̈_k, and a_{k+1} from the recurrence.
  qdd_ = qdd0_;
  a_ = (qdd0_ - am * a0_) / (1.0 - am);
  qd_ = qd0_ + (h * (1.0 - g)) * a0_ + (h * g) * a_;
  q_ = q0_ + h * qd0_ + (h * h * (0.5 - b)) * a0_ + (h * h * b) * a_;
}

void GeneralizedAlpha::factorize(ResidualSystem& system, double t, double h) {
  const double beta_p = (1.0 - p_.alpha_m) / (p_.beta * h * h * (1.0 - p_.alpha_f));
  const double gamma_p = p_.gamma / (p_.beta * h);
  system.iteration_matrix(t, q_, qd_, qdd_, beta_p, gamma_p, S_);
  lu_.compute(S_);
  ++factorizations_;
  h_factored_ = h;
}

bool GeneralizedAlpha::iterate(ResidualSystem& system, double t_eval, double h, bool left_limit,
                               double& last_residual) {
  const double beta_p = (1.0 - p_.alpha_m) / (p_.beta * h * h * (1.0 - p_.alpha_f));
  const double gamma_p = p_.gamma / (p_.beta * h);
  const double a_p = (1.0 - p_.alpha_f) / (1.0 - p_.alpha_m) * beta_p;  // Δa per Δq
  const double eps = std::numeric_limits<double>::epsilon();
  auto update = [&](double sign) {
    q_ -= sign * dq_;
    qd_ -= (sign * gamma_p) * dq_;
    qdd_ -= (sign * beta_p) * dq_;
    a_ -= (sign * a_p) * dq_;
  };
  // The round-off test's scale at the predictor: a diverging iterate must not enlarge it.
  const double scale0 = q_.lpNorm<Eigen::Infinity>() + h * qd_.lpNorm<Eigen::Infinity>() +
                        h * h * qdd_.lpNorm<Eigen::Infinity>();
  double previous = -1.0;  // ‖Δq‖ of the last update with the current matrix (< 0: none)
  int rebuilds = 0;
  for (int k = 0; k < s_.max_iterations; ++k) {
    const double size = system.residual(t_eval, q_, qd_, qdd_, r_, left_limit);
    ++residuals_;
    const double res = r_.lpNorm<Eigen::Infinity>();
    last_residual = res;
    if (!std::isfinite(res)) return false;
    if (res <= s_.tolerance * size) return true;
    dq_.noalias() = lu_.solve(r_);
    ++iterations_;
    update(1.0);
    const double step = dq_.lpNorm<Eigen::Infinity>();
    if (!std::isfinite(step)) return false;
    const double scale = q_.lpNorm<Eigen::Infinity>() + h * qd_.lpNorm<Eigen::Infinity>() +
                         h * h * qdd_.lpNorm<Eigen::Infinity>();
    if (step <= 8.0 * eps * std::min(scale, scale0)) return true;  // the round-off of q: r cannot fall further
    if (s_.jacobian_update == JacobianUpdate::every_iteration) {
      factorize(system, t_eval, h);
      previous = -1.0;
      continue;
    }
    if (previous > 0.0) {
      const double rate = step / previous;
      if (rate > s_.slow_rate && s_.jacobian_update == JacobianUpdate::when_slow && rebuilds < s_.max_rebuilds) {
        if (rate >= 1.0) update(-1.0);  // undo the diverging update, rebuild at the better iterate
        factorize(system, t_eval, h);
        ++rebuilds;
        previous = -1.0;
        continue;
      }
      if (rate >= 1.0) return false;  // not contracting
      if (rate > s_.slow_rate) h_factored_ = -1.0;  // rebuild S before the next step
      // Error left after this update, for a linear contraction of that rate, against the
      // step's own motion h² q̈: the error it leaves in q̈ (β' = O(1/h²) of it) is then
      // relative to the accelerations, as the residual test's is to the forces. Against
      // ‖q‖ (a hub angle of radians) the q̈ error grew as 1/h², and with it the error of
      // the run as the step fell (docs/theory.md §10).
      const double motion = h * h * qdd_.lpNorm<Eigen::Infinity>();
      if (rate / (1.0 - rate) * step <= s_.increment_tolerance * motion) return true;
    }
    previous = step;
  }
  return false;
}

bool GeneralizedAlpha::try_step(ResidualSystem& system, double t, double h, bool end_on_breakpoint,
                                double& residual) {
  q0_ = q_;
  qd0_ = qd_;
  qdd0_ = qdd_;
  a0_ = a_;
  const double t1 = t + h;
  predict(h);
  bool fresh = false;
  // A step that differs from the factorised one only by rounding (k·dt grids)
  // or by less than 0.1 % keeps the matrix: it only slows the contraction.
  if (s_.jacobian_update != JacobianUpdate::when_slow || !(std::abs(h - h_factored_) <= 1e-3 * h)) {
    factorize(system, t1, h);
    fresh = true;
  }
  bool ok = iterate(system, t1, h, end_on_breakpoint, residual);
  if (!ok && !fresh) {  // retry once from the predictor with a new matrix
    predict(h);
    factorize(system, t1, h);
    ok = iterate(system, t1, h, end_on_breakpoint, residual);
  }
  if (!ok) {  // back to the start of the step
    q_ = q0_;
    qd_ = qd0_;
    qdd_ = qdd0_;
    a_ = a0_;
  }
  return ok;
}

void GeneralizedAlpha::step(ResidualSystem& system, double t, double h, bool end_on_breakpoint) {
  double residual = 0.0;
  if (try_step(system, t, h, end_on_breakpoint, residual)) {
    ++steps_;
    return;
  }
  start_q_ = q_;
  start_qd_ = qd_;
  start_qdd_ = qdd_;
  start_a_ = a_;
  // Newton's basin is smaller than the step (fast rotation, a sharp nonlinearity):
  // the same interval in 2, 4, … equal steps, the last one ending on t + h.
  for (int halvings = 1; halvings <= s_.max_halvings; ++halvings) {
    const int parts = 1 << halvings;
    const double sub = h / parts;
    bool ok = true;
    for (int j = 0; j < parts && ok; ++j) {
      const double ta = t + j * sub, tb = j + 1 == parts ? t + h : t + (j + 1) * sub;
      ok = try_step(system, ta, tb - ta, end_on_breakpoint && j + 1 == parts, residual);
    }
    if (ok) {
      ++steps_;
      ++split_steps_;
      return;
    }
    // A part failed (the parts before it succeeded): back to the step's start.
    q_ = start_q_;
    qd_ = start_qd_;
    qdd_ = start_qdd_;
    a_ = start_a_;
  }
  std::ostringstream m;
  m.precision(6);
  m << "generalized_alpha: the Newton iterations did not converge in the step from t = " << t << " s to t = "
    << t + h << " s (dt = " << h << " s, also split in up to " << (1 << s_.max_halvings)
    << " parts): residual |r| = " << residual << " after " << s_.max_iterations
    << " iterations at most (tolerance " << s_.tolerance
    << " relative to the size of the terms of the equations). Try a smaller dt or a lower rho_inf; check that "
       "the torques (e.g. the gains of a controller) are not stiffer than the step can follow";
  throw std::domain_error(m.str());
}

}  // namespace flexarm
