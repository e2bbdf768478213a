// Stability limits of the explicit fixed-step methods for an arm under its
// torques (docs/theory.md §11): the eigenvalues of the closed loop linearised
// at the start, and the largest step that keeps every one inside the
// method's stability region with a safety margin.
#pragma once

#include <Eigen/Core>
#include <complex>

#include "flexarm/arm.hpp"
#include "flexarm/integrators.hpp"
#include "flexarm/torque_inputs.hpp"

namespace flexarm {

// Radius of the stability region |R(z)| <= 1 of an explicit Runge–Kutta
// method (rk4, rk8: amplification_factor, integrators.hpp) along the unit
// direction `direction`, from the origin to the first exit: RK4 2√2 on the
// imaginary axis, 2.785 on the negative real axis, about 2.62 at 120°; RK8
// 5.96, 6.39 and 6.77. Used by stable_step and the run-time monitor
// (stability_monitor.hpp).
double region_radius(Method method, std::complex<double> direction);
// region_radius(Method::rk4, direction).
double rk4_region_radius(std::complex<double> direction);

// Safety margin of stable_step for rk4 and rk8: the returned step is this
// fraction of the largest step with every h λ inside the method's region
// (factor / imaginary-axis radius: RK4 2.78/(2√2) ≈ 0.983, RK8 5.86/5.96, so
// that for an undamped arm the limit is the classical factor/ω_max).
double step_margin(Method method);
// step_margin(Method::rk4).
double rk4_step_margin();

// Eigenvalues of the closed loop ẋ = (A + B [∂τ/∂q, ∂τ/∂q̇]) x, with A, B the
// exact linearisation of the arm (linear_analysis.hpp) about x* = (q*, q̇*) and
// τ* = τ(0, x*): x* is a StateFeedback's reference at t = 0, else q = 0,
// q̇ = 0. Every linear feedback is seen through ∂τ/∂x: the JointPD gains, a
// StateFeedback's K. A Python callable's gradient is unknown (taken as zero).
// Includes D and the gravity stiffness ∂G/∂q. 2N values.
Eigen::VectorXcd closed_loop_eigenvalues(const Arm& arm, const JointTorques& torques);

// The largest |λ| of closed_loop_eigenvalues (arm.max_angular_frequency() for
// an undamped arm without gravity or feedback, where they coincide).
double max_angular_frequency(const Arm& arm, const JointTorques& torques);

// The largest fixed step check_stability accepts: inf for dopri5 and
// generalized_alpha and exponential_rosenbrock; for rk4 and rk8
// step_margin() times the largest h with every h λ inside the method's
// stability region (RK4: |1 + z + z²/2 + z³/6 + z⁴/24| <= 1); for
// semi_implicit_euler 2/|λ|_max (its undamped limit). Eigenvalues at the
// origin (free rigid joints) set no limit; eigenvalues in the right half-plane
// (an unstable linearisation, e.g. an arm upright in gravity) are taken by
// their imaginary part, since no step makes a growing solution decay.
// A linearisation at the start: limits that change along the motion are not seen.
double stable_step(const Arm& arm, const JointTorques& torques, Method method);

}  // namespace flexarm
