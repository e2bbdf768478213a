// A box-constrained convex QP, exactly:
//   min ½ uᵀ H u + gᵀ u  subject to  lb ≤ u ≤ ub   (H symmetric positive definite)
// by the primal–dual active-set method of Hintermüller, Ito and Kunisch
// (SIAM J. Optim. 13, 2002): guess the variables at their bounds, solve the
// rest exactly (Cholesky of the free block), update the sets from u − μ/diag(H)
// (μ = H u + g the gradient) until they repeat, which is the exact KKT point.
// Warm-started from a previous set (e.g. an NMPC's previous sample), it
// usually settles in one or two iterations. Used by the NMPC
// (docs/optimal_control.md) for its condensed QP.
#pragma once

#include <Eigen/Core>

namespace flexarm {

struct BoxQPResult {
  Eigen::VectorXd u;       // the solution (empty when not converged)
  Eigen::VectorXi active;  // −1 at the lower bound, +1 at the upper, 0 free (empty when not converged)
  int iterations = 0;
  // false: the sets did not settle in max_iter iterations, or a free block
  // was not positive definite (H not positive definite).
  bool converged = false;
};

// active: the first guess of the sets (empty: all free); a guess of another
// length is ignored. Inputs are checked (sizes, finiteness, lb ≤ ub;
// infinite bounds allowed) with std::invalid_argument naming the argument.
BoxQPResult box_qp(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& g,
                   const Eigen::Ref<const Eigen::VectorXd>& lb, const Eigen::Ref<const Eigen::VectorXd>& ub,
                   const Eigen::Ref<const Eigen::VectorXi>& active = Eigen::VectorXi(), int max_iter = 50);

}  // namespace flexarm
