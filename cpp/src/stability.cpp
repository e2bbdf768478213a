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

// Radius of RK4's stability region |1 + z + z²/2 + z³/6 + z⁴/24| <= 1 along
// the direction of z in the closed left half-plane (2√2 on the imaginary axis,
// 2.785 on the negative real axis, about 2.62 at 120°).
double rk4_region_radius(std::complex<double> direction) {
  const auto unstable = [&](double r) {
    const std::complex<double> z = r * direction;
    return std::abs(1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)))) > 1.0 + 1e-12;
  };
  double lo = 0.0, hi = 0.01;
  while (!unstable(hi) && hi < 10.0) lo = hi, hi += 0.01;
  for (int k = 0; k < 50; ++k) {
    const double mid = 0.5 * (lo + hi);
    (unstable(mid) ? hi : lo) = mid;
  }
  return lo;
}

double rk4_step_margin() { return rk4_stability_factor / (2.0 * std::sqrt(2.0)); }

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
  if (method == Method::dopri5 || method == Method::generalized_alpha || method == Method::exponential_rosenbrock)
    return inf;
  if (undamped_open_loop(arm, torques)) return stable_step_limit(method, arm.max_angular_frequency());
  const Eigen::VectorXcd ev = closed_loop_eigenvalues(arm, torques);
  if (method == Method::semi_implicit_euler) return stable_step_limit(method, ev.cwiseAbs().maxCoeff());
  const double scale = std::max(1.0, ev.cwiseAbs().maxCoeff());
  double h = inf;
  for (Eigen::Index i = 0; i < ev.size(); ++i) {
    // Right half-plane: by the imaginary part (see stability.hpp).
    const std::complex<double> lambda(std::min(ev[i].real(), 0.0), ev[i].imag());
    const double r = std::abs(lambda);
    if (r > 1e-9 * scale) h = std::min(h, rk4_region_radius(lambda / r) / r);
  }
  return rk4_step_margin() * h;
}

}  // namespace flexarm
