// Arm dynamics (docs/theory.md §4) checked against independent truth that needs no
// Python: the textbook rigid 2R arm, the mass matrix against columns of the
// inverse dynamics, h against the Christoffel form of finite differences of M,
// and the power balance d(T+U)/dt = q̇ᵀ(Bτ − Dq̇) with q̈ from forward dynamics.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Core>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "flexarm/arm.hpp"
#include "flexarm/dynamics.hpp"
#include "flexarm/kinematics.hpp"
#include "flexarm/linear_analysis.hpp"
#include "flexarm/workspace.hpp"

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

flexarm::Link make_link(double l, double rho, double ei, int modes, double zeta = 0.0) {
  flexarm::Link link;
  link.length = l;
  link.mass_per_length = rho;
  link.flexural_rigidity = ei;
  link.modes = modes;
  if (zeta > 0) link.damping_ratio = {zeta};
  return link;
}

flexarm::Hub make_hub(double m, double j, double b = 0.0) {
  flexarm::Hub h;
  h.mass = m;
  h.inertia = j;
  h.friction = b;
  return h;
}

// A 3-link arm with mixed mode counts (2, 1, 2), hubs, payload, damping and gravity.
flexarm::Arm flexible_arm(bool gravity = true, bool damping = true) {
  std::vector<flexarm::Link> links = {make_link(0.5, 1.2, 6.0, 2, damping ? 0.02 : 0.0),
                                      make_link(0.4, 1.0, 5.0, 1, damping ? 0.03 : 0.0),
                                      make_link(0.35, 0.8, 3.0, 2, damping ? 0.01 : 0.0)};
  std::vector<flexarm::Hub> hubs = {make_hub(0.6, 0.011, damping ? 0.05 : 0.0),
                                    make_hub(0.4, 0.006, damping ? 0.04 : 0.0),
                                    make_hub(0.3, 0.004, damping ? 0.03 : 0.0)};
  flexarm::Payload payload;
  payload.mass = 0.25;
  payload.inertia = 0.003;
  return flexarm::Arm(links, hubs, payload, gravity ? Eigen::Vector2d(1.5, -9.81) : Eigen::Vector2d(0, 0));
}

// Random state: angles anywhere, tip deflections ~0.1 l, rates O(1).
void random_state(const flexarm::Arm& arm, std::mt19937& gen, VectorXd& q, VectorXd& qd) {
  std::uniform_real_distribution<double> angle(-M_PI, M_PI);
  std::normal_distribution<double> normal(0.0, 1.0);
  q.resize(arm.dof());
  qd.resize(arm.dof());
  for (int i = 0; i < arm.n_links(); ++i) {
    q[i] = angle(gen);
    qd[i] = normal(gen);
    const flexarm::LinkModes& modes = arm.modes(i);
    for (int j = 0; j < modes.count(); ++j) {
      const double scale = arm.link(i).length / std::abs(modes.tip_value()[j]) / modes.count();
      q[arm.mode_index(i) + j] = 0.1 * scale * normal(gen);
      qd[arm.mode_index(i) + j] = 0.3 * scale * normal(gen);
    }
  }
}

// Natural finite-difference step of each coordinate: 1e-3 rad, or a modal
// amplitude that moves the link tip by 1e-3 l.
VectorXd steps(const flexarm::Arm& arm, double rel = 1e-3) {
  VectorXd eps = VectorXd::Constant(arm.dof(), rel);
  for (int i = 0; i < arm.n_links(); ++i)
    for (int j = 0; j < arm.modes(i).count(); ++j)
      eps[arm.mode_index(i) + j] = rel * arm.link(i).length / std::abs(arm.modes(i).tip_value()[j]);
  return eps;
}

