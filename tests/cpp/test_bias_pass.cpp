// The bias pass of the forward dynamics (recursive_pass.hpp: bias_pass, q̈ = 0 as
// a compile-time flag, on the mass matrix's position pass) against the general
// recursive pass with q̈ = 0 computed from scratch: equal bit for bit, for every
// geometric level, fixed and generic mode counts (the unrolled 1–4 modes, the
// factored stiffening of many modes, uneven modes per link) and elastic joints.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <string>
#include <vector>

#include "flexarm/arm.hpp"
#include "flexarm/workspace.hpp"
#include "mass_matrix_pass.hpp"

namespace {

using flexarm::Arm;
using flexarm::Geometry;
using Eigen::VectorXd;

Arm make(const std::vector<int>& modes, Geometry geometry, bool elastic) {
  std::vector<flexarm::Link> links;
  std::vector<flexarm::Hub> hubs;
  for (std::size_t i = 0; i < modes.size(); ++i) {
    flexarm::Link l;
    l.length = 0.5 + 0.1 * static_cast<double>(i);
    l.mass_per_length = 0.2 + 0.05 * static_cast<double>(i);
    l.flexural_rigidity = 1.0 + static_cast<double>(i);
    l.modes = modes[i];
    links.push_back(l);
    flexarm::Hub h{i == 0 ? 0.0 : 1.0, 0.1, 0.02};
    if (elastic && i == 1) h.joint = flexarm::ElasticJoint{50.0, 0.3, 1e-4, 20.0, 0.01};
    hubs.push_back(h);
  }
  return Arm(links, hubs, {0.1, 0.0005}, Eigen::Vector2d(0.3, -9.81), geometry);
}

// A bent, moving state well inside the exact level's |w'(l)| < 1.
VectorXd state(int N, double scale, double phase) {
  VectorXd v(N);
  for (int k = 0; k < N; ++k) v[k] = scale * std::sin(phase + 1.7 * k) / (1.0 + k);
  return v;
}

void expect_bias_equals_general_pass(const Arm& arm, const std::string& name) {
  const int N = arm.dof();
  flexarm::Workspace ws(arm);
  flexarm::detail::PassResult<double> fresh;
  const VectorXd zeros = VectorXd::Zero(N);
  Eigen::MatrixXd M(N, N);
  for (int trial = 0; trial < 4; ++trial) {
    const VectorXd q = state(N, 0.05, 0.3 + trial), qd = state(N, 2.0, 1.1 + 2.0 * trial);
    VectorXd general(N), bias(N);
    flexarm::detail::recursive_pass(arm, arm.parameters(), fresh, q.data(), qd.data(), zeros.data(), true,
                                    general.data());
    flexarm::detail::mass_matrix(arm, arm.parameters(), ws.pass(), q.data(), M);
    flexarm::detail::bias_pass(arm, arm.parameters(), ws.pass(), q.data(), qd.data(), zeros.data(), true,
                               bias.data(), true);
    ASSERT_TRUE(general.allFinite()) << name;
    EXPECT_GT(general.cwiseAbs().maxCoeff(), 0.0) << name;
    for (int k = 0; k < N; ++k) EXPECT_EQ(bias[k], general[k]) << name << " trial " << trial << " entry " << k;
    // From scratch too (no position pass before it).
    flexarm::detail::PassResult<double> own;
    VectorXd alone(N);
    flexarm::detail::bias_pass(arm, arm.parameters(), own, q.data(), qd.data(), zeros.data(), true, alone.data());
    for (int k = 0; k < N; ++k) EXPECT_EQ(alone[k], general[k]) << name << " alone, entry " << k;
  }
}

TEST(BiasPass, EqualsTheGeneralPassAtZeroAccelerationBitForBit) {
  const std::vector<std::vector<int>> shapes = {{2, 2}, {1, 1, 1}, {4, 4}, {5, 5}, {3, 0, 2}, {12}};
  for (Geometry g : {Geometry::linear, Geometry::stiffened, Geometry::exact})
    for (const auto& modes : shapes)
      for (bool elastic : {false, true}) {
        if (elastic && modes.size() < 2) continue;
        std::string name = "geometry " + std::to_string(static_cast<int>(g)) + " modes";
        for (int m : modes) name += " " + std::to_string(m);
        if (elastic) name += " elastic";
        expect_bias_equals_general_pass(make(modes, g, elastic), name);
      }
}

}  // namespace
