// The highest frequency of the open-loop arm (highest_frequency.hpp) against
// the analytic limit of a hub that does not turn, and the workspace's copies.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <thread>
#include <vector>

#include "flexarm/arm.hpp"
#include "flexarm/dynamics.hpp"
#include "flexarm/highest_frequency.hpp"
#include "flexarm/workspace.hpp"

namespace {

flexarm::Arm one_link(double hub_inertia, flexarm::Geometry geometry) {
  flexarm::Link link;
  link.length = 0.6;
  link.mass_per_length = 0.9;
  link.flexural_rigidity = 4.0;
  link.modes = 3;
  return flexarm::Arm({link}, {{0.0, hub_inertia, 0.0}}, {0.2, 0.001}, Eigen::Vector2d::Zero(), geometry);
}

// With a hub too heavy to turn, the joint acts clamped: the arm's highest
// frequency is the link's highest clamped mode with the payload as tip body.
TEST(HighestFrequency, HeavyHubGivesTheClampedModes) {
  for (auto geometry : {flexarm::Geometry::linear, flexarm::Geometry::stiffened, flexarm::Geometry::exact}) {
    const flexarm::Arm arm = one_link(1e9, geometry);
    const double clamped = arm.modes(0).omega()[2];
    EXPECT_NEAR(flexarm::max_angular_frequency(arm), clamped, 1e-7 * clamped);
  }
}

// A light hub lets the joint turn: the highest frequency rises above the
// clamped one (the joint adds a free rotation coupled to every mode).
TEST(HighestFrequency, FreeJointRaisesIt) {
  const flexarm::Arm arm = one_link(1e-3, flexarm::Geometry::stiffened);
  EXPECT_GT(flexarm::max_angular_frequency(arm), 1.01 * arm.modes(0).omega()[2]);
}

TEST(HighestFrequency, ArmKeepsTheValueAndCopiesShareIt) {
  const flexarm::Arm arm = one_link(0.01, flexarm::Geometry::stiffened);
  const double fresh = flexarm::max_angular_frequency(arm);
  std::vector<double> seen(4);
  std::vector<std::thread> threads;
  for (int k = 0; k < 4; ++k) threads.emplace_back([&, k] { seen[k] = arm.max_angular_frequency(); });
  for (auto& t : threads) t.join();
  for (double w : seen) EXPECT_EQ(w, fresh);
  const flexarm::Arm copy = arm;
  EXPECT_EQ(copy.max_angular_frequency(), fresh);
  EXPECT_EQ(arm.with_gravity(Eigen::Vector2d(0.0, -9.81)).max_angular_frequency(), fresh);  // gravity: not in it
}

TEST(HighestFrequency, RigidArmHasNone) {
  flexarm::Link link;
  link.length = 0.5;
  link.mass_per_length = 1.0;
  link.flexural_rigidity = 1.0;
  link.modes = 0;
  const flexarm::Arm arm({link}, {{0.0, 0.01, 0.0}});
  EXPECT_EQ(flexarm::max_angular_frequency(arm), 0.0);
}

// A copied or moved workspace holds frames of its own: evaluations on the
// copy give the original's results and leave the original's buffers alone.
TEST(Workspace, CopiesAreIndependent) {
  const flexarm::Arm arm = one_link(0.01, flexarm::Geometry::stiffened);
  flexarm::Workspace ws(arm);
  const Eigen::VectorXd q = Eigen::VectorXd::LinSpaced(arm.dof(), 0.1, 0.02);
  const Eigen::VectorXd qd = Eigen::VectorXd::LinSpaced(arm.dof(), -0.5, 0.7), tau = Eigen::VectorXd::Constant(1, 0.3);
  Eigen::VectorXd a(arm.dof()), b(arm.dof()), c(arm.dof());
  flexarm::forward_dynamics(arm, ws, q, qd, tau, a);
  flexarm::Workspace copy = ws;
  flexarm::forward_dynamics(arm, copy, q, qd, tau, b);
  EXPECT_EQ(a, b);
  flexarm::Workspace moved = std::move(copy);
  flexarm::forward_dynamics(arm, moved, q, qd, tau, c);
  EXPECT_EQ(a, c);
  ws = moved;
  EXPECT_TRUE(ws.fits(arm));
  flexarm::forward_dynamics(arm, ws, q, qd, tau, b);
  EXPECT_EQ(a, b);
}

}  // namespace
