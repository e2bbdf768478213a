// Derivatives of the equations of motion (docs/theory.md §14):
//   f(q, q̇, q̈) = M(q) q̈ + h(q, q̇) + K q + D q̇ + G(q)   (the inverse dynamics)
// and of the forward dynamics q̈(q, q̇, τ), for both the linear and the
// geometrically stiffened model; and of one integrator step and of a whole
// rollout x_{k+1} = Φ(x_k, u_k) for trajectory optimisation (iLQR, MPC,
// shooting). Exact to round-off: the recursive pass of the equations
// (templated on its scalar type) is evaluated with dual numbers
// (forward-mode automatic differentiation, several directions per pass),
// never by differences.
//
// Every function checks the sizes and finiteness of its inputs and throws
// std::invalid_argument naming the argument.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "flexarm/arm.hpp"
#include "flexarm/integrators.hpp"
#include "flexarm/workspace.hpp"

namespace flexarm {

using VectorRef = Eigen::Ref<const Eigen::VectorXd>;
using MatrixRef = Eigen::Ref<const Eigen::MatrixXd>;

// Scratch space of the derivative evaluations of one Arm: a Workspace for the
// double evaluations, the dual-number buffers of the recursive pass, the
// Cholesky factor of M and the stage Jacobians of a step. Built once (it
// allocates); afterwards no evaluation allocates. One per thread.
class DerivativeWorkspace {
 public:
  explicit DerivativeWorkspace(const Arm& arm);
  ~DerivativeWorkspace();
  DerivativeWorkspace(DerivativeWorkspace&&) noexcept;
  DerivativeWorkspace& operator=(DerivativeWorkspace&&) noexcept;
  DerivativeWorkspace(const DerivativeWorkspace&) = delete;
  DerivativeWorkspace& operator=(const DerivativeWorkspace&) = delete;

  int dof() const;
  // Whether this workspace was built for an arm of the shape of `arm`.
  bool fits(const Arm& arm) const;
  // Number of derivative directions carried by one dual pass.
  static int directions_per_pass();

