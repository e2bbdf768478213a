// The exponential Rosenbrock method exprb32 (docs/theory.md §11.3) against
// closed forms (a rigid link under a sinusoidal torque), its measured order
// against DOPRI5 on a nonlinear arm, and its exactness for the linear
// regime far above RK4's stability limit.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "flexarm/arm.hpp"
#include "flexarm/exponential_rosenbrock.hpp"
#include "flexarm/integrators.hpp"
#include "flexarm/simulate.hpp"
#include "flexarm/torque_inputs.hpp"
#include "rigid_link.hpp"

using namespace flexarm;

namespace {

SimulationOptions options(double t_end, double dt, Method method) {
  SimulationOptions o;
  o.t_end = t_end;
  o.dt = dt;
  o.method = method;
  return o;
}

Arm two_link_arm() {
  Link link;
  link.length = 0.5;
  link.mass_per_length = 0.2;
  link.flexural_rigidity = 1.0;
  link.modes = 2;
  return Arm({link, link}, {Hub{0.0, 0.01, 0.0}, Hub{0.1, 0.01, 0.0}}, Payload{0.05, 1e-5});
}

TEST(ExponentialRosenbrock, NameAndNoStabilityLimit) {
  EXPECT_EQ(method_from_name("exponential_rosenbrock"), Method::exponential_rosenbrock);
  EXPECT_EQ(method_from_name("exprb32"), Method::exponential_rosenbrock);
  EXPECT_EQ(method_name(Method::exponential_rosenbrock), "exponential_rosenbrock");
  EXPECT_TRUE(std::isinf(stable_step_limit(Method::exponential_rosenbrock, 1e4)));
}

// J θ̈ = A sin(ω t): θ(t) = A/(J ω²) (ω t − sin ω t). The torque's curvature is
// what the second stage corrects (a secant torque would give order 2).
TEST(ExponentialRosenbrock, RigidLinkUnderASineIsThirdOrder) {
  const flexarm_test::RigidLink rod;
  const Arm arm = rod.arm();
  const double A = 0.7, f = 3.0, w = 2.0 * M_PI * f, t_end = 1.0;
  const JointTorques torques({Sine{A, f, 0.0, 0.0}});
  std::vector<double> errors;
  for (double dt : {0.02, 0.01, 0.005}) {
    const Trajectory tr = simulate(arm, torques, options(t_end, dt, Method::exponential_rosenbrock));
    double e = 0.0;
    for (Eigen::Index k = 0; k < tr.t.size(); ++k) {
      const double t = tr.t[k];
      e = std::max(e, std::abs(tr.q(k, 0) - A / (rod.inertia() * w * w) * (w * t - std::sin(w * t))));
    }
    errors.push_back(e);
  }
  // For q̈ = τ(t)/J the step is Simpson's rule, v_{n+1} = v_n + h (τ_n + 4 τ_{n+½} + τ_{n+1})/(6J):
  // order 4 here (at least 3 is the method's promise).
  EXPECT_GT(errors[0] / errors[1], 14.0) << errors[0] << " " << errors[1];
  EXPECT_LT(errors[0] / errors[1], 18.0);
  EXPECT_GT(errors[1] / errors[2], 14.0) << errors[1] << " " << errors[2];
  EXPECT_LT(errors[1] / errors[2], 18.0);
}

// A constant torque on a rigid link: q̈ constant, linear in the state, so one
// step of any size is exact.
TEST(ExponentialRosenbrock, RigidLinkUnderAConstantTorqueIsExactInOneStep) {
  const flexarm_test::RigidLink rod;
  const Trajectory tr =
      simulate(rod.arm(), JointTorques({Constant{0.4}}), options(2.0, 2.0, Method::exponential_rosenbrock));
  EXPECT_NEAR(tr.q(1, 0), 0.5 * 0.4 / rod.inertia() * 4.0, 1e-13);
  EXPECT_NEAR(tr.qd(1, 0), 0.4 / rod.inertia() * 2.0, 1e-13);
}

// The nonlinear flexible arm (stiffened) under a bang-bang: order 3 against DOPRI5.
TEST(ExponentialRosenbrock, FlexibleArmConvergesAtOrderThree) {
  const Arm arm = two_link_arm();
  const JointTorques torques({BangBang{0.1, 0.2, 0.4}, BangBang{0.05, 0.2, 0.4}});
  SimulationOptions ro = options(0.4, 4e-3, Method::dopri5);
  ro.rtol = 1e-12;
  ro.atol = 1e-14;
  const Trajectory ref = simulate(arm, torques, ro);
  std::vector<double> errors;
  for (int k : {1, 2, 4}) {
    SimulationOptions o = options(0.4, 4e-3 / k, Method::exponential_rosenbrock);
    o.record_every = k;
    const Trajectory tr = simulate(arm, torques, o);
    ASSERT_EQ(tr.q.rows(), ref.q.rows());
    errors.push_back((tr.q - ref.q).cwiseAbs().maxCoeff());
  }
  EXPECT_GT(errors[0] / errors[1], 6.0) << errors[0] << " " << errors[1];
  EXPECT_GT(errors[1] / errors[2], 6.0) << errors[1] << " " << errors[2];
  EXPECT_LT(errors[2], 1e-6);
  std::printf("exprb32 on the stiffened arm: errors %.3g %.3g %.3g\n", errors[0], errors[1], errors[2]);
}

// Far above RK4's limit the small (linear) motion is still right, where RK4
// is refused: compared with DOPRI5.
TEST(ExponentialRosenbrock, SmallMotionAtFiftyTimesRk4sLimit) {
  const Arm arm = two_link_arm();
  const JointTorques torques({Constant{1e-6}, Constant{-5e-7}});
  const double dt = 50.0 * stable_step(arm, torques, Method::rk4), t_end = 40.0 * dt;
  EXPECT_THROW(simulate(arm, torques, options(t_end, dt, Method::rk4)), std::invalid_argument);
  SimulationOptions ro = options(t_end, dt, Method::dopri5);
  ro.rtol = 1e-12;
  ro.atol = 1e-18;
  const Trajectory ref = simulate(arm, torques, ro);
  const Trajectory tr = simulate(arm, torques, options(t_end, dt, Method::exponential_rosenbrock));
  const double scale = ref.q.cwiseAbs().maxCoeff();
  EXPECT_LT((tr.q - ref.q).cwiseAbs().maxCoeff(), 1e-6 * scale);
}

}  // namespace
