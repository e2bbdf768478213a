// Natural frequencies of the assembled arm and linearisation (docs/theory.md §5 end).
#pragma once

#include <Eigen/Core>
#include <utility>

#include "flexarm/arm.hpp"

namespace flexarm {

enum class Joints { locked, free };

// Natural frequencies [Hz] at configuration q from M(q) and K, without damping
// or gravity stiffness. locked: M_δδ, K_δδ (Σ m_i values); free: full M and K
// with the n zero roots of the joints dropped (Σ m_i values). Ascending.
// With elastic joints (docs/theory.md §21) both give Σ m_i + n_e values:
// locked holds each elastic joint's motor (its link angle stays free against
// the joint spring) and each rigid joint's angle; free releases every
// coordinate.
Eigen::VectorXd natural_frequencies(const Arm& arm, const Eigen::Ref<const Eigen::VectorXd>& q,
                                    Joints joints);

// Mode shapes in q of the natural frequencies above (columns, M-normalised).
std::pair<Eigen::VectorXd, Eigen::MatrixXd> natural_modes(const Arm& arm,
                                                          const Eigen::Ref<const Eigen::VectorXd>& q,
                                                          Joints joints);

// First-order system ẋ = A x + B u about the state (q0, q̇0) with torque τ0
// (n entries): x = (q − q0, q̇ − q̇0), u = τ − τ0, A = [[0, I], [∂q̈/∂q,
// ∂q̈/∂q̇]], B = [[0], [M⁻¹ B]] (docs/theory.md §13). Exact at any state (not
// only equilibria): ∂q̈/∂(q, q̇) = −M⁻¹ ∂f/∂(q, q̇) with f the inverse dynamics
// at the state's own q̈, from the exact derivatives (derivatives.hpp). A
// includes D and ∂G/∂q.
std::pair<Eigen::MatrixXd, Eigen::MatrixXd> linearize(const Arm& arm, const Eigen::Ref<const Eigen::VectorXd>& q0,
                                                      const Eigen::Ref<const Eigen::VectorXd>& qd0,
                                                      const Eigen::Ref<const Eigen::VectorXd>& tau0);
// The same about (q0, q̇ = 0).
std::pair<Eigen::MatrixXd, Eigen::MatrixXd> linearize(const Arm& arm,
                                                      const Eigen::Ref<const Eigen::VectorXd>& q0,
                                                      const Eigen::Ref<const Eigen::VectorXd>& tau0);

// Steady state of the arm turning rigidly about joint 0 at `spin` [rad/s]
// with its joint angles held at q's (gravity ignored): the modal coordinates
// of q replaced by their steady deflection, where the modal rows of
// h + K δ vanish, found by Newton from q's deflection (docs/theory.md §13).
// Throws std::domain_error when Newton does not converge (e.g. the linear
// model spun past a bending frequency has no stable steady deflection and
// may have none at all).
Eigen::VectorXd spinning_equilibrium(const Arm& arm, const Eigen::Ref<const Eigen::VectorXd>& q, double spin);

// Natural frequencies [Hz] of the arm spinning at `spin` rad/s about joint 0
// (docs/theory.md §13): linearised about spinning_equilibrium in the turning
// frame, gyroscopic terms included, no damping or gravity. locked: the modal
// coordinates only; free: every coordinate with the torques held, the n
// roots of smallest magnitude dropped (at spin 0, the zero roots of the
// joints). Σ m_i values, ascending; a negative value −s marks a divergent
// mode (a real root pair ±2πs, the linear model spun past a bending
// frequency). spin = 0 gives natural_frequencies(arm, q, joints) exactly.
Eigen::VectorXd natural_frequencies(const Arm& arm, const Eigen::Ref<const Eigen::VectorXd>& q, Joints joints,
                                    double spin);

}  // namespace flexarm
