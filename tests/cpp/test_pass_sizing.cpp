// The sizing of the pass buffers (recursive_state.hpp: PassResult::resize returns at
// once for the arm it was last sized for, by Arm::shape_id): copies of an arm share
// the id, every newly built arm has its own, and one PassResult that goes back and
// forth between arms of different shapes gives the results of a fresh PassResult for
// each evaluation, bit for bit (mass matrix, general and bias passes).
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <vector>

#include "flexarm/arm.hpp"
#include "mass_matrix_pass.hpp"

namespace {

using flexarm::Arm;
using flexarm::Geometry;
using Eigen::MatrixXd;
using Eigen::VectorXd;

Arm make(const std::vector<int>& modes, Geometry geometry) {
  std::vector<flexarm::Link> links;
  std::vector<flexarm::Hub> hubs;
  for (std::size_t i = 0; i < modes.size(); ++i) {
    flexarm::Link l;
    l.length = 0.5 + 0.1 * static_cast<double>(i);
    l.mass_per_length = 0.2;
    l.flexural_rigidity = 1.0;
    l.modes = modes[i];
    links.push_back(l);
    hubs.push_back({i == 0 ? 0.0 : 1.0, 0.1, 0.0});
  }
  return Arm(links, hubs, {0.1, 0.0005}, Eigen::Vector2d(0.0, -9.81), geometry);
}

VectorXd state(int N, double scale, double phase) {
  VectorXd v(N);
  for (int k = 0; k < N; ++k) v[k] = scale * std::sin(phase + 1.3 * k) / (1.0 + k);
  return v;
}

TEST(PassSizing, ShapeIdIsSharedByCopiesOnly) {
  const Arm a = make({2, 2}, Geometry::stiffened);
  const Arm copy = a;  // NOLINT(performance-unnecessary-copy-initialization): the copy is the point
  const Arm same_values = make({2, 2}, Geometry::stiffened);
  EXPECT_NE(a.shape_id(), 0u);
  EXPECT_EQ(copy.shape_id(), a.shape_id());
  EXPECT_NE(same_values.shape_id(), a.shape_id());
  EXPECT_NE(a.with_geometry(Geometry::linear).shape_id(), a.shape_id());
}

TEST(PassSizing, SharedPassResultMatchesFreshOneAcrossShapes) {
  // Uniform 2 modes (unrolled), uneven modes (generic), one link, many modes (factored
  // stiffening), and back: every evaluation on the shared buffers equals a fresh pass's.
  const std::vector<Arm> arms = {make({2, 2}, Geometry::stiffened), make({3, 1, 4}, Geometry::stiffened),
                                 make({1}, Geometry::linear), make({8, 8}, Geometry::stiffened)};
  flexarm::detail::PassResult<double> shared;
  for (int round = 0; round < 3; ++round)
    for (std::size_t k = 0; k < arms.size(); ++k) {
      const Arm& arm = arms[(k + round) % arms.size()];
      const int N = arm.dof();
      const VectorXd q = state(N, 0.05, 0.2 + round + k), qd = state(N, 1.5, 0.7 + k);
      const VectorXd qdd = state(N, 3.0, 1.9 + round), zeros = VectorXd::Zero(N);
      flexarm::detail::PassResult<double> fresh_m, fresh_p, fresh_b;
      MatrixXd M(N, N), M_fresh(N, N);
      VectorXd f(N), f_fresh(N), h(N), h_fresh(N);
      flexarm::detail::mass_matrix(arm, arm.parameters(), shared, q.data(), M);
      flexarm::detail::mass_matrix(arm, arm.parameters(), fresh_m, q.data(), M_fresh);
      flexarm::detail::recursive_pass(arm, shared, q.data(), qd.data(), qdd.data(), true, f.data());
      flexarm::detail::recursive_pass(arm, fresh_p, q.data(), qd.data(), qdd.data(), true, f_fresh.data());
      flexarm::detail::mass_matrix(arm, arm.parameters(), shared, q.data(), M);
      flexarm::detail::bias_pass(arm, arm.parameters(), shared, q.data(), qd.data(), zeros.data(), true, h.data(),
                                 true);
      flexarm::detail::recursive_pass(arm, fresh_b, q.data(), qd.data(), zeros.data(), true, h_fresh.data());
      EXPECT_EQ(M, M_fresh) << "arm " << (k + round) % arms.size() << ", round " << round;
      EXPECT_EQ(f, f_fresh) << "arm " << (k + round) % arms.size() << ", round " << round;
      EXPECT_EQ(h, h_fresh) << "arm " << (k + round) % arms.size() << ", round " << round;
      // And M q̈ + h is the general pass (a second method, to round-off).
      EXPECT_LT((M * qdd + h - f).norm(), 1e-10 * (1.0 + f.norm()));
    }
}

}  // namespace