// 4th-order central difference of M along direction v with step t.
MatrixXd dM_along(const flexarm::Arm& arm, const VectorXd& q, const VectorXd& v, double t) {
  auto M = [&](double s) { return flexarm::mass_matrix(arm, VectorXd(q + s * v)); };
  return (-M(2 * t) + 8 * M(t) - 8 * M(-t) + M(-2 * t)) / (12 * t);
}

double max_abs(const MatrixXd& a) { return a.cwiseAbs().maxCoeff(); }

}  // namespace

// Spong, Hutchinson & Vidyasagar, Robot Modeling and Control (2006), §7.4.1, the
// two-link planar arm: uniform rods, centre of mass at l/2, I = m l²/12 about it:
//   d11 = m1 lc1² + m2(l1² + lc2² + 2 l1 lc2 cos q2) + I1 + I2,
//   d12 = m2(lc2² + l1 lc2 cos q2) + I2,  d22 = m2 lc2² + I2,
//   h = −m2 l1 lc2 sin q2:  c1 = 2h q̇1q̇2 + h q̇2²,  c2 = −h q̇1²,
//   g = (0, −g0): G1 = g0[(m1 lc1 + m2 l1) cos q1 + m2 lc2 cos(q1+q2)], G2 = g0 m2 lc2 cos(q1+q2).
TEST(DynamicsRigid, TwoLinkArmIsTheTextbookArm) {
  const double m1 = 1.7, l1 = 0.8, m2 = 0.9, l2 = 0.6, g0 = 9.81;
  flexarm::Arm arm({make_link(l1, m1 / l1, 1.0, 0), make_link(l2, m2 / l2, 1.0, 0)},
                   {make_hub(0.7, 0.0), make_hub(0.0, 0.0)}, flexarm::Payload{}, Eigen::Vector2d(0, -g0));
  ASSERT_EQ(arm.dof(), 2);
  flexarm::Workspace ws(arm);
  std::mt19937 gen(1);
  std::uniform_real_distribution<double> u(-M_PI, M_PI);
  for (int trial = 0; trial < 10; ++trial) {
    Eigen::Vector2d q(u(gen), u(gen)), qd(u(gen), u(gen));
    const double lc1 = l1 / 2, lc2 = l2 / 2, I1 = m1 * l1 * l1 / 12, I2 = m2 * l2 * l2 / 12;
    const double c2 = std::cos(q[1]), s2 = std::sin(q[1]);
    Eigen::Matrix2d M_ref;
    M_ref(0, 0) = m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2 * l1 * lc2 * c2) + I1 + I2;
    M_ref(0, 1) = M_ref(1, 0) = m2 * (lc2 * lc2 + l1 * lc2 * c2) + I2;
    M_ref(1, 1) = m2 * lc2 * lc2 + I2;
    const double h = -m2 * l1 * lc2 * s2;
    Eigen::Vector2d h_ref(2 * h * qd[0] * qd[1] + h * qd[1] * qd[1], -h * qd[0] * qd[0]);
    Eigen::Vector2d G_ref(g0 * ((m1 * lc1 + m2 * l1) * std::cos(q[0]) + m2 * lc2 * std::cos(q[0] + q[1])),
                          g0 * m2 * lc2 * std::cos(q[0] + q[1]));

    MatrixXd M(2, 2);
    VectorXd hv(2), G(2);
    flexarm::mass_matrix(arm, ws, q, M);
    flexarm::coriolis_centrifugal(arm, ws, q, qd, hv);
    flexarm::gravity_forces(arm, ws, q, G);
    EXPECT_LT(max_abs(M - M_ref), 1e-14 * max_abs(M_ref));
    EXPECT_LT((hv - h_ref).cwiseAbs().maxCoeff(), 1e-13 * (1 + h_ref.cwiseAbs().maxCoeff()));
    EXPECT_LT((G - G_ref).cwiseAbs().maxCoeff(), 1e-13 * G_ref.cwiseAbs().maxCoeff());
    // docs/theory.md §7: τ2 = m2(l2²/3 + l1 l2 c2/2) q̈1 + m2 l2² q̈2/3 + m2 l1 l2 s2 q̇1²/2 + G2
    Eigen::Vector2d qdd(0.4, -0.9);
    VectorXd tau = flexarm::inverse_dynamics(arm, q, qd, qdd);
    const double tau2 = m2 * (l2 * l2 / 3 + l1 * l2 * c2 / 2) * qdd[0] + m2 * l2 * l2 * qdd[1] / 3 +
                        m2 * l1 * l2 * s2 * qd[0] * qd[0] / 2 + G_ref[1];
    EXPECT_NEAR(tau[1], tau2, 1e-13 * (1 + std::abs(tau2)));
  }
}

