#include "flexarm/derivatives.hpp"

#include <complex>

#include "flexarm/validation.hpp"
#include "recursive_pass.hpp"

namespace flexarm {

// Complex-step differentiation of the recursive pass: f(x + i h e_k) has
// imaginary part h ∂f/∂x_k + O(h³) with no subtractive cancellation, so with
// h = 1e-30 the derivative is exact to round-off.
void inverse_dynamics_derivatives(const Arm& arm, Workspace& ws, const VectorRef& q, const VectorRef& qd,
                                  const VectorRef& qdd, Eigen::Ref<Eigen::MatrixXd> df_dq,
                                  Eigen::Ref<Eigen::MatrixXd> df_dqd) {
  const int N = arm.dof();
  require_vector("q", q, N);
  require_vector("qd", qd, N);
  require_vector("qdd", qdd, N);
  if (ws.dof() != N) invalid("workspace", "a workspace of another arm", "Workspace(arm) of this arm");
  using C = std::complex<double>;
  constexpr double h = 1e-30;
  std::vector<C> x(N), xd(N), xdd(N), out(N);
  detail::PassResult<C> res;
  for (int k = 0; k < N; ++k) {
    x[k] = q[k];
    xd[k] = qd[k];
    xdd[k] = qdd[k];
  }
  const auto& K = arm.stiffness_diagonal();
  const auto& D = arm.damping_diagonal();
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<C>& seed = pass == 0 ? x : xd;
    Eigen::Ref<Eigen::MatrixXd> J = pass == 0 ? df_dq : df_dqd;
    for (int k = 0; k < N; ++k) {
      seed[k] += C(0.0, h);
      detail::recursive_pass(arm, res, x.data(), xd.data(), xdd.data(), true, out.data());
      seed[k] -= C(0.0, h);
      for (int r = 0; r < N; ++r) J(r, k) = out[r].imag() / h;
      J(k, k) += pass == 0 ? K[k] : D[k];
    }
  }
}

}  // namespace flexarm
