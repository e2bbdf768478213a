// Piecewise Hermite joint trajectories; see joint_trajectory.hpp.
#include "flexarm/joint_trajectory.hpp"

#include <algorithm>
#include <cmath>

#include "flexarm/validation.hpp"

namespace flexarm {

Interpolation interpolation_from_name(const std::string& name) {
  if (name == "cubic") return Interpolation::cubic;
  if (name == "quintic") return Interpolation::quintic;
  if (name == "nonic") return Interpolation::nonic;
  invalid("profile", "'" + name + "'", "'cubic', 'quintic' or 'nonic' (C⁴, for elastic joints)");
}

std::string interpolation_name(Interpolation interpolation) {
  switch (interpolation) {
    case Interpolation::cubic: return "cubic";
    case Interpolation::quintic: return "quintic";
    case Interpolation::nonic: return "nonic";
  }
  return "quintic";
}

int JointTrajectory::continuity() const {
  switch (interpolation_) {
    case Interpolation::cubic: return 1;
    case Interpolation::quintic: return 2;
    case Interpolation::nonic: return 4;
  }
  return 1;
}

namespace {
void check_matrix(const std::string& name, const JointTrajectory::Matrix& m, Eigen::Index rows, Eigen::Index cols) {
  if (m.rows() != rows || m.cols() != cols)
    invalid(name, "an array of shape (" + std::to_string(m.rows()) + ", " + std::to_string(m.cols()) + ")",
            "shape (" + std::to_string(rows) + ", " + std::to_string(cols) + "): one row per knot time, one column per joint");
  for (Eigen::Index i = 0; i < rows; ++i)
    for (Eigen::Index j = 0; j < cols; ++j)
      if (!std::isfinite(m(i, j)))
        invalid(name + "[" + std::to_string(i) + ", " + std::to_string(j) + "]", detail::format_value(m(i, j)),
                "a finite number");
}
}  // namespace

JointTrajectory::JointTrajectory(Eigen::VectorXd times, Matrix positions, Matrix velocities, Matrix accelerations,
                                 Interpolation interpolation)
    : times_(std::move(times)),
      positions_(std::move(positions)),
      velocities_(std::move(velocities)),
      accelerations_(std::move(accelerations)),
      interpolation_(interpolation) {
  const Eigen::Index K = times_.size();
  if (K < 2) invalid("times", "a vector of length " + std::to_string(K), "at least two knot times");
  for (Eigen::Index k = 0; k < K; ++k) {
    require_finite("times[" + std::to_string(k) + "]", times_[k]);
    if (k == 0 || times_[k] > times_[k - 1]) continue;
    // A repeated interior time is a jump (left, then right limit): once, with a piece on either side.
    const bool pair = times_[k] == times_[k - 1] && k >= 2 && k + 1 < K && times_[k - 1] > times_[k - 2];
    if (!pair)
      invalid("times[" + std::to_string(k) + "]", detail::format_value(times_[k]),
              "increasing times: a value greater than times[" + std::to_string(k - 1) + "] = " +
                  detail::format_value(times_[k - 1]) +
                  " (sort them; an interior time may be repeated once, for a jump: left limit, then right)");
  }
  const Eigen::Index n = positions_.cols();
  if (n < 1) invalid("positions", "an array with no columns", "one column per joint");
  check_matrix("positions", positions_, K, n);
  check_matrix("velocities", velocities_, K, n);
  if (interpolation_ != Interpolation::cubic)
    check_matrix("accelerations", accelerations_, K, n);
  else
    accelerations_ = Matrix::Zero(K, n);  // unused by cubic pieces
}

JointTrajectory JointTrajectory::rest_to_rest(const Eigen::Ref<const Eigen::VectorXd>& start,
                                              const Eigen::Ref<const Eigen::VectorXd>& end, double duration,
                                              Interpolation profile, double start_time) {
  require_vector("start", start, start.size());
  require_vector("end", end, start.size());
  require_positive("duration", duration);
  require_finite("start_time", start_time);
  const Eigen::Index n = start.size();
  Matrix p(2, n);
  p.row(0) = start.transpose();
  p.row(1) = end.transpose();
  return JointTrajectory(Eigen::Vector2d(start_time, start_time + duration), p, Matrix::Zero(2, n),
                         Matrix::Zero(2, n), profile);
}

JointTrajectory JointTrajectory::via_points(Eigen::VectorXd times, Matrix points, Interpolation profile) {
  const Eigen::Index K = points.rows(), n = points.cols();
  return JointTrajectory(std::move(times), std::move(points), Matrix::Zero(K, n), Matrix::Zero(K, n), profile);
}

std::vector<double> JointTrajectory::breakpoints() const {
  std::vector<double> b;
  for (Eigen::Index k = 1; k + 1 < times_.size(); ++k) {
    const bool repeated = times_[k] == times_[k + 1];
    if (repeated || (interpolation_ == Interpolation::cubic && times_[k] != times_[k - 1])) b.push_back(times_[k]);
  }
  return b;
}

void JointTrajectory::evaluate(double t, Eigen::Ref<Eigen::VectorXd> theta, Eigen::Ref<Eigen::VectorXd> theta_dot,
                               Eigen::Ref<Eigen::VectorXd> theta_ddot, bool left_limit) const {
  const Eigen::Index K = times_.size();
  const double t0 = times_[0], t1 = times_[K - 1], slack = 1e-12 * (t1 - t0);
  if (!(t >= t0 - slack && t <= t1 + slack))
    invalid("t", detail::format_value(t),
            "a time within the trajectory, from " + detail::format_value(t0) + " to " + detail::format_value(t1) + " s");
  const Eigen::Index n = positions_.cols();
  if (theta.size() != n || theta_dot.size() != n || theta_ddot.size() != n)
    invalid("theta", "outputs of length " + std::to_string(theta.size()), "length " + std::to_string(n) + " (joints)");
  t = std::clamp(t, t0, t1);
  const Eigen::Index k = piece(t, left_limit);
  for (Eigen::Index j = 0; j < n; ++j) evaluate_piece(k, t, j, theta[j], theta_dot[j], theta_ddot[j]);
}

void JointTrajectory::evaluate_joint(double t, int joint, double& theta, double& theta_dot,
                                     double& theta_ddot) const {
  const Eigen::Index K = times_.size();
  if (t <= times_[0] || t >= times_[K - 1]) {
    theta = positions_(t <= times_[0] ? 0 : K - 1, joint);
    theta_dot = 0.0;
    theta_ddot = 0.0;
    // Inside the first instant of the motion the piece itself applies.
    if (t == times_[0]) evaluate_piece(0, t, joint, theta, theta_dot, theta_ddot);
    return;
  }
  evaluate_piece(piece(t, false), t, joint, theta, theta_dot, theta_ddot);
}

Eigen::Index JointTrajectory::piece(double t, bool left_limit) const {
  // Piece [times_[k], times_[k+1]] holding t; at a knot, the one starting
  // there unless left_limit (or t is the last knot). At a repeated time the
  // empty piece between the pair is never chosen: upper_bound passes both,
  // lower_bound stops at the first.
  const Eigen::Index K = times_.size();
  const double* begin = times_.data();
  const double* end = begin + K;
  Eigen::Index k = left_limit ? (std::lower_bound(begin, end, t) - begin) - 1 : (std::upper_bound(begin, end, t) - begin) - 1;
  return std::clamp<Eigen::Index>(k, 0, K - 2);
}

void JointTrajectory::evaluate_piece(Eigen::Index k, double t, Eigen::Index j, double& theta, double& theta_dot,
                                     double& theta_ddot) const {
  const double h = times_[k + 1] - times_[k];
  const double s = (t - times_[k]) / h;
  const double s2 = s * s, s3 = s2 * s;
  const double p0 = positions_(k, j), p1 = positions_(k + 1, j);
  const double v0 = h * velocities_(k, j), v1 = h * velocities_(k + 1, j);
  const double dp = p1 - p0;
  double p, dps, ddps;  // value and derivatives in s
  if (interpolation_ == Interpolation::cubic) {
    const double c2 = 3.0 * dp - 2.0 * v0 - v1, c3 = -2.0 * dp + v0 + v1;
    p = p0 + v0 * s + c2 * s2 + c3 * s3;
    dps = v0 + 2.0 * c2 * s + 3.0 * c3 * s2;
    ddps = 2.0 * c2 + 6.0 * c3 * s;
  } else if (interpolation_ == Interpolation::nonic) {
    // Degree 9 with θ⃛ = θ⁗ = 0 at both knots (coefficients of s⁵ … s⁹).
    const double a0 = h * h * accelerations_(k, j), a1 = h * h * accelerations_(k + 1, j);
    const double c2 = 0.5 * a0;
    const double c5 = 126.0 * dp - 70.0 * v0 - 56.0 * v1 - 17.5 * a0 + 10.5 * a1;
    const double c6 = -420.0 * dp + 224.0 * v0 + 196.0 * v1 + 52.5 * a0 - 38.5 * a1;
    const double c7 = 540.0 * dp - 280.0 * v0 - 260.0 * v1 - 63.0 * a0 + 53.0 * a1;
    const double c8 = -315.0 * dp + 160.0 * v0 + 155.0 * v1 + 35.0 * a0 - 32.5 * a1;
    const double c9 = 70.0 * dp - 35.0 * v0 - 35.0 * v1 - 7.5 * a0 + 7.5 * a1;
    const double hi = c5 + s * (c6 + s * (c7 + s * (c8 + s * c9)));
    const double dhi = 5.0 * c5 + s * (6.0 * c6 + s * (7.0 * c7 + s * (8.0 * c8 + s * 9.0 * c9)));
    const double ddhi = 20.0 * c5 + s * (30.0 * c6 + s * (42.0 * c7 + s * (56.0 * c8 + s * 72.0 * c9)));
    const double s4 = s2 * s2;
    p = p0 + s * (v0 + s * c2) + s4 * s * hi;
    dps = v0 + 2.0 * c2 * s + s4 * dhi;
    ddps = 2.0 * c2 + s3 * ddhi;
  } else {
    const double a0 = h * h * accelerations_(k, j), a1 = h * h * accelerations_(k + 1, j);
    const double c2 = 0.5 * a0;
    const double c3 = 10.0 * dp - 6.0 * v0 - 4.0 * v1 - 1.5 * a0 + 0.5 * a1;
    const double c4 = -15.0 * dp + 8.0 * v0 + 7.0 * v1 + 1.5 * a0 - a1;
    const double c5 = 6.0 * dp - 3.0 * v0 - 3.0 * v1 - 0.5 * a0 + 0.5 * a1;
    p = p0 + s * (v0 + s * (c2 + s * (c3 + s * (c4 + s * c5))));
    dps = v0 + s * (2.0 * c2 + s * (3.0 * c3 + s * (4.0 * c4 + s * 5.0 * c5)));
    ddps = 2.0 * c2 + s * (6.0 * c3 + s * (12.0 * c4 + s * 20.0 * c5));
  }
  theta = p;
  theta_dot = dps / h;
  theta_ddot = ddps / (h * h);
}

}  // namespace flexarm
