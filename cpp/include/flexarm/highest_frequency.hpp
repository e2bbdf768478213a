// The highest natural frequency of an arm (docs/theory.md §11): the largest ω
// of the undamped arm linearised in the straight configuration q = 0 with the
// joints free, from the generalised eigenproblem S v = ω² M v with the full
// mass matrix M(0) and the full tangent stiffness S = ∂²U_b/∂q² at 0
// (dynamics.hpp): every stiffness the model has, coupled or not, is in it.
// It sets the RK4 stability limit of the open-loop arm (stability.hpp gives
// the closed-loop one).
#pragma once

#include "flexarm/arm.hpp"

namespace flexarm {

// [rad/s]; 0 for an arm without stiffness (rigid links). Computed afresh on
// every call: Arm::max_angular_frequency() keeps it for the arm.
double max_angular_frequency(const Arm& arm);

}  // namespace flexarm
