// Inverse kinematics of the rigid arm; see inverse_kinematics.hpp.
#include "flexarm/inverse_kinematics.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "flexarm/validation.hpp"

namespace flexarm {
namespace {

std::string point_text(const Eigen::Vector2d& p) {
  return "(" + detail::format_value(p.x()) + ", " + detail::format_value(p.y()) + ")";
}

void check_lengths(const Eigen::Ref<const Eigen::VectorXd>& lengths) {
  if (lengths.size() < 1) invalid("lengths", "an empty vector", "one link length per link");
  for (Eigen::Index i = 0; i < lengths.size(); ++i)
    require_positive("lengths[" + std::to_string(i) + "]", lengths[i]);
}

void check_point(const std::string& name, const Eigen::Vector2d& p) {
  require_finite(name + "[0]", p.x());
  require_finite(name + "[1]", p.y());
}

// cos θ_1 of the two-link arm for a target at distance r, after the reach check.
double elbow_cosine(double l0, double l1, const Eigen::Vector2d& target) {
  require_positive("l0", l0);
  require_positive("l1", l1);
  check_point("target", target);
  const double r = target.norm(), outer = l0 + l1, inner = std::abs(l0 - l1);
  const double tol = 1e-12 * outer;
  if (r > outer + tol || r < inner - tol)
    invalid("target", point_text(target),
            "a point the two-link arm can reach: distance from the base " + detail::format_value(r) +
                " m must lie between |l0 - l1| = " + detail::format_value(inner) + " m and l0 + l1 = " +
                detail::format_value(outer) + " m");
  const double c = (r * r - l0 * l0 - l1 * l1) / (2.0 * l0 * l1);
  return std::clamp(c, -1.0, 1.0);
}

}  // namespace

Elbow elbow_from_name(const std::string& name) {
  if (name == "up") return Elbow::up;
  if (name == "down") return Elbow::down;
  invalid("elbow", "'" + name + "'", "'up' or 'down'");
}

Eigen::Vector2d rigid_end_effector(const Eigen::Ref<const Eigen::VectorXd>& lengths,
                                   const Eigen::Ref<const Eigen::VectorXd>& theta) {
  check_lengths(lengths);
  require_vector("theta", theta, lengths.size());
  Eigen::Vector2d p = Eigen::Vector2d::Zero();
  double a = 0.0;
  for (Eigen::Index i = 0; i < lengths.size(); ++i) {
    a += theta[i];
    p += lengths[i] * Eigen::Vector2d(std::cos(a), std::sin(a));
  }
  return p;
}

Eigen::Matrix2Xd rigid_jacobian(const Eigen::Ref<const Eigen::VectorXd>& lengths,
                                const Eigen::Ref<const Eigen::VectorXd>& theta) {
  check_lengths(lengths);
  require_vector("theta", theta, lengths.size());
  const Eigen::Index n = lengths.size();
  // Column i: θ_i turns everything beyond joint i; ∂p/∂θ_i = S (p − r_i).
  Eigen::Matrix2Xd J = Eigen::Matrix2Xd::Zero(2, n);
  double a = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    a += theta[i];
    const Eigen::Vector2d seg = lengths[i] * Eigen::Vector2d(std::cos(a), std::sin(a));
    for (Eigen::Index k = 0; k <= i; ++k) J.col(k) += Eigen::Vector2d(-seg.y(), seg.x());
  }
  return J;
}

Eigen::Vector2d two_link_ik(double l0, double l1, const Eigen::Vector2d& target, Elbow elbow) {
  const double c = elbow_cosine(l0, l1, target);
  const double t1 = (elbow == Elbow::down ? 1.0 : -1.0) * std::acos(c);
  const double t0 = std::atan2(target.y(), target.x()) - std::atan2(l1 * std::sin(t1), l0 + l1 * std::cos(t1));
  // Wrap θ_0 into (−π, π].
  return {std::remainder(t0, 2.0 * M_PI), t1};
}

