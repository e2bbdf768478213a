// Run-time stability monitor of the explicit fixed-step methods (rk4, rk8,
// semi_implicit_euler; docs/theory.md §11.2). The stable step that
// simulate() checks before a run is computed at rest (stable_step); along
// the motion the frequencies change (the stiffened model's rise under
// centrifugal load, the configuration-dependent mass matrix, state feedback
// gains). The monitor linearises the equations at the current state,
//   d/dt (δq, δq̇) = [0 I; ∂q̈/∂q ∂q̈/∂q̇] (δq, δq̇),
// with ∂q̈/∂q, ∂q̈/∂q̇ exact (forward_dynamics_derivatives) and the torque
// sources' ∂τ/∂q, ∂τ/∂q̇ through ∂q̈/∂τ, and checks h λ for every eigenvalue
// λ against the method's stability region: rk4 and rk8 |R(hλ)| <= 1 (R their
// amplification_factor, integrators.hpp), semi_implicit_euler h |λ| <= 2 (its undamped
// limit). An eigenvalue of positive real part (a physically unstable motion,
// e.g. an arm falling under gravity) only counts when the method amplifies
// it more than the exact solution e^{hλ} does.
#pragma once

#include <Eigen/Core>
#include <complex>
#include <memory>

#include "flexarm/arm.hpp"
#include "flexarm/integrators.hpp"
#include "flexarm/stability.hpp"
#include "flexarm/torque_inputs.hpp"

namespace flexarm {

class DerivativeWorkspace;

class StabilityMonitor {
 public:
  StabilityMonitor(const Arm& arm, const JointTorques& torques, Method method);
  ~StabilityMonitor();
  // Throws std::domain_error, naming the time t, the step h, the eigenvalue
  // and the largest stable step there, when h is outside the method's
  // stability region at the state x = (q, q̇).
  void check(double t, const Eigen::VectorXd& x, double h);
  // The largest stable step at the last state checked (inf before any).
  double last_limit() const { return limit_; }
  long checks() const { return checks_; }

 private:
  const Arm& arm_;
  const JointTorques& torques_;
  Method method_;
  std::unique_ptr<DerivativeWorkspace> dws_;
  Eigen::VectorXd tau_, qdd_;
  Eigen::MatrixXd aq_, aqd_, atau_, dtq_, dtqd_, A_;
  double limit_;
  long checks_ = 0;
};

}  // namespace flexarm
