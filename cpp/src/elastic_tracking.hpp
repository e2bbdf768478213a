// Tracking through elastic joints (tracking.hpp, docs/theory.md §21.7): internal.
#pragma once

#include "flexarm/tracking.hpp"

namespace flexarm::detail {

// track() for an arm with elastic joints (reduced rotors, C⁴ trajectory).
TrackingResult track_elastic(const Arm& arm, const JointTrajectory& trajectory, const TrackingOptions& options);

// Weights w[k][j] (k = 0..2) of the derivatives of order k at 0 from values at
// the nodes x[0..count−1] (offsets from the evaluation point), Fornberg 1988.
void difference_weights(const double* x, int count, double w[3][7]);

}  // namespace flexarm::detail
