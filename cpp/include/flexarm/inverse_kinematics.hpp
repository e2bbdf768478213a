// Inverse kinematics of the rigid arm (docs/theory.md §3 with every δ = 0): the
// joint angles that put the end effector at a target. Commanded paths are
// defined on the rigid arm; the flexible arm then deviates from them
// (tracking.hpp).
//
// - Two links: closed form with a choice of elbow, and its first and second
//   time derivatives through the Jacobian (θ̇ = J⁻¹ṗ, θ̈ = J⁻¹(p̈ − J̇θ̇)).
// - n links: damped least squares (Levenberg–Marquardt) iterations
//   Δθ = Jᵀ(J Jᵀ + λ² I)⁻¹ e from a starting guess.
//
// Angles follow docs/theory.md §3: θ_0 from the x-axis, θ_{i+1} relative to link i.
#pragma once

#include <Eigen/Core>
#include <string>

namespace flexarm {

// Elbow solution of the two-link arm. down: θ_1 ≥ 0 (link 1 turns
// counter-clockwise from link 0, so the elbow lies clockwise of the line from
// the base to the target, below it for a target on the +x axis); up: θ_1 ≤ 0.
enum class Elbow { up, down };
// "up" / "down"; std::invalid_argument naming `elbow` otherwise.
Elbow elbow_from_name(const std::string& name);

// End effector of the rigid arm with link lengths `lengths` at joint angles θ.
Eigen::Vector2d rigid_end_effector(const Eigen::Ref<const Eigen::VectorXd>& lengths,
                                   const Eigen::Ref<const Eigen::VectorXd>& theta);
// ∂p/∂θ of the rigid arm (2 × n).
Eigen::Matrix2Xd rigid_jacobian(const Eigen::Ref<const Eigen::VectorXd>& lengths,
                                const Eigen::Ref<const Eigen::VectorXd>& theta);

// Joint angles (θ_0, θ_1) of the two-link arm reaching `target`. Throws
// std::invalid_argument naming the target when it lies outside the annulus
// |l_0 − l_1| ≤ |target| ≤ l_0 + l_1 (with a relative tolerance of 1e-12).
Eigen::Vector2d two_link_ik(double l0, double l1, const Eigen::Vector2d& target, Elbow elbow);

struct JointMotion {
  Eigen::VectorXd position, velocity, acceleration;  // θ, θ̇, θ̈ (n entries)
};
// θ, θ̇, θ̈ of the two-link arm for an end-effector position, velocity and
// acceleration. Throws std::invalid_argument when the target is out of reach
// or the arm is at a singular configuration (stretched or folded, where
// 1 − |cos θ_1| <= 1e-12): there the joint rates of a general path are unbounded.
JointMotion two_link_ik_motion(double l0, double l1, const Eigen::Vector2d& position,
                               const Eigen::Vector2d& velocity, const Eigen::Vector2d& acceleration,
                               Elbow elbow);

struct DlsOptions {
  double damping = 1e-3;      // λ [m]: regularises J Jᵀ near singularities
  double tolerance = 1e-12;   // converged when |p(θ) − target| <= tolerance [m]; then polished to round-off
  int max_iterations = 500;
};
struct DlsResult {
  Eigen::VectorXd theta;
  double residual = 0.0;  // |p(θ) − target| [m]
  int iterations = 0;
};
// Damped-least-squares IK of the rigid n-link arm from `initial`; once within
// the tolerance, up to four more steps while they reduce the residual, so that
// the solutions along a path are smooth to round-off, not to the tolerance. Throws
// std::invalid_argument when the target is beyond the reach Σ l_i and
// std::runtime_error (with the residual reached) when it does not converge
// within max_iterations.
DlsResult dls_ik(const Eigen::Ref<const Eigen::VectorXd>& lengths, const Eigen::Vector2d& target,
                 const Eigen::Ref<const Eigen::VectorXd>& initial, const DlsOptions& options = {});

}  // namespace flexarm
