// The exponential Rosenbrock method exprb32 (docs/theory.md §11.3): fixed
// step, order 3, on the exact Jacobian of the equations of motion. It
// integrates the linearisation of the arm about the state at the start of
// each step exactly, fast elastic modes included, so its step is set by the
// slow motion and the nonlinearity, not by the highest frequency: no
// stability limit, no numerical damping or phase error of a mode that is
// linear over the step.
//
// For ẋ = F(t, x), x = (q, q̇), with J = ∂F/∂x at (t_n, x_n) and the input's
// rate g = ∂F/∂t (the torques' tangent at t_n, by a one-sided second-order
// difference on the step's own side of any jump):
//   U       = x_n + h φ₁(hJ) F(t_n, x_n) + h² φ₂(hJ) g
//   x_{n+1} = U + 2h φ₃(hJ) D(U),   D(U) = F(t_{n+1}, U) − F(t_n, x_n) − J (U − x_n) − h g
// (Hochbruck, Ostermann & Schweitzer, SIAM J. Numer. Anal. 47 (2009); the
// embedded exprb22 is U). φ_k(A) v by one matrix exponential of A bordered
// with the vectors (Al-Mohy & Higham 2011), balanced first (Parlett &
// Reinsch) so that the scaling and squaring needs few squarings. J includes ∂τ/∂(q, q̇) of the C++ torque
// sources (feedback gains); a Python callable's gains are unknown and taken
// as zero, which costs the method its order, not its stability (the
// tolerance mode measures the order it gets).
#pragma once

#include <Eigen/Core>
#include <memory>

#include "flexarm/arm.hpp"
#include "flexarm/integrators.hpp"
#include "flexarm/torque_inputs.hpp"

namespace flexarm {

class DerivativeWorkspace;

class ExponentialRosenbrock {
 public:
  ExponentialRosenbrock(const Arm& arm, const JointTorques& torques);
  ~ExponentialRosenbrock();
  ExponentialRosenbrock(const ExponentialRosenbrock&) = delete;
  ExponentialRosenbrock& operator=(const ExponentialRosenbrock&) = delete;

  // x ← x(t + h), in place. end_on_breakpoint: the torques at t + h are
  // their left limit.
  // system: the arm's forward dynamics under the same torques (the second
  // stage's evaluation).
  void step(SecondOrderSystem& system, double t, double h, Eigen::Ref<Eigen::VectorXd> x,
            bool end_on_breakpoint = false);

  long evaluations() const { return evaluations_; }  // forward-dynamics evaluations
  long jacobians() const { return jacobians_; }      // exact Jacobians (one per step)

 private:
  // φ₁(A) b₁ + … + φ_p(A) b_p (the columns of B, b₁ first) for A = h J_.
  void phi_times(double h, const Eigen::MatrixXd& B, Eigen::Ref<Eigen::VectorXd> out);

  const Arm& arm_;
  const JointTorques& torques_;
  std::unique_ptr<DerivativeWorkspace> dws_;
  int N_;
  Eigen::MatrixXd J_, aq_, av_, au_, dtq_, dtqd_, T_, E_, B1_, B3_;
  Eigen::VectorXd qdd_, f0_, g_, U_, f1_, D_, ta_, tb_, tau_, slope_, scale_;
  long evaluations_ = 0, jacobians_ = 0;
};

}  // namespace flexarm
