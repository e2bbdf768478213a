// The elastic joints' terms of the equations of motion (docs/theory.md §21) for
// any scalar type S, read through π (ArmParameters<P>): the rotor inertia in M
// and in the inertial forces, and the joint spring, damper and motor friction
// forces. The links' own pass (mass_matrix_pass.hpp, recursive_pass.hpp) leaves
// the motor coordinates alone; these add them. Nothing here runs for an arm
// without elastic joints. Internal header.
//
// Joint i with motor coordinate m = arm.motor_index(i), R = J_m r² (π):
//   reduced:  T = ½ R q̇_m²
//   complete: T = ½ R (ω_c / r + q̇_m)², ω_c = Σ_c a_c q̇_c over the carrier's
//             coordinates (θ_0..θ_{i−1} and the modes of links < i): constant
//             twists at the linear and stiffened levels; at the exact level the
//             tip rotation asin w'(l) makes a_c = φ_j'(l)/√(1 − w'(l)²) depend on
//             q, and ω̇_c gains the velocity products of its second derivative.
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
// i−1's tip frame), with its twist a_c = ∂ω_c/∂q̇_c: 1 for θ_0..θ_{i−1}, and for
// mode j of link c < i (coordinate k) mode_twist(c, j, k): the tip slope φ_j'(l)
// at the linear and stiffened levels, constant and the arm's own (a fresh
// workspace's twists are zero), and at the exact level φ_j'(l) ∂ψ/∂w'(l) at the
// pass's q, ψ = asin w'(l) the tip rotation.
template <class S, class Twist, class F>
void for_each_carrier_coordinate(const Arm& arm, int joint, Twist&& mode_twist, F&& f) {
  for (int a = 0; a < joint; ++a) f(a, S(1.0));
  for (int c = 0; c < joint; ++c)
    for (int j = 0; j < arm.mode_count(c); ++j) {
      const int k = arm.mode_index(c) + j;
      f(k, arm.exact_geometry() ? S(mode_twist(c, j, k)) : S(static_cast<double>(arm.modes(c).tip_slope()[j])));
    }
}

// Motor rows and columns of M (after the links' pass, which leaves them
// unset). res: the twists of the links' pass at q.
template <class S, class P, class Mat>
void joint_mass_matrix(const Arm& arm, const ArmParameters<P>& par, const PassResult<S>& res, Mat& M) {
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
    // the twists of position kinematics at q (the mass matrix's pass)
    const auto twist = [&](int, int, int k) -> S { return res.omega[k]; };
    // R (a/r + e_m)(a/r + e_m)ᵀ − R e_m e_mᵀ, a the carrier's twists.
    for_each_carrier_coordinate<S>(arm, i, twist, [&](int c, const S& a) {
      const S coupling = (R / r) * a;
      M(c, m) = M(c, m) + coupling;
      M(m, c) = M(m, c) + coupling;
      for_each_carrier_coordinate<S>(arm, i, twist,
                                     [&](int c2, const S& a2) { M(c, c2) = M(c, c2) + (R / (r * r)) * (a * a2); });
    });
  }
}

// out += the rotor's inertial forces for q̈ (out: the links' M q̈ + h (+ G), motor
// rows zero on entry). res: the recursive pass at (q, q̇, q̈), whose frame
// accelerations α̈ hold the carrier's ω̇_c = α̈_i − θ̈_i with its velocity products
// at the exact level.
template <class S, class P>
void add_joint_inertial_forces(const Arm& arm, const ArmParameters<P>& par, const PassResult<S>& res, const S* qdd,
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
    // the recursive pass's ∂ψ/∂w'(l) (it does not fill the twists)
    const auto twist = [&](int c, int j, int) -> S {
      return static_cast<double>(arm.modes(c).tip_slope()[j]) * res.links[c].tip_turn;
    };
    S u = qdd[m];  // d/dt (ω_c / r + q̇_m)
    if (arm.exact_geometry()) {
      // T = ½ R s², s = aᵀ(q) q̇ / r + q̇_m with a = ∇ψ_c: d/dt ∂T/∂q̇ − ∂T/∂q = R ṡ (a/r + e_m)
      // (the terms R s ȧ and R s (∂a/∂q)ᵀ q̇ cancel, ∂a/∂q being the Hessian of ψ_c), and
      // ṡ = ω̇_c / r + q̈_m, ω̇_c the pass's, velocity products included.
      if (i > 0) u = u + (res.links[i].alpha_ddot - qdd[i]) / r;
    } else {
      for_each_carrier_coordinate<S>(arm, i, twist, [&](int c, const S& a) { u = u + (a / r) * qdd[c]; });
    }
    const S Ru = R * u;
    out[m] = out[m] + Ru;
    for_each_carrier_coordinate<S>(arm, i, twist, [&](int c, const S& a) { out[c] = out[c] + (a / r) * Ru; });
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
