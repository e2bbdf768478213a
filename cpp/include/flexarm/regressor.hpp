// The regressor form of the equations of motion (docs/theory.md §17): for the
// arm's fixed mode basis,
//     M(q) q̈ + h(q, q̇) + K q + D q̇ + G(q) = Y(q, q̇, q̈) π,
// π = arm.parameters() (parameters.hpp), and the energies
//     T(q, q̇) = t(q, q̇)ᵀ π,   U(q) = u(q)ᵀ π.
// Y's column k is the templated pass evaluated with the unit parameter vector
// e_k (the equations are linear and homogeneous in π, gravity given), so Y is
// exact: no differences, and Y π equals the inverse dynamics to round-off.
#pragma once

#include <Eigen/Core>

#include "flexarm/arm.hpp"
#include "flexarm/workspace.hpp"

namespace flexarm {

// Y (N × P), P = arm.parameters().size(). Throws std::invalid_argument on bad
// sizes or non-finite input.
void regressor(const Arm& arm, Workspace& ws, const Eigen::Ref<const Eigen::VectorXd>& q,
               const Eigen::Ref<const Eigen::VectorXd>& qd, const Eigen::Ref<const Eigen::VectorXd>& qdd,
               Eigen::Ref<Eigen::MatrixXd> Y);
Eigen::MatrixXd regressor(const Arm& arm, const Eigen::Ref<const Eigen::VectorXd>& q,
                          const Eigen::Ref<const Eigen::VectorXd>& qd, const Eigen::Ref<const Eigen::VectorXd>& qdd);

// The energies as linear functions of π: kinetic (P) and potential (P, elastic
// plus gravity) rows with T = kinetic·π and U = potential·π at (q, q̇).
void energy_regressor(const Arm& arm, Workspace& ws, const Eigen::Ref<const Eigen::VectorXd>& q,
                      const Eigen::Ref<const Eigen::VectorXd>& qd, Eigen::Ref<Eigen::VectorXd> kinetic,
                      Eigen::Ref<Eigen::VectorXd> potential);

}  // namespace flexarm
