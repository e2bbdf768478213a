// Shared by the C++ tests: a rigid rod (ρ, l) on a hub of rotary inertia J_h
// with a tip payload, whose inertia about the joint is known in closed form:
// J = J_h + ρ l³/3 + m_p l² + J_p, so that J θ̈ = τ exactly.
#pragma once

#include "flexarm/arm.hpp"

namespace flexarm_test {

struct RigidLink {
  double rho = 2.0, l = 0.8, hub = 0.05, mp = 0.3, jp = 0.01;
  flexarm::Arm arm() const {
    flexarm::Link link;
    link.length = l;
    link.mass_per_length = rho;
    link.modes = 0;
    return flexarm::Arm({link}, {flexarm::Hub{0.0, hub, 0.0}}, flexarm::Payload{mp, jp});
  }
  double inertia() const { return hub + rho * l * l * l / 3.0 + mp * l * l + jp; }
};

}  // namespace flexarm_test
