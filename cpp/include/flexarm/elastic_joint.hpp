// An elastic joint (docs/theory.md §21): a motor with rotor inertia J_m and
// gear ratio r drives link i through a joint spring k and damper d. The motor
// coordinate q_m (the rotor angle divided by r, in link-side radians) is a
// coordinate of its own, placed after every joint angle and modal coordinate;
// the joint's input torque (after the gear, link side) acts on q_m, and the
// spring and damper act on q_m − θ_i.
//
// Reduced model (the default, Spong 1987): the rotor's kinetic energy is that of
// its own spin, ½ J_m r² q̇_m². Complete model: the rotor also turns with its
// carrier (link i−1's tip frame), ½ J_m (ω_carrier + r q̇_m)², a constant
// inertial coupling at the linear and stiffened geometric levels.
#pragma once

#include <string>

namespace flexarm {

enum class RotorModel { reduced, complete };

// "reduced", "complete"; the inverse throws std::invalid_argument naming `field`.
const char* rotor_model_name(RotorModel model);
RotorModel parse_rotor_model(const std::string& name, const std::string& field = "rotor");

struct ElasticJoint {
  double stiffness = 0.0;       // k [N m/rad], > 0
  double damping = 0.0;         // d [N m s/rad], >= 0, on q̇_m − θ̇
  double rotor_inertia = 0.0;   // J_m [kg m^2] of the rotor about its own axis, > 0
  double gear_ratio = 1.0;      // r = rotor angle / link-side motor angle, > 0
  double motor_friction = 0.0;  // b_m [N m s/rad] on q̇_m (link side), >= 0
  RotorModel rotor = RotorModel::reduced;

  // J_m r²: the rotor inertia seen from the link side (the parameter that
  // enters the equations linearly, docs/theory.md §17).
  double reflected_inertia() const { return rotor_inertia * gear_ratio * gear_ratio; }
  void validate(const std::string& name = "joint") const;
};

}  // namespace flexarm
