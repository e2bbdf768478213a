// Derivatives of the equations of motion (docs/theory.md §14):
//   f(q, q̇, q̈) = M(q) q̈ + h(q, q̇) + K q + D q̇ + G(q)   (the inverse dynamics)
// and of the forward dynamics q̈(q, q̇, τ), for both the linear and the
// geometrically stiffened model. Exact to round-off: the recursive pass of
// the equations (templated on its scalar type) is differentiated
// analytically, never by differences.
#pragma once

#include <Eigen/Core>

#include "flexarm/arm.hpp"
#include "flexarm/workspace.hpp"

namespace flexarm {

using VectorRef = Eigen::Ref<const Eigen::VectorXd>;

// ∂f/∂q and ∂f/∂q̇ (N × N each) at (q, q̇, q̈); ∂f/∂q̈ is M(q).
void inverse_dynamics_derivatives(const Arm& arm, Workspace& ws, const VectorRef& q, const VectorRef& qd,
                                  const VectorRef& qdd, Eigen::Ref<Eigen::MatrixXd> df_dq,
                                  Eigen::Ref<Eigen::MatrixXd> df_dqd);

}  // namespace flexarm