JointMotion two_link_ik_motion(double l0, double l1, const Eigen::Vector2d& position,
                               const Eigen::Vector2d& velocity, const Eigen::Vector2d& acceleration,
                               Elbow elbow) {
  check_point("velocity", velocity);
  check_point("acceleration", acceleration);
  const Eigen::Vector2d theta = two_link_ik(l0, l1, position, elbow);
  // Singular within the reach tolerance of two_link_ik (|sin θ_1| <~ 1.4e-6).
  if (1.0 - std::abs(std::cos(theta[1])) <= 1e-12)
    invalid("position", point_text(position),
            "a point strictly inside the reach of the two-link arm: there the arm is " +
                std::string(std::cos(theta[1]) > 0 ? "fully stretched" : "folded") +
                ", its Jacobian is singular and the joint rates of a general path are unbounded; "
                "keep the path at least a little inside the reach (e.g. 1 mm)");
  const double a0 = theta[0], a1 = theta[0] + theta[1];
  const double c0 = std::cos(a0), sn0 = std::sin(a0), c01 = std::cos(a1), sn01 = std::sin(a1);
  Eigen::Matrix2d J;
  J << -l0 * sn0 - l1 * sn01, -l1 * sn01, l0 * c0 + l1 * c01, l1 * c01;
  const Eigen::Vector2d thd = J.partialPivLu().solve(velocity);
  // p̈ = J θ̈ + J̇ θ̇ with J̇ θ̇ = −l0 α̇_0² e_0 − l1 α̇_1² e_1 (centripetal terms).
  const double w0 = thd[0], w1 = thd[0] + thd[1];
  const Eigen::Vector2d jdot_thd = -l0 * w0 * w0 * Eigen::Vector2d(c0, sn0) - l1 * w1 * w1 * Eigen::Vector2d(c01, sn01);
  const Eigen::Vector2d thdd = J.partialPivLu().solve(acceleration - jdot_thd);
  return {Eigen::VectorXd(theta), Eigen::VectorXd(thd), Eigen::VectorXd(thdd)};
}

DlsResult dls_ik(const Eigen::Ref<const Eigen::VectorXd>& lengths, const Eigen::Vector2d& target,
                 const Eigen::Ref<const Eigen::VectorXd>& initial, const DlsOptions& options) {
  check_lengths(lengths);
  check_point("target", target);
  require_vector("initial", initial, lengths.size());
  require_positive("damping", options.damping);
  require_positive("tolerance", options.tolerance);
  require_count("max_iterations", options.max_iterations, 1, 100000000);
  const double reach = lengths.sum();
  if (target.norm() > reach * (1.0 + 1e-12))
    invalid("target", point_text(target),
            "a point within the reach of the arm: distance from the base " + detail::format_value(target.norm()) +
                " m exceeds the sum of the link lengths " + detail::format_value(reach) + " m");
  DlsResult res;
  res.theta = initial;
  Eigen::Vector2d e = target - rigid_end_effector(lengths, res.theta);
  double err = e.norm();
  // Levenberg–Marquardt: λ shrinks after a successful step, grows after a
  // failed one, never below options.damping (so that steps stay bounded).
  double lambda = options.damping;
  int it = 0;
  for (; it < options.max_iterations && err > options.tolerance; ++it) {
    const Eigen::Matrix2Xd J = rigid_jacobian(lengths, res.theta);
    Eigen::Matrix2d A = J * J.transpose();
    A.diagonal().array() += lambda * lambda;
    const Eigen::VectorXd step = J.transpose() * A.ldlt().solve(e);
    const Eigen::VectorXd trial = res.theta + step;
    const Eigen::Vector2d e_trial = target - rigid_end_effector(lengths, trial);
    if (e_trial.norm() < err) {
      res.theta = trial;
      e = e_trial;
      err = e_trial.norm();
      lambda = std::max(options.damping, 0.5 * lambda);
    } else {
      lambda *= 4.0;
    }
  }
  // Then to round-off: the residual of a tolerance stop lies anywhere in
  // [0, tolerance] and jumps from one target to the next, noise that the second
  // derivative of a spline through a path's solutions amplifies by 1/dt² (a
  // 3-link path's acceleration error grew from 2.9e-6 to 2.4e-5 m/s² as dt fell
  // from 4 to 1 ms). Near a solution each step divides the residual by about
  // σ_min²/λ², so two or three more steps reach it; they stop at the first that
  // does not reduce the residual.
  if (err <= options.tolerance) {
    for (int polish = 0; polish < 4 && err > 0.0; ++polish, ++it) {
      const Eigen::Matrix2Xd J = rigid_jacobian(lengths, res.theta);
      Eigen::Matrix2d A = J * J.transpose();
      A.diagonal().array() += options.damping * options.damping;
      const Eigen::VectorXd trial = res.theta + J.transpose() * A.ldlt().solve(e);
      const Eigen::Vector2d e_trial = target - rigid_end_effector(lengths, trial);
      if (!(e_trial.norm() < err)) break;
      res.theta = trial;
      e = e_trial;
      err = e_trial.norm();
    }
  }
  res.iterations = it;
  res.residual = err;
  if (!(err <= options.tolerance))
    throw std::runtime_error("dls_ik did not converge to target " + point_text(target) + ": residual " +
                             detail::format_value(err) + " m after " + std::to_string(it) +
                             " iterations (tolerance " + detail::format_value(options.tolerance) +
                             " m); the target may be unreachable (inside the inner reach) or near a "
                             "singularity: try another initial guess, more max_iterations or a larger tolerance");
  for (Eigen::Index i = 0; i < res.theta.size(); ++i) res.theta[i] = std::remainder(res.theta[i], 2.0 * M_PI);
  return res;
}

}  // namespace flexarm