TEST(Dynamics, MassMatrixColumnsAreInverseDynamicsDifferences) {
  // M e_k = ID(q, 0, e_k) − ID(q, 0, 0): checks the composite-inertia M against
  // the recursive Newton–Euler pass (two independent algorithms).
  for (bool gravity : {false, true}) {
    flexarm::Arm arm = flexible_arm(gravity, false);
    std::mt19937 gen(2);
    VectorXd q, qd;
    random_state(arm, gen, q, qd);
    const int N = arm.dof();
    VectorXd zero = VectorXd::Zero(N);
    MatrixXd M = flexarm::mass_matrix(arm, q);
    VectorXd base = flexarm::inverse_dynamics(arm, q, zero, zero);
    for (int k = 0; k < N; ++k) {
      VectorXd e = VectorXd::Unit(N, k);
      VectorXd col = flexarm::inverse_dynamics(arm, q, zero, e) - base;
      EXPECT_LT((col - M.col(k)).cwiseAbs().maxCoeff(), 1e-12 * max_abs(M)) << "column " << k;
    }
  }
}

TEST(Dynamics, MassMatrixIsSymmetricPositiveDefinite) {
  flexarm::Arm arm = flexible_arm();
  std::mt19937 gen(3);
  for (int trial = 0; trial < 5; ++trial) {
    VectorXd q, qd;
    random_state(arm, gen, q, qd);
    MatrixXd M = flexarm::mass_matrix(arm, q);
    EXPECT_LE(max_abs(M - M.transpose()), 1e-14 * max_abs(M));
    Eigen::LLT<MatrixXd> llt(M);
    EXPECT_EQ(llt.info(), Eigen::Success);
    Eigen::SelfAdjointEigenSolver<MatrixXd> eig(M);
    EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
  }
}

TEST(Dynamics, CoriolisIsTheChristoffelFormOfFiniteDifferencesOfM) {
  // h_k = Σ_ab (∂M_ka/∂q_b − ½ ∂M_ab/∂q_k) q̇_a q̇_b (docs/theory.md §4), with ∂M/∂q_b
  // by 4th-order central differences (≈1e-12) of flexarm's mass matrix.
  flexarm::Arm arm = flexible_arm(false, false);
  std::mt19937 gen(4);
  const int N = arm.dof();
  VectorXd eps = steps(arm);
  for (int trial = 0; trial < 3; ++trial) {
    VectorXd q, qd;
    random_state(arm, gen, q, qd);
    std::vector<MatrixXd> dM(N);
    for (int b = 0; b < N; ++b) dM[b] = dM_along(arm, q, VectorXd::Unit(N, b), eps[b]);
    VectorXd h_ref = VectorXd::Zero(N);
    for (int k = 0; k < N; ++k)
      for (int a = 0; a < N; ++a)
        for (int b = 0; b < N; ++b) h_ref[k] += (dM[b](k, a) - 0.5 * dM[k](a, b)) * qd[a] * qd[b];
    VectorXd h = VectorXd::Zero(N);
    flexarm::Workspace ws(arm);
    flexarm::coriolis_centrifugal(arm, ws, q, qd, h);
    EXPECT_LT((h - h_ref).cwiseAbs().maxCoeff(), 1e-7 * h_ref.cwiseAbs().maxCoeff());
    // Ṁ − 2C is skew-symmetric, C_ka = Σ_b ½(∂M_ka/∂q_b + ∂M_kb/∂q_a − ∂M_ab/∂q_k) q̇_b
    MatrixXd Mdot = MatrixXd::Zero(N, N), C = MatrixXd::Zero(N, N);
    for (int b = 0; b < N; ++b) Mdot += dM[b] * qd[b];
    for (int k = 0; k < N; ++k)
      for (int a = 0; a < N; ++a)
        for (int b = 0; b < N; ++b) C(k, a) += 0.5 * (dM[b](k, a) + dM[a](k, b) - dM[k](a, b)) * qd[b];
    EXPECT_LT(((C * qd) - h).cwiseAbs().maxCoeff(), 1e-7 * h.cwiseAbs().maxCoeff());
    MatrixXd S = Mdot - 2 * C;
    EXPECT_LT(max_abs(S + S.transpose()), 1e-7 * max_abs(S));
  }
}