  struct Impl;
  Impl& impl() { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

// ∂f/∂q and ∂f/∂q̇ (N × N each) at (q, q̇, q̈); ∂f/∂q̈ is M(q). K and D
// included, gravity included. ceil(2N / directions_per_pass()) dual passes.
void inverse_dynamics_derivatives(const Arm& arm, DerivativeWorkspace& dws, const VectorRef& q,
                                  const VectorRef& qd, const VectorRef& qdd, Eigen::Ref<Eigen::MatrixXd> df_dq,
                                  Eigen::Ref<Eigen::MatrixXd> df_dqd);
// The same with an ordinary Workspace (ws is not used for scratch): builds a
// DerivativeWorkspace for the call, so it allocates; for repeated calls keep
// a DerivativeWorkspace.
void inverse_dynamics_derivatives(const Arm& arm, Workspace& ws, const VectorRef& q, const VectorRef& qd,
                                  const VectorRef& qdd, Eigen::Ref<Eigen::MatrixXd> df_dq,
                                  Eigen::Ref<Eigen::MatrixXd> df_dqd);

// The Newton matrix of an implicit integrator (docs/theory.md §10, §14): the
// derivative of f along (Δq, c_qd Δq, c_qdd Δq),
//   S = ∂f/∂q + c_qd ∂f/∂q̇ + c_qdd M(q)   (N × N),
// K, D, G, the exact-curvature Hessian and the elastic joints' springs,
// dampers and rotors included. Column j is one dual direction (q, q̇, q̈ all
// seeded), so ceil(N / directions_per_pass()) passes, half the passes of
// inverse_dynamics_derivatives and no separate mass matrix.
void inverse_dynamics_tangent(const Arm& arm, DerivativeWorkspace& dws, const VectorRef& q, const VectorRef& qd,
                              const VectorRef& qdd, double c_qd, double c_qdd, Eigen::Ref<Eigen::MatrixXd> S);

// Forward dynamics q̈ = M⁻¹(B τ − h − K q − D q̇ − G) and its derivatives at
// (q, q̇, τ): ∂q̈/∂q, ∂q̈/∂q̇ = −M⁻¹ ∂f/∂(q, q̇) (at this q̈), ∂q̈/∂τ = M⁻¹ B
// (N × n), B = [I_n; 0]. One Cholesky factorisation of M.
void forward_dynamics_derivatives(const Arm& arm, DerivativeWorkspace& dws, const VectorRef& q,
                                  const VectorRef& qd, const VectorRef& tau, Eigen::Ref<Eigen::MatrixXd> dqdd_dq,
                                  Eigen::Ref<Eigen::MatrixXd> dqdd_dqd, Eigen::Ref<Eigen::MatrixXd> dqdd_dtau);
// The same, also returning q̈ itself.
void forward_dynamics_derivatives(const Arm& arm, DerivativeWorkspace& dws, const VectorRef& q,
                                  const VectorRef& qd, const VectorRef& tau, Eigen::Ref<Eigen::VectorXd> qdd,
                                  Eigen::Ref<Eigen::MatrixXd> dqdd_dq, Eigen::Ref<Eigen::MatrixXd> dqdd_dqd,
                                  Eigen::Ref<Eigen::MatrixXd> dqdd_dtau);

// The methods of the step maps below and of shooting.hpp: rk4 and
// semi_implicit_euler (fixed-step maps with exact derivatives); throws
// std::invalid_argument naming `method` for any other.
void require_step_map_method(Method method);

// One step of the discrete-time system x⁺ = Φ(x, u) of the state
// x = (q, q̇) (2N) under the torque u (n), constant over the step of length
// dt > 0: Method::rk4 (classic Runge–Kutta of q̈ = FD(q, q̇, u)) or
// Method::semi_implicit_euler (q̇⁺ = q̇ + dt FD(q, q̇, u), q⁺ = q + dt q̇⁺).
// check_stability: throw std::invalid_argument when dt exceeds the method's
// stable step for the arm's highest frequency (integrators.hpp).
void step(const Arm& arm, DerivativeWorkspace& dws, const VectorRef& x, const VectorRef& u, double dt,
          Method method, Eigen::Ref<Eigen::VectorXd> x_next, bool check_stability = true);
// x⁺ and its exact Jacobians A_d = ∂x⁺/∂x (2N × 2N), B_d = ∂x⁺/∂u (2N × n):
// the chain rule through the stages of the method, with the forward-dynamics
// derivatives at every stage.
void step_derivatives(const Arm& arm, DerivativeWorkspace& dws, const VectorRef& x, const VectorRef& u,
                      double dt, Method method, Eigen::Ref<Eigen::VectorXd> x_next, Eigen::Ref<Eigen::MatrixXd> A_d,
                      Eigen::Ref<Eigen::MatrixXd> B_d, bool check_stability = true);

// A rollout of piecewise-constant torques: U is K × n (row k acts over
// [k dt, (k+1) dt)), each interval integrated by `substeps` steps of
// dt / substeps (0: the fewest stable steps, at least 1).
struct Rollout {
  Eigen::MatrixXd states;    // (K + 1) × 2N: x_0 … x_K at the interval ends
  Eigen::MatrixXd dxK_dx0;   // 2N × 2N: ∂x_K/∂x_0
  Eigen::MatrixXd dxK_dU;    // 2N × K·n: columns k·n … k·n + n − 1 are ∂x_K/∂u_k
  int substeps = 1;          // steps per interval used
};
// with_sensitivities = false leaves dxK_dx0 and dxK_dU empty (states only).
Rollout rollout(const Arm& arm, const VectorRef& x0, const MatrixRef& U, double dt, Method method = Method::rk4,
                int substeps = 0, bool with_sensitivities = true, bool check_stability = true);

namespace unchecked {
// inverse_dynamics_tangent without input checks (inner loops: the Newton
// iterations of generalized_alpha, whose inputs are checked once).
void inverse_dynamics_tangent(const Arm& arm, DerivativeWorkspace& dws, const VectorRef& q, const VectorRef& qd,
                              const VectorRef& qdd, double c_qd, double c_qdd, Eigen::Ref<Eigen::MatrixXd> S);
}  // namespace unchecked

}  // namespace flexarm
