// The box-constrained QP (box_qp.hpp): the closed form of a diagonal H
// (u = clip(−g/h, lb, ub)), the KKT conditions of random problems, the
// enumeration of every active set on a small one, warm starts, bad input.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cmath>
#include <algorithm>
#include <limits>
#include <vector>
#include <stdexcept>
#include <string>

#include "flexarm/box_qp.hpp"

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using Eigen::VectorXi;

TEST(BoxQP, DiagonalHessianIsTheClippedMinimum) {
  const VectorXd h = (VectorXd(5) << 1.0, 2.0, 0.5, 4.0, 3.0).finished();
  const VectorXd g = (VectorXd(5) << -3.0, 1.0, 0.2, -0.4, 9.0).finished();
  const VectorXd lb = VectorXd::Constant(5, -1.0), ub = VectorXd::Constant(5, 1.0);
  const auto r = flexarm::box_qp(MatrixXd(h.asDiagonal()), g, lb, ub);
  ASSERT_TRUE(r.converged);
  for (int i = 0; i < 5; ++i) EXPECT_DOUBLE_EQ(r.u[i], std::clamp(-g[i] / h[i], -1.0, 1.0)) << i;
  EXPECT_EQ(r.active, (VectorXi(5) << 1, 0, 0, 0, -1).finished());
}

// Every one of the 3^n sets: the solution is the one whose KKT point is valid.
TEST(BoxQP, RandomProblemsMeetTheKktConditionsAndTheEnumeration) {
  std::srand(11);
  const int n = 6;
  for (int trial = 0; trial < 20; ++trial) {
    const MatrixXd L = MatrixXd::Random(n, n);
    const MatrixXd H = L * L.transpose() + 0.1 * MatrixXd::Identity(n, n);
    const VectorXd g = 3.0 * VectorXd::Random(n);
    const VectorXd lb = -(VectorXd::Random(n).cwiseAbs().array() + 0.1).matrix();
    const VectorXd ub = (VectorXd::Random(n).cwiseAbs().array() + 0.1).matrix();
    const auto r = flexarm::box_qp(H, g, lb, ub);
    ASSERT_TRUE(r.converged);
    const VectorXd mu = H * r.u + g;
    for (int i = 0; i < n; ++i) {
      EXPECT_GE(r.u[i], lb[i] - 1e-14);
      EXPECT_LE(r.u[i], ub[i] + 1e-14);
      if (r.active[i] == 0) EXPECT_LT(std::abs(mu[i]), 1e-10);
      if (r.active[i] < 0) EXPECT_GE(mu[i], -1e-10);
      if (r.active[i] > 0) EXPECT_LE(mu[i], 1e-10);
    }
    // Enumeration: the least cost over every feasible KKT point of every set.
    double best = std::numeric_limits<double>::infinity();
    VectorXd best_u;
    for (int code = 0; code < 729; ++code) {
      VectorXi s(n);
      for (int i = 0, c = code; i < n; ++i, c /= 3) s[i] = c % 3 - 1;
      VectorXd u(n);
      std::vector<int> fr;
      for (int i = 0; i < n; ++i) {
        u[i] = s[i] < 0 ? lb[i] : (s[i] > 0 ? ub[i] : 0.0);
        if (s[i] == 0) fr.push_back(i);
      }
      if (!fr.empty()) {
        const int m = static_cast<int>(fr.size());
        MatrixXd Hf(m, m);
        VectorXd rhs(m);
        for (int a = 0; a < m; ++a) {
          rhs[a] = -g[fr[a]];
          for (int j = 0; j < n; ++j)
            if (s[j] != 0) rhs[a] -= H(fr[a], j) * u[j];
          for (int b = 0; b < m; ++b) Hf(a, b) = H(fr[a], fr[b]);
        }
        const VectorXd x = Hf.llt().solve(rhs);
        for (int a = 0; a < m; ++a) u[fr[a]] = x[a];
      }
      if ((u.array() < lb.array() - 1e-12).any() || (u.array() > ub.array() + 1e-12).any()) continue;
      const double cost = 0.5 * u.dot(H * u) + g.dot(u);
      if (cost < best) {
        best = cost;
        best_u = u;
      }
    }
    EXPECT_LT((r.u - best_u).cwiseAbs().maxCoeff(), 1e-10) << "trial " << trial;
    // Warm-started from its own sets: one iteration.
    const auto w = flexarm::box_qp(H, g, lb, ub, r.active);
    EXPECT_EQ(w.iterations, 1);
    EXPECT_LT((w.u - r.u).cwiseAbs().maxCoeff(), 1e-14);
  }
}

TEST(BoxQP, BadInputIsNamed) {
  const MatrixXd H = MatrixXd::Identity(3, 3);
  const VectorXd g = VectorXd::Ones(3), lb = -VectorXd::Ones(3), ub = VectorXd::Ones(3);
  auto msg = [](auto f) {
    try {
      f();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(msg([&] { flexarm::box_qp(MatrixXd::Identity(2, 2), g, lb, ub); }).find("H ="), std::string::npos);
  EXPECT_NE(msg([&] { flexarm::box_qp(H, g, ub, lb); }).find("lb[0]"), std::string::npos);
  EXPECT_NE(msg([&] { flexarm::box_qp(H, g, lb, ub, VectorXi(), 0); }).find("max_iter"), std::string::npos);
  const MatrixXd indefinite = -H;
  EXPECT_FALSE(flexarm::box_qp(indefinite, g, lb, ub).converged);
}

}  // namespace
