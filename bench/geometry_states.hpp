// The arm, state and free system of the geometric-level benchmarks
// (bench_exact_geometry.cpp, geometry_instructions.cpp): the 2-link arm of
// bench_arms.hpp at level 0 linear, 1 stiffened, 2 exact, and a state with every
// link bent to a largest slope of 0.2 (the exact level is defined for |w'| < 1 only).
#pragma once

#include <algorithm>
#include <cmath>

#include "bench_arms.hpp"
#include "flexarm/dynamics.hpp"
#include "flexarm/integrators.hpp"

namespace flexarm_bench {

inline flexarm::Arm geometry_arm(int modes, int level) {
  const flexarm::Arm base = make_arm(2, modes, false);
  const flexarm::Geometry g[] = {flexarm::Geometry::linear, flexarm::Geometry::stiffened, flexarm::Geometry::exact};
  return base.with_geometry(g[level]);
}

// θ = size·(0.4, −0.7), each link bent to max |w'| = 0.2·size (slopes checked at 200 points).
inline Eigen::VectorXd bent_state(const flexarm::Arm& arm, double size) {
  Eigen::VectorXd q = state(arm.dof(), 1.0);
  q.head(arm.n_links()) = size * Eigen::Vector2d(0.4, -0.7);
  for (int i = 0; i < arm.n_links(); ++i) {
    const int m = arm.mode_count(i), k0 = arm.mode_index(i);
    for (int j = 0; j < m; ++j) q[k0 + j] /= std::pow(1.0 + j, 1.5);
    double smax = 0.0;
    Eigen::VectorXd slope(m);
    for (int k = 0; k <= 200; ++k) {
      arm.modes(i).shapes_at(arm.link(i).length * k / 200.0, 1, slope);
      smax = std::max(smax, std::abs(slope.dot(q.segment(k0, m))));
    }
    q.segment(k0, m) *= 0.2 * size / smax;
  }
  return q;
}

// The arm under constant joint torques (zero: free) as a second-order system for the integrators.
class ConstantTorqueArm final : public flexarm::SecondOrderSystem {
 public:
  explicit ConstantTorqueArm(const flexarm::Arm& arm, double torque = 0.0)
      : arm_(arm), ws_(arm), tau_(Eigen::VectorXd::Constant(arm.n_links(), torque)) {}
  int dof() const override { return arm_.dof(); }
  void acceleration(double, const flexarm::VectorRef& q, const flexarm::VectorRef& qd,
                    Eigen::Ref<Eigen::VectorXd> qdd) override {
    flexarm::unchecked::forward_dynamics(arm_, ws_, q, qd, tau_, qdd);
  }

 private:
  const flexarm::Arm& arm_;
  flexarm::Workspace ws_;
  Eigen::VectorXd tau_;
};

}  // namespace flexarm_bench
