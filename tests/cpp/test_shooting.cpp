// The horizon linearisation of multiple shooting (shooting.hpp), checked
// against K separate one-interval rollouts (rollout() is itself checked
// against complex step in test_derivatives.cpp) and against central
// differences of the end states (the double code path end to end); threads
// and sensitivity flags must not change any value; bad input is named.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "flexarm/arm.hpp"
#include "flexarm/derivatives.hpp"
#include "flexarm/shooting.hpp"

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

flexarm::Arm two_link_arm(bool stiffened) {
  flexarm::Link a, b;
  a.length = 0.5;
  a.mass_per_length = 0.8;
  a.flexural_rigidity = 2.0;
  a.modes = 2;
  a.damping_ratio = {0.02};
  b = a;
  b.length = 0.4;
  b.flexural_rigidity = 1.0;
  std::vector<flexarm::Hub> hubs(2);
  hubs[0].inertia = 0.01;
  hubs[0].friction = 0.05;
  hubs[1].mass = 0.3;
  hubs[1].inertia = 0.004;
  hubs[1].friction = 0.02;
  return flexarm::Arm({a, b}, hubs, flexarm::Payload{0.1, 1e-4}, Eigen::Vector2d(0.0, -9.81), stiffened);
}

// A horizon of K node states near a motion: random, scaled per coordinate.
void horizon(const flexarm::Arm& arm, int K, MatrixXd& X, MatrixXd& U) {
  const int N = arm.dof(), n = arm.n_links();
  std::srand(7);
  X = 0.3 * MatrixXd::Random(K, 2 * N);
  X.middleCols(n, N - n) *= 0.02;          // modal coordinates
  X.rightCols(N - n) *= 0.2;               // modal rates
  U = 0.2 * MatrixXd::Random(K, n);
}

double rel_err(const MatrixXd& a, const MatrixXd& b) {
  const double scale = std::max(b.cwiseAbs().maxCoeff(), 1e-300);
  return (a - b).cwiseAbs().maxCoeff() / scale;
}