TEST(Dynamics, PowerBalanceHoldsForForwardDynamics) {
  // d(T+U)/dt = q̇ᵀ(Bτ − Dq̇) at any state when q̈ = forward_dynamics(q, q̇, τ):
  // dT/dt = q̇ᵀ M q̈ + ½ q̇ᵀ Ṁ q̇ (Ṁ by finite differences of M along q̇),
  // dU/dt by finite differences of the potential energy along q̇.
  flexarm::Arm arm = flexible_arm(true, true);
  const int N = arm.dof(), n = arm.n_links();
  std::mt19937 gen(5);
  std::normal_distribution<double> normal(0.0, 1.0);
  flexarm::Workspace ws(arm);
  for (int trial = 0; trial < 5; ++trial) {
    VectorXd q, qd;
    random_state(arm, gen, q, qd);
    VectorXd tau(n);
    for (int i = 0; i < n; ++i) tau[i] = normal(gen);
    VectorXd qdd(N);
    flexarm::forward_dynamics(arm, ws, q, qd, tau, qdd);
    MatrixXd M = flexarm::mass_matrix(arm, q);
    const double t = 1e-4;
    MatrixXd Mdot = dM_along(arm, q, qd, t);
    auto U = [&](double s) { return flexarm::energy(arm, ws, VectorXd(q + s * qd), qd).potential; };
    const double dU = (-U(2 * t) + 8 * U(t) - 8 * U(-t) + U(-2 * t)) / (12 * t);
    const double dT = qd.dot(M * qdd) + 0.5 * qd.dot(Mdot * qd);
    const double power = qd.head(n).dot(tau) - qd.dot(arm.damping_matrix() * qd);
    // scale: the largest single term of the balance
    const double scale = std::abs(qd.dot(M * qdd)) + std::abs(0.5 * qd.dot(Mdot * qd)) + std::abs(dU) +
                         std::abs(qd.head(n).dot(tau)) + std::abs(qd.dot(arm.damping_matrix() * qd));
    EXPECT_NEAR(dT + dU, power, 1e-8 * scale) << "trial " << trial;
    // and the kinetic energy is ½ q̇ᵀ M q̇
    EXPECT_NEAR(flexarm::energy(arm, ws, q, qd).kinetic, 0.5 * qd.dot(M * qd), 1e-14 * qd.dot(M * qd));
  }
}

