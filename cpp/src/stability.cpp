// Stability limits of the explicit fixed-step methods (stability.hpp,
// docs/theory.md §11).
#include "flexarm/stability.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>

#include "flexarm/linear_analysis.hpp"
#include "flexarm/state_feedback.hpp"
#include "flexarm/validation.hpp"

namespace flexarm {
namespace {

// Whether the torques feed back the state linearly (a JointPD with gains, a StateFeedback).
bool has_feedback(const JointTorques& torques) {
  if (torques.is_state_feedback()) return true;
  return std::any_of(torques.inputs().begin(), torques.inputs().end(), [](const TorqueInput& in) {
    const auto* p = std::get_if<JointPD>(&in);
    return p && (p->kp > 0.0 || p->kd > 0.0);
  });
}

}  // namespace

// Radius of the region |R(z)| <= 1 along `direction`, from the origin to the
// first exit: a scan in steps of 0.01, then bisection.
double region_radius(Method method, std::complex<double> direction) {
  const auto unstable = [&](double r) { return std::abs(amplification_factor(method, r * direction)) > 1.0 + 1e-12; };
  double lo = 0.0, hi = 0.01;
  while (!unstable(hi) && hi < 20.0) lo = hi, hi += 0.01;
  for (int k = 0; k < 50; ++k) {
    const double mid = 0.5 * (lo + hi);
    (unstable(mid) ? hi : lo) = mid;
  }
  return lo;
}

double rk4_region_radius(std::complex<double> direction) { return region_radius(Method::rk4, direction); }

double step_margin(Method method) {
  if (method == Method::rk4) return rk4_stability_factor / (2.0 * std::sqrt(2.0));
  static const double rk8 = rk8_stability_factor / region_radius(Method::rk8, {0.0, 1.0});
  if (method == Method::rk8) return rk8;
  invalid("method", "'" + method_name(method) + "'", "'rk4' or 'rk8' (an explicit Runge–Kutta method)");
}

double rk4_step_margin() { return step_margin(Method::rk4); }

Eigen::VectorXcd closed_loop_eigenvalues(const Arm& arm, const JointTorques& torques) {
  const int N = arm.dof(), n = arm.n_links();
  Eigen::VectorXd q = Eigen::VectorXd::Zero(N), qd = Eigen::VectorXd::Zero(N), tau = Eigen::VectorXd::Zero(n);
  if (const StateFeedback* fb = torques.state_feedback(); fb && fb->states() == 2 * N) {
    Eigen::VectorXd x(2 * N);
    fb->reference(0.0, x);
    q = x.head(N);
    qd = x.tail(N);
  }
  if (!torques.is_function()) torques.evaluate(0.0, q, qd, tau);
  auto [A, B] = linearize(arm, q, qd, tau);
  Eigen::MatrixXd dq(n, N), dqd(n, N);
  if (torques.gradient(0.0, q, qd, dq, dqd)) {
    Eigen::MatrixXd G(n, 2 * N);
    G << dq, dqd;
    A += B * G;
  }
  return Eigen::EigenSolver<Eigen::MatrixXd>(A, false).eigenvalues();
}

namespace {
// The undamped arm without gravity or feedback: the highest frequency of the
// straight arm, joints free, is exact (and already known).
bool undamped_open_loop(const Arm& arm, const JointTorques& torques) {
  return !has_feedback(torques) && !arm.has_gravity() && !(arm.damping_diagonal().array() > 0.0).any();
}
}  // namespace

double max_angular_frequency(const Arm& arm, const JointTorques& torques) {
  if (undamped_open_loop(arm, torques)) return arm.max_angular_frequency();
  return closed_loop_eigenvalues(arm, torques).cwiseAbs().maxCoeff();
}

double stable_step(const Arm& arm, const JointTorques& torques, Method method) {
  const double inf = std::numeric_limits<double>::infinity();
  if (!is_explicit_fixed_step(method)) return inf;
  if (undamped_open_loop(arm, torques)) return stable_step_limit(method, arm.max_angular_frequency());
  const Eigen::VectorXcd ev = closed_loop_eigenvalues(arm, torques);
  if (method == Method::semi_implicit_euler) return stable_step_limit(method, ev.cwiseAbs().maxCoeff());
  const double scale = std::max(1.0, ev.cwiseAbs().maxCoeff());
  double h = inf;
  for (Eigen::Index i = 0; i < ev.size(); ++i) {
    // Right half-plane: by the imaginary part (see stability.hpp).
    const std::complex<double> lambda(std::min(ev[i].real(), 0.0), ev[i].imag());
    const double r = std::abs(lambda);
    if (r > 1e-9 * scale) h = std::min(h, region_radius(method, lambda / r) / r);
  }
  return step_margin(method) * h;
}

}  // namespace flexarm
