// The elastic joints' terms of the equations of motion (docs/theory.md §21) for
// any scalar type S, read through π (ArmParameters<P>): the rotor inertia in M
// and in the inertial forces, and the joint spring, damper and motor friction
// forces. The links' own pass (mass_matrix_pass.hpp, recursive_pass.hpp) leaves
// the motor coordinates alone; these add them. Nothing here runs for an arm
// without elastic joints. Internal header.
//
// Joint i with motor coordinate m = arm.motor_index(i), R = J_m r² (π):
//   reduced:  T = ½ R q̇_m²
//   complete: T = ½ R (ω_c / r + q̇_m)², ω_c = Σ_c omega[c] q̇_c over the
//             carrier's coordinates (θ_0..θ_{i−1} and the modes of links < i),
//             constant twists at the linear and stiffened levels.
//   U = ½ k (q_m − θ_i)², forces d (q̇_m − θ̇_i) and b_m q̇_m.
#pragma once

#include "flexarm/arm.hpp"
#include "flexarm/parameters.hpp"
#include "recursive_state.hpp"

namespace flexarm::detail {

// A += value (e_θ − e_m)(e_θ − e_m)ᵀ: a spring or damper of `value` between
// joint angle θ = q[joint] and motor coordinate q[motor].
template <class Mat>
void add_joint_coupling(Mat& A, int joint, int motor, double value) {
  A(joint, joint) += value;
  A(motor, motor) += value;
  A(joint, motor) -= value;
  A(motor, joint) -= value;
}

// Calls f(c, a_c) for every coordinate c that turns joint i's carrier (link
// i−1's tip frame), with its constant twist a_c = ∂ω_c/∂q̇_c: 1 for θ_0..θ_{i−1},
// the tip slope φ_j'(l) for mode j of links 0..i−1 (the linear and stiffened
// levels; the complete rotor is refused at the exact level). The twists are the
// arm's own, not a pass's: the inertial forces' pass does not fill the twists,
// and a fresh workspace's are zero.
template <class F>
void for_each_carrier_coordinate(const Arm& arm, int joint, F&& f) {
  for (int a = 0; a < joint; ++a) f(a, 1.0);
  for (int c = 0; c < joint; ++c) {
    const auto& slope = arm.modes(c).tip_slope();
    for (int j = 0; j < arm.mode_count(c); ++j) f(arm.mode_index(c) + j, static_cast<double>(slope[j]));
  }
}

// Motor rows and columns of M (after the links' pass, which leaves them
// unset). res: the twists of the links' pass at q.
template <class S, class P, class Mat>
void joint_mass_matrix(const Arm& arm, const ArmParameters<P>& par, const PassResult<S>& /*res*/, Mat& M) {
  const int N = arm.dof();
  for (int i : arm.elastic_joints()) {
    const int m = arm.motor_index(i);
    for (int a = 0; a < N; ++a) {
      M(a, m) = S(0.0);
      M(m, a) = S(0.0);
    }
  }
  for (int i : arm.elastic_joints()) {
    const int m = arm.motor_index(i);
    const P& R = par.reflected_inertia(i);
    M(m, m) = S(R);
    const ElasticJoint& joint = arm.elastic_joint(i);
    if (joint.rotor != RotorModel::complete) continue;
    const double r = joint.gear_ratio;
    // R (a/r + e_m)(a/r + e_m)ᵀ − R e_m e_mᵀ, a the carrier's twists.
    for_each_carrier_coordinate(arm, i, [&](int c, double a) {
      const S coupling = (R / r) * a;
      M(c, m) = M(c, m) + coupling;
      M(m, c) = M(m, c) + coupling;
      for_each_carrier_coordinate(arm, i, [&](int c2, double a2) { M(c, c2) = M(c, c2) + (R / (r * r)) * (a * a2); });
    });
  }
}

// out += the rotor's inertial forces for q̈ (out: the links' M q̈ + h (+ G), motor
// rows zero on entry).
template <class S, class P>
void add_joint_inertial_forces(const Arm& arm, const ArmParameters<P>& par, const PassResult<S>& /*res*/, const S* qdd,
                               S* out) {
  for (int i : arm.elastic_joints()) {
    const int m = arm.motor_index(i);
    const P& R = par.reflected_inertia(i);
    const ElasticJoint& joint = arm.elastic_joint(i);
    if (joint.rotor != RotorModel::complete) {
      out[m] = out[m] + R * qdd[m];
      continue;
    }
    const double r = joint.gear_ratio;
    S u = qdd[m];  // d/dt (ω_c / r + q̇_m) with constant twists
    for_each_carrier_coordinate(arm, i, [&](int c, double a) { u = u + (a / r) * qdd[c]; });
    const S Ru = R * u;
    out[m] = out[m] + Ru;
    for_each_carrier_coordinate(arm, i, [&](int c, double a) { out[c] = out[c] + (a / r) * Ru; });
  }
}

// out += the joint spring, damper and motor friction forces at (q, q̇).
template <class S, class P>
void add_joint_forces(const Arm& arm, const ArmParameters<P>& par, const S* q, const S* qd, S* out) {
  for (int i : arm.elastic_joints()) {
    const int m = arm.motor_index(i);
    const S torque = par.joint_stiffness(i) * (q[m] - q[i]) + par.joint_damping(i) * (qd[m] - qd[i]);
    out[i] = out[i] - torque;
    out[m] = out[m] + torque + par.motor_friction(i) * qd[m];
  }
}

// ½ Σ k (q_m − θ)².
template <class S, class P>
S joint_spring_energy(const Arm& arm, const ArmParameters<P>& par, const S* q) {
  S e = S(0.0);
  for (int i : arm.elastic_joints()) {
    const S t = q[arm.motor_index(i)] - q[i];
    e = e + 0.5 * par.joint_stiffness(i) * (t * t);
  }
  return e;
}

}  // namespace flexarm::detail