std::string message(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(Shooting, EveryIntervalIsItsOwnRollout) {
  for (bool stiff : {false, true}) {
    const flexarm::Arm arm = two_link_arm(stiff);
    const int K = 7, sub = 3;
    const double dt = 0.01;
    MatrixXd X, U;
    horizon(arm, K, X, U);
    flexarm::HorizonOptions o;
    o.substeps = sub;
    const flexarm::HorizonLinearization lin = flexarm::linearize_horizon(arm, X, U, dt, {}, o);
    ASSERT_EQ(lin.substeps, sub);
    ASSERT_EQ(lin.end_states.rows(), K);
    for (int k = 0; k < K; ++k) {
      const flexarm::Rollout r = flexarm::rollout(arm, X.row(k).transpose(), U.row(k), dt, flexarm::Method::rk4, sub);
      EXPECT_LT(rel_err(lin.end_states.row(k), r.states.row(1)), 1e-15) << "interval " << k;
      EXPECT_LT(rel_err(lin.A[k], r.dxK_dx0), 1e-14) << "interval " << k;
      EXPECT_LT(rel_err(lin.B[k], r.dxK_dU), 1e-14) << "interval " << k;
    }
  }
}

TEST(Shooting, SensitivitiesMatchCentralDifferences) {
  const flexarm::Arm arm = two_link_arm(true);
  const int N = arm.dof(), n = arm.n_links(), K = 3;
  const double dt = 0.02, e = 1e-6;
  MatrixXd X, U;
  horizon(arm, K, X, U);
  const auto lin = flexarm::linearize_horizon(arm, X, U, dt);
  EXPECT_GE(lin.substeps, 1);
  const std::vector<bool> none(K, false);
  auto ends = [&](const MatrixXd& Xs, const MatrixXd& Us) {
    flexarm::HorizonOptions o;
    o.substeps = lin.substeps;
    return flexarm::linearize_horizon(arm, Xs, Us, dt, none, o).end_states;
  };
  for (int k = 0; k < K; ++k) {
    for (int j = 0; j < 2 * N; ++j) {
      MatrixXd p = X, m = X;
      p(k, j) += e;
      m(k, j) -= e;
      const VectorXd fd = ((ends(p, U) - ends(m, U)).row(k) / (2 * e)).transpose();
      EXPECT_LT(rel_err(lin.A[k].col(j), fd), 1e-6) << "interval " << k << ", x column " << j;
    }
    for (int j = 0; j < n; ++j) {
      MatrixXd p = U, m = U;
      p(k, j) += e;
      m(k, j) -= e;
      const VectorXd fd = ((ends(X, p) - ends(X, m)).row(k) / (2 * e)).transpose();
      EXPECT_LT(rel_err(lin.B[k].col(j), fd), 1e-6) << "interval " << k << ", u column " << j;
    }
  }
}

TEST(Shooting, ThreadsAndFlagsChangeNothing) {
  const flexarm::Arm arm = two_link_arm(false);
  const int K = 11;
  MatrixXd X, U;
  horizon(arm, K, X, U);
  flexarm::HorizonOptions one, two;
  one.substeps = two.substeps = 2;
  two.threads = 2;
  const auto a = flexarm::linearize_horizon(arm, X, U, 0.01, {}, one);
  const auto b = flexarm::linearize_horizon(arm, X, U, 0.01, {}, two);
  std::vector<bool> flags(K, false);
  flags[0] = flags[5] = flags[10] = true;
  const auto c = flexarm::linearize_horizon(arm, X, U, 0.01, flags, two);
  EXPECT_EQ((a.end_states - b.end_states).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((a.end_states - c.end_states).cwiseAbs().maxCoeff(), 0.0);
  for (int k = 0; k < K; ++k) {
    EXPECT_EQ((a.A[k] - b.A[k]).cwiseAbs().maxCoeff(), 0.0);
    EXPECT_EQ((a.B[k] - b.B[k]).cwiseAbs().maxCoeff(), 0.0);
    if (flags[k]) {
      EXPECT_EQ((a.A[k] - c.A[k]).cwiseAbs().maxCoeff(), 0.0);
      EXPECT_EQ((a.B[k] - c.B[k]).cwiseAbs().maxCoeff(), 0.0);
    } else {
      EXPECT_EQ(c.A[k].size(), 0);
      EXPECT_EQ(c.B[k].size(), 0);
    }
  }
}

TEST(Shooting, BadInputIsNamed) {
  const flexarm::Arm arm = two_link_arm(false);
  const int N = arm.dof(), n = arm.n_links();
  MatrixXd X, U;
  horizon(arm, 4, X, U);
  auto call = [&](const MatrixXd& Xs, const MatrixXd& Us, double dt, std::vector<bool> f = {},
                  flexarm::HorizonOptions o = {}) {
    return message([&] { flexarm::linearize_horizon(arm, Xs, Us, dt, f, o); });
  };
  EXPECT_NE(call(MatrixXd::Zero(4, 2 * N + 1), U, 0.01).find("X ="), std::string::npos);
  EXPECT_NE(call(X, MatrixXd::Zero(3, n), 0.01).find("U ="), std::string::npos);
  MatrixXd bad = X;
  bad(2, 1) = NAN;
  EXPECT_NE(call(bad, U, 0.01).find("X[2, 1]"), std::string::npos);
  EXPECT_NE(call(X, U, -0.01).find("dt ="), std::string::npos);
  EXPECT_NE(call(X, U, 0.01, {true, false}).find("sensitivities"), std::string::npos);
  flexarm::HorizonOptions o;
  o.method = flexarm::Method::dopri5;
  EXPECT_NE(call(X, U, 0.01, {}, o).find("method"), std::string::npos);
  o = {};
  o.substeps = 1;  // one step of 1 s: far beyond RK4's stable step
  EXPECT_NE(call(X, U, 1.0, {}, o).find("dt ="), std::string::npos);
  o.threads = -1;
  EXPECT_NE(call(X, U, 0.01, {}, o).find("threads"), std::string::npos);
  o = {};
  o.substeps = 1;
  o.check_stability = false;
  MatrixXd huge = U;
  huge.setConstant(1e200);  // diverges in the first interval
  EXPECT_NE(call(X, huge, 1.0, {}, o).find("diverged in interval 0"), std::string::npos);
}

// The condensed QP against the state map built by brute force (the linear
// recursion simulated from every unit δu_j) and the dense products.
TEST(Shooting, CondensingIsTheEliminatedStateMap) {
  std::srand(3);
  const int K = 6, nx = 4, n = 2;
  std::vector<MatrixXd> A, B, W;
  for (int k = 0; k < K; ++k) {
    A.push_back(MatrixXd::Identity(nx, nx) + 0.3 * MatrixXd::Random(nx, nx));
    B.push_back(MatrixXd::Random(nx, n));
    const MatrixXd M = MatrixXd::Random(nx, nx);
    W.push_back(M * M.transpose());
  }
  const MatrixXd d = 0.1 * MatrixXd::Random(K, nx), e = MatrixXd::Random(K, nx), r = MatrixXd::Random(K, n);
  const VectorXd dx0 = VectorXd::Random(nx);
  MatrixXd R(2, 2);
  R << 2.0, 0.3, 0.3, 1.0;
  auto states = [&](const VectorXd& dU) {  // δx_1..δx_K stacked
    VectorXd x = dx0, out(K * nx);
    for (int k = 0; k < K; ++k) {
      x = A[k] * x + B[k] * dU.segment(k * n, n) + d.row(k).transpose();
      out.segment(k * nx, nx) = x;
    }
    return out;
  };
  const VectorXd c = states(VectorXd::Zero(K * n));
  MatrixXd G(K * nx, K * n);
  for (int j = 0; j < K * n; ++j) G.col(j) = states(VectorXd::Unit(K * n, j)) - c;
  MatrixXd Wb = MatrixXd::Zero(K * nx, K * nx), Rb = MatrixXd::Zero(K * n, K * n);
  VectorXd ev(K * nx), rv(K * n);
  for (int k = 0; k < K; ++k) {
    Wb.block(k * nx, k * nx, nx, nx) = W[k];
    Rb.block(k * n, k * n, n, n) = R;
    ev.segment(k * nx, nx) = e.row(k).transpose();
    rv.segment(k * n, n) = r.row(k).transpose();
  }
  const MatrixXd H = Rb + G.transpose() * Wb * G;
  const VectorXd g = Rb * rv + G.transpose() * Wb * (ev + c);
  const flexarm::CondensedHorizon q = flexarm::condense_horizon(A, B, d, dx0, W, R, e, r);
  EXPECT_LT(rel_err(q.G, G), 1e-13);
  for (int k = 0; k < K; ++k) EXPECT_LT(rel_err(q.c.row(k).transpose(), c.segment(k * nx, nx)), 1e-13);
  EXPECT_LT(rel_err(q.H, H), 1e-13);
  EXPECT_LT(rel_err(q.g, g), 1e-13);
  EXPECT_EQ((q.H - q.H.transpose()).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_NE(message([&] { flexarm::condense_horizon(A, B, d.topRows(K - 1), dx0, W, R, e, r); }).find("d ="),
            std::string::npos);
  std::vector<MatrixXd> Bbad = B;
  Bbad[2] = MatrixXd::Zero(nx, n + 1);
  EXPECT_NE(message([&] { flexarm::condense_horizon(A, Bbad, d, dx0, W, R, e, r); }).find("B[2]"), std::string::npos);
}

}  // namespace
