// Natural frequencies of the assembled arm and linearisation (MODEL.md §5 end).
#pragma once

#include <Eigen/Core>
#include <utility>

#include "flexarm/arm.hpp"

namespace flexarm {

enum class Joints { locked, free };

// Natural frequencies [Hz] at configuration q from M(q) and K, without damping
// or gravity stiffness. locked: M_δδ, K_δδ (Σ m_i values); free: full M and K
// with the n zero roots of the joints dropped (Σ m_i values). Ascending.
Eigen::VectorXd natural_frequencies(const Arm& arm, const Eigen::Ref<const Eigen::VectorXd>& q,
                                    Joints joints);

// Mode shapes in q of the natural frequencies above (columns, M-normalised).
std::pair<Eigen::VectorXd, Eigen::MatrixXd> natural_modes(const Arm& arm,
                                                          const Eigen::Ref<const Eigen::VectorXd>& q,
                                                          Joints joints);

// First-order system ẋ = A x + B u in x = (q − q0, q̇), u = τ − τ0 about the
// state (q0, q̇ = 0) with torque τ0 (n entries). At an equilibrium (q̈ = 0 for
// τ0) this is the exact linearisation; A includes D and ∂G/∂q.
std::pair<Eigen::MatrixXd, Eigen::MatrixXd> linearize(const Arm& arm,
                                                      const Eigen::Ref<const Eigen::VectorXd>& q0,
                                                      const Eigen::Ref<const Eigen::VectorXd>& tau0);

}  // namespace flexarm
