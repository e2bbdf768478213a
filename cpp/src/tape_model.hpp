// The model recorded on an operation tape (tape.hpp) for flexarm.casadi:
// the templated recursive pass (recursive_pass.hpp) and an unrolled Cholesky
// solve, run once on the recording scalar. Internal header (docs/casadi.md).
#pragma once

#include <string>

#include "flexarm/arm.hpp"
#include "tape.hpp"

namespace flexarm::detail {

// What to record; the inputs and outputs of each, in order (N = dof, n = links):
//   forward_dynamics   q (N), q̇ (N), τ (n)            → q̈ (N)
//   inverse_dynamics   q, q̇, q̈ (N each)              → M q̈ + h + K q + D q̇ + G (N)
//   implicit_dynamics  x = (q, q̇), ẋ (2N each), τ (n) → (ẋ_q − q̇, inverse dynamics − Bτ) (2N)
//   mass_matrix        q                              → M (N × N, row-major)
//   kinematics         q                              → end effector (2), tip deflections (n)
//   point              q                              → position of the point x of `link` (2)
//   energy             q, q̇                           → kinetic, potential (2)
// with_parameters: gravity (2) and the arm's parameters π (arm.parameters(),
// parameters.hpp: density and rigidity scales, modal damping, hub masses,
// inertias and friction, payload mass and inertia) follow the state inputs as
// inputs of their own, for every kind but kinematics and point.
Tape record_model(const Arm& arm, const std::string& what, bool with_parameters, int link = 0, double x = 0.0);

}  // namespace flexarm::detail
