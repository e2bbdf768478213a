// Prescribed joint motion θ(t), θ̇(t), θ̈(t) for flexible inverse dynamics
// (tracking.hpp).
//
// One representation covers every case: piecewise Hermite polynomials through
// knots t_0 < … < t_K, each knot carrying θ and θ̇ (cubic) or θ, θ̇ and θ̈
// (quintic, nonic). Then
// - a rest-to-rest move is two knots with θ̇ = θ̈ = 0: the cubic profile
//   θ_0 + Δ(3s² − 2s³) or the quintic θ_0 + Δ(10s³ − 15s⁴ + 6s⁵), s = t/T,
//   or the nonic θ_0 + Δ s⁵(126 − 420s + 540s² − 315s³ + 70s⁴);
// - nonic pieces (degree 9) also have θ⃛ = θ⁗ = 0 at every knot, so the motion
//   is C⁴: what inverse dynamics through elastic joints needs (tracking.hpp,
//   docs/theory.md §21.7);
// - via points that the arm passes at rest are knots with θ̇ = θ̈ = 0;
// - a sampled motion (times, θ, θ̇, θ̈ from inverse kinematics of a task-space
//   path) is the quintic interpolant of its samples: C² and exact at every
//   sample.
//
// Exactness at the evaluation times (the design choice): track() with step dt
// evaluates the motion at the RK4 stage times t_k, t_k + dt/2, t_k + dt. A
// task-space path sampled on the grid of spacing dt/2 (what the Python
// helpers do) is therefore used exactly where it is evaluated — θ, θ̇, θ̈ are
// the IK of the path at those instants, not interpolated — and between
// samples the quintic interpolant is only needed for evaluations at other
// times (plots), where its error is O(dt⁶) for a smooth path.
//
// Cubic pieces have jumps of θ̈ at their knots: those knots are
// breakpoints(), where track() splits its steps and takes left limits. A
// knot time given twice (an interior pair, never three) is a jump of any
// interpolation: the first row holds the left limit, the second the right
// one (a task path's corners of acceleration, joint_trajectory_from_path);
// it is a breakpoint too.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace flexarm {

enum class Interpolation { cubic, quintic, nonic };
// "cubic" / "quintic" / "nonic"; std::invalid_argument naming `name` otherwise.
Interpolation interpolation_from_name(const std::string& name);
std::string interpolation_name(Interpolation interpolation);

class JointTrajectory {
 public:
  using Matrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  // Knots: times (K ≥ 2, increasing, finite; an interior time may be given
  // twice, a jump: left limit, then right limit), positions and
  // velocities K × n, accelerations K × n for quintic and nonic (ignored, may
  // be empty, for cubic). Throws std::invalid_argument naming the argument.
  JointTrajectory(Eigen::VectorXd times, Matrix positions, Matrix velocities, Matrix accelerations,
                  Interpolation interpolation);

  // Rest-to-rest move from `start` to `end` (n entries each) over `duration`
  // [s] starting at `start_time`.
  static JointTrajectory rest_to_rest(const Eigen::Ref<const Eigen::VectorXd>& start,
                                      const Eigen::Ref<const Eigen::VectorXd>& end, double duration,
                                      Interpolation profile = Interpolation::quintic, double start_time = 0.0);
  // Through `points` (K × n) at `times` (K), at rest at every point.
  static JointTrajectory via_points(Eigen::VectorXd times, Matrix points,
                                    Interpolation profile = Interpolation::quintic);

  int joints() const { return static_cast<int>(positions_.cols()); }
  int knots() const { return static_cast<int>(times_.size()); }
  double start_time() const { return times_[0]; }
  double end_time() const { return times_[times_.size() - 1]; }
  Interpolation interpolation() const { return interpolation_; }
  // Highest derivative that is continuous everywhere on [start, end]: 1
  // (cubic: θ̈ jumps at interior knots), 2 (quintic), 4 (nonic).
  int continuity() const;
  const Eigen::VectorXd& times() const { return times_; }
  const Matrix& positions() const { return positions_; }
  const Matrix& velocities() const { return velocities_; }
  const Matrix& accelerations() const { return accelerations_; }
  // Interior knots where θ̈ may jump: every one of cubic pieces, and the
  // repeated knot times of any interpolation.
  std::vector<double> breakpoints() const;

  // θ, θ̇, θ̈ at t (outputs of n entries, preallocated; no allocation).
  // left_limit: at a knot, take the piece that ends there. Throws
  // std::invalid_argument when t is outside [start_time, end_time] by more
  // than 1e-12 of the duration.
  void evaluate(double t, Eigen::Ref<Eigen::VectorXd> theta, Eigen::Ref<Eigen::VectorXd> theta_dot,
                Eigen::Ref<Eigen::VectorXd> theta_ddot, bool left_limit = false) const;
  // θ, θ̇, θ̈ of one joint (0 <= joint < joints(), unchecked) at any t, held
  // outside the knots: the first (last) position with θ̇ = θ̈ = 0 before the
  // start (after the end). Used as a reference signal; no allocation.
  void evaluate_joint(double t, int joint, double& theta, double& theta_dot, double& theta_ddot) const;

 private:
  Eigen::VectorXd times_;
  Matrix positions_, velocities_, accelerations_;
  Interpolation interpolation_;
  // Index of the piece [times_[k], times_[k+1]] holding t (clamped).
  Eigen::Index piece(double t, bool left_limit) const;
  void evaluate_piece(Eigen::Index k, double t, Eigen::Index joint, double& p, double& v, double& a) const;
};

}  // namespace flexarm
