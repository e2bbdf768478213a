// Kinematics of the deformed arm (docs/theory.md §3): α_1 = θ_1,
// α_{i+1} = α_i + w_i'(l_i) + θ_{i+1}, p_i(x) = r_i + R(α_i)[x, w_i(x)].
// Links are numbered from 0.
#pragma once

#include <Eigen/Core>

#include "flexarm/arm.hpp"

namespace flexarm {

using VectorRef = Eigen::Ref<const Eigen::VectorXd>;

// Absolute angles α_i of the link frames (n entries).
Eigen::VectorXd link_angles(const Arm& arm, const VectorRef& q);
// Joint positions r_0 … r_{n−1} and the end effector r_n: 2 × (n + 1).
Eigen::Matrix2Xd joint_positions(const Arm& arm, const VectorRef& q);
// p_link(x) for every x (metres from the link's joint, 0 <= x <= l): 2 × len(x).
Eigen::Matrix2Xd point_positions(const Arm& arm, const VectorRef& q, int link, const VectorRef& x);
Eigen::Vector2d end_effector(const Arm& arm, const VectorRef& q);
// w_link(l): the tip deflection of a link in its own frame [m].
double tip_deflection(const Arm& arm, const VectorRef& q, int link);
// ∂p_link(x)/∂q: 2 × N.
Eigen::Matrix2Xd point_jacobian(const Arm& arm, const VectorRef& q, int link, double x);

// Position, velocity and acceleration of a material point for the motion (q, q̇, q̈).
struct PointMotion {
  Eigen::Vector2d position, velocity, acceleration;
};
PointMotion point_motion(const Arm& arm, const VectorRef& q, const VectorRef& qd, const VectorRef& qdd,
                         int link, double x);
// The same for the centre of mass of a (deformed) link.
PointMotion link_center_of_mass_motion(const Arm& arm, const VectorRef& q, const VectorRef& qd,
                                       const VectorRef& qdd, int link);

}  // namespace flexarm
