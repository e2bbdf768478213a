// Geometric stiffening (docs/theory.md §8) in C++: the composite-inertia mass
// matrix of both models against columns of their inverse dynamics (two
// independent algorithms). The stiffened equations themselves are checked
// against an independent quadrature/complex-step reference in
// tests/python/test_arm.py.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <random>
#include <vector>

#include "flexarm/arm.hpp"
#include "flexarm/dynamics.hpp"
#include "flexarm/workspace.hpp"

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

flexarm::Arm three_link(bool stiffening) {
  std::vector<flexarm::Link> links(3);
  const double l[] = {0.5, 0.4, 0.35}, rho[] = {1.2, 1.0, 0.8}, ei[] = {6.0, 5.0, 3.0};
  const int m[] = {2, 1, 3};
  for (int i = 0; i < 3; ++i) {
    links[i].length = l[i];
    links[i].mass_per_length = rho[i];
    links[i].flexural_rigidity = ei[i];
    links[i].modes = m[i];
  }
  std::vector<flexarm::Hub> hubs = {{0.6, 0.011, 0.0}, {0.4, 0.006, 0.0}, {0.3, 0.004, 0.0}};
  return flexarm::Arm(links, hubs, {0.25, 0.003}, Eigen::Vector2d(1.5, -9.81), stiffening);
}

void random_state(const flexarm::Arm& arm, std::mt19937& gen, VectorXd& q, VectorXd& qd, VectorXd& qdd) {
  std::normal_distribution<double> normal(0.0, 1.0);
  q.resize(arm.dof());
  qd.resize(arm.dof());
  qdd.resize(arm.dof());
  for (int k = 0; k < arm.dof(); ++k) {
    const double scale = k < arm.n_links() ? 1.0 : 0.02;
    q[k] = scale * normal(gen);
    qd[k] = scale * normal(gen);
    qdd[k] = normal(gen);
  }
}

}  // namespace

TEST(Stiffening, MassMatrixIsTheInverseDynamicsColumnsInBothModels) {
  for (bool stiffening : {false, true}) {
    const flexarm::Arm arm = three_link(stiffening);
    EXPECT_EQ(arm.geometric_stiffening(), stiffening);
    std::mt19937 gen(7);
    VectorXd q, qd, qdd;
    random_state(arm, gen, q, qd, qdd);
    const int N = arm.dof();
    const VectorXd zero = VectorXd::Zero(N);
    const MatrixXd M = flexarm::mass_matrix(arm, q);
    const VectorXd base = flexarm::inverse_dynamics(arm, q, qd, zero);
    for (int k = 0; k < N; ++k) {
      const VectorXd col = flexarm::inverse_dynamics(arm, q, qd, VectorXd::Unit(N, k)) - base;
      EXPECT_LT((col - M.col(k)).cwiseAbs().maxCoeff(), 1e-12 * M.cwiseAbs().maxCoeff())
          << "column " << k << (stiffening ? " (stiffened)" : " (linear)");
    }
  }
}

TEST(Stiffening, StraightArmIsUnchanged) {
  const flexarm::Arm stiff = three_link(true), linear = three_link(false);
  VectorXd q = VectorXd::Zero(stiff.dof());
  q.head(3) << 0.3, -1.2, 2.0;
  EXPECT_LT((flexarm::mass_matrix(stiff, q) - flexarm::mass_matrix(linear, q)).cwiseAbs().maxCoeff(), 1e-15);
  for (int i = 0; i < 3; ++i)
    EXPECT_EQ(stiff.modes(i).omega(), linear.modes(i).omega());
  EXPECT_TRUE(stiff.modes(2).has_shortening());
  EXPECT_FALSE(linear.modes(2).has_shortening());
}