TEST(Dynamics, ForwardInverseRoundTrip) {
  flexarm::Arm arm = flexible_arm(true, true);
  const int N = arm.dof(), n = arm.n_links();
  std::mt19937 gen(6);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int trial = 0; trial < 5; ++trial) {
    VectorXd q, qd;
    random_state(arm, gen, q, qd);
    VectorXd tau(n);
    for (int i = 0; i < n; ++i) tau[i] = normal(gen);
    VectorXd qdd = flexarm::forward_dynamics(arm, q, qd, tau);
    VectorXd force = flexarm::inverse_dynamics(arm, q, qd, qdd);
    const double scale = (flexarm::mass_matrix(arm, q) * qdd).cwiseAbs().maxCoeff() + tau.cwiseAbs().maxCoeff();
    EXPECT_LT((force.head(n) - tau).cwiseAbs().maxCoeff(), 1e-11 * scale);
    EXPECT_LT(force.tail(N - n).cwiseAbs().maxCoeff(), 1e-11 * scale);
  }
}

TEST(Dynamics, BadSizesThrowInvalidArgumentNamingTheArgument) {
  flexarm::Arm arm = flexible_arm();
  const int N = arm.dof(), n = arm.n_links();
  flexarm::Workspace ws(arm);
  VectorXd q = VectorXd::Zero(N), bad = VectorXd::Zero(N + 1), tau = VectorXd::Zero(n);
  MatrixXd M(N, N);
  VectorXd out(N);
  auto expect_named = [](auto&& call, const std::string& name) {
    try {
      call();
      ADD_FAILURE() << "no exception for " << name;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  };
  expect_named([&] { flexarm::mass_matrix(arm, ws, bad, M); }, "q");
  expect_named([&] { flexarm::coriolis_centrifugal(arm, ws, q, bad, out); }, "qd");
  expect_named([&] { flexarm::gravity_forces(arm, ws, bad, out); }, "q");
  expect_named([&] { flexarm::inverse_dynamics(arm, ws, q, q, bad, out); }, "qdd");
  expect_named([&] { flexarm::forward_dynamics(arm, ws, q, q, VectorXd::Zero(n + 1), out); }, "tau");
  expect_named([&] { flexarm::energy(arm, ws, q, bad); }, "qd");
  VectorXd nan_q = q;
  nan_q[1] = std::nan("");
  expect_named([&] { flexarm::mass_matrix(arm, ws, nan_q, M); }, "q");
  expect_named([&] { flexarm::end_effector(arm, bad); }, "q");
  expect_named([&] { flexarm::natural_frequencies(arm, bad, flexarm::Joints::locked); }, "q");
  expect_named([&] { flexarm::linearize(arm, q, VectorXd::Zero(n + 2)); }, "tau");
  expect_named([&] { flexarm::Arm({}, {}); }, "links");
  expect_named([&] { flexarm::Arm({make_link(1, 1, 1, 1)}, {make_hub(0, 0), make_hub(0, 0)}); }, "hubs");
  expect_named([&] { flexarm::Arm({make_link(1, 1, 1, 1)}, {make_hub(-1, 0)}); }, "mass");
  EXPECT_THROW(flexarm::Arm({make_link(1, 1, 1, 1)}, {make_hub(0, 0)}, flexarm::Payload{},
                            Eigen::Vector2d(0, std::nan(""))),
               std::invalid_argument);
  // Outputs of the wrong shape: written past (the reaction forces, a heap overflow under ASan) or
  // truncated without a word (the vectors) before.
  VectorXd short_out(2);
  Eigen::Matrix2Xd forces(2, 1);
  expect_named([&] { flexarm::inverse_dynamics(arm, ws, q, q, q, short_out); }, "force");
  expect_named([&] { flexarm::forward_dynamics(arm, ws, q, q, tau, short_out); }, "qdd");
  expect_named([&] { flexarm::coriolis_centrifugal(arm, ws, q, q, short_out); }, "h");
  expect_named([&] { flexarm::gravity_forces(arm, ws, q, short_out); }, "G");
  expect_named([&] { flexarm::joint_reaction_forces(arm, ws, q, q, q, forces); }, "forces");
  // A rigid joint has no ElasticJoint (it dereferenced an empty optional).
  expect_named([&] { arm.elastic_joint(0); }, "joint = 0");
}
