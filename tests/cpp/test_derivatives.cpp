// Exact derivatives of the dynamics (docs/theory.md §14), checked against an
// independent method: complex-step differentiation (f(x + i h e_k) =
// f + i h ∂f/∂x_k + O(h²), no cancellation, h = 1e-10) through the same
// recursive pass instantiated on std::complex<double>, with M assembled
// from complex passes and a complex LU solve, and RK4 steps taken in complex
// arithmetic. Both models, random arms and states. Plus closed forms: the
// linearised rigid pendulum and the clamped-free beam frequencies.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/LU>
#include <cmath>
#include <complex>
#include <random>
#include <stdexcept>
#include <vector>

#include "flexarm/arm.hpp"
#include "flexarm/derivatives.hpp"
#include "flexarm/dynamics.hpp"
#include "flexarm/linear_analysis.hpp"
#include "recursive_pass.hpp"

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using C = std::complex<double>;
using VectorXc = Eigen::VectorXcd;
using MatrixXc = Eigen::MatrixXcd;
constexpr double kStep = 1e-30;

flexarm::Arm random_arm(std::mt19937& gen, bool stiff) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::uniform_int_distribution<int> links(1, 3), modes(0, 3);
  const int n = links(gen);
  std::vector<flexarm::Link> ls;
  std::vector<flexarm::Hub> hs;
  for (int i = 0; i < n; ++i) {
    flexarm::Link l;
    l.length = 0.3 + 0.5 * u(gen);
    l.mass_per_length = 0.2 + 1.5 * u(gen);
    l.flexural_rigidity = 1.0 + 10.0 * u(gen);
    l.modes = modes(gen);
    l.damping_ratio = {0.05 * u(gen)};
    ls.push_back(l);
    hs.push_back({i == 0 ? 0.0 : 0.2 + u(gen), 0.001 + 0.01 * u(gen), 0.1 * u(gen)});
  }
  flexarm::Payload p{0.3 * u(gen), 0.002 * u(gen)};
  Eigen::Vector2d g(3.0 * (u(gen) - 0.5), -9.81 * u(gen));
  return flexarm::Arm(ls, hs, p, g, stiff);
}

void random_state(const flexarm::Arm& arm, std::mt19937& gen, VectorXd& q, VectorXd& qd, VectorXd& tau) {
  std::uniform_real_distribution<double> angle(-M_PI, M_PI);
  std::normal_distribution<double> normal(0.0, 1.0);
  q.resize(arm.dof());
  qd.resize(arm.dof());
  tau.resize(arm.n_links());
  for (int i = 0; i < arm.n_links(); ++i) {
    q[i] = angle(gen);
    qd[i] = normal(gen);
    tau[i] = normal(gen);
    const auto& lm = arm.modes(i);
    for (int j = 0; j < lm.count(); ++j) {
      const double scale = arm.link(i).length / std::abs(lm.tip_value()[j]) / lm.count();
      q[arm.mode_index(i) + j] = 0.1 * scale * normal(gen);
      qd[arm.mode_index(i) + j] = 0.5 * scale * normal(gen);
    }
  }
}

// Complex evaluations through the templated pass.
VectorXc pass(const flexarm::Arm& arm, const VectorXc& q, const VectorXc& qd, const VectorXc& qdd, bool gravity) {
  flexarm::detail::PassResult<C> res;
  VectorXc out(arm.dof());
  flexarm::detail::recursive_pass(arm, res, q.data(), qd.data(), qdd.data(), gravity, out.data());
  return out;
}
VectorXc inverse_dynamics_c(const flexarm::Arm& arm, const VectorXc& q, const VectorXc& qd, const VectorXc& qdd) {
  return pass(arm, q, qd, qdd, true) + arm.stiffness_diagonal().cast<C>().cwiseProduct(q) +
         arm.damping_diagonal().cast<C>().cwiseProduct(qd);
}
VectorXc forward_dynamics_c(const flexarm::Arm& arm, const VectorXc& q, const VectorXc& qd, const VectorXc& tau) {
  const int N = arm.dof();
  const VectorXc zero = VectorXc::Zero(N);
  MatrixXc M(N, N);
  for (int k = 0; k < N; ++k) M.col(k) = pass(arm, q, zero, VectorXc::Unit(N, k), false);
  VectorXc rhs = -inverse_dynamics_c(arm, q, qd, zero);
  rhs.head(arm.n_links()) += tau;
  return M.partialPivLu().solve(rhs);  // LU: no conjugation (an LLT would conjugate)
}
VectorXc rk4_c(const flexarm::Arm& arm, const VectorXc& x, const VectorXc& u, double dt) {
  const int N = arm.dof();
  auto f = [&](const VectorXc& s) {
    VectorXc k(2 * N);
    k.head(N) = s.tail(N);
    k.tail(N) = forward_dynamics_c(arm, s.head(N), s.tail(N), u);
    return k;
  };
  const VectorXc k1 = f(x), k2 = f(x + 0.5 * dt * k1), k3 = f(x + 0.5 * dt * k2), k4 = f(x + dt * k3);
  return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

// Jacobian of g: R^m → C^p by complex step.
template <class G>
MatrixXd complex_step(G&& g, const VectorXd& x) {
  MatrixXd J;
  for (int k = 0; k < x.size(); ++k) {
    VectorXc xc = x.cast<C>();
    xc[k] += C(0.0, kStep);
    const VectorXc y = g(xc);
    if (k == 0) J.resize(y.size(), x.size());
    J.col(k) = y.imag() / kStep;
  }
  return J;
}

double rel_err(const MatrixXd& a, const MatrixXd& b) {
  const double scale = std::max(b.cwiseAbs().maxCoeff(), 1e-300);
  return (a - b).cwiseAbs().maxCoeff() / scale;
}

class DerivativesBothModels : public ::testing::TestWithParam<bool> {};

TEST_P(DerivativesBothModels, InverseDynamicsMatchComplexStep) {
  std::mt19937 gen(GetParam() ? 11 : 12);
  for (int trial = 0; trial < 12; ++trial) {
    const flexarm::Arm arm = random_arm(gen, GetParam());
    const int N = arm.dof();
    VectorXd q, qd, tau, qdd, unused;
    random_state(arm, gen, q, qd, tau);
    random_state(arm, gen, unused, qdd, tau);  // any q̈
    qdd *= 3.0;
    flexarm::DerivativeWorkspace dws(arm);
    MatrixXd dq(N, N), dqd(N, N);
    flexarm::inverse_dynamics_derivatives(arm, dws, q, qd, qdd, dq, dqd);
    const VectorXc qc = q.cast<C>(), qdc = qd.cast<C>(), qddc = qdd.cast<C>();
    const MatrixXd cq = complex_step([&](const VectorXc& x) { return inverse_dynamics_c(arm, x, qdc, qddc); }, q);
    const MatrixXd cqd = complex_step([&](const VectorXc& x) { return inverse_dynamics_c(arm, qc, x, qddc); }, qd);
    EXPECT_LT(rel_err(dq, cq), 1e-10) << "trial " << trial << " N " << N;
    EXPECT_LT(rel_err(dqd, cqd), 1e-10) << "trial " << trial << " N " << N;
    // The Workspace overload gives the same.
    flexarm::Workspace ws(arm);
    MatrixXd dq2(N, N), dqd2(N, N);
    flexarm::inverse_dynamics_derivatives(arm, ws, q, qd, qdd, dq2, dqd2);
    EXPECT_EQ((dq2 - dq).cwiseAbs().maxCoeff(), 0.0);
    EXPECT_EQ((dqd2 - dqd).cwiseAbs().maxCoeff(), 0.0);
  }
}

TEST_P(DerivativesBothModels, ForwardDynamicsMatchComplexStep) {
  std::mt19937 gen(GetParam() ? 21 : 22);
  for (int trial = 0; trial < 12; ++trial) {
    const flexarm::Arm arm = random_arm(gen, GetParam());
    const int N = arm.dof(), n = arm.n_links();
    VectorXd q, qd, tau;
    random_state(arm, gen, q, qd, tau);
    flexarm::DerivativeWorkspace dws(arm);
    VectorXd qdd(N);
    MatrixXd aq(N, N), av(N, N), au(N, n);
    flexarm::forward_dynamics_derivatives(arm, dws, q, qd, tau, qdd, aq, av, au);
    EXPECT_LT(rel_err(qdd, flexarm::forward_dynamics(arm, q, qd, tau)), 1e-12);
    const VectorXc qc = q.cast<C>(), qdc = qd.cast<C>(), tc = tau.cast<C>();
    const MatrixXd cq = complex_step([&](const VectorXc& x) { return forward_dynamics_c(arm, x, qdc, tc); }, q);
    const MatrixXd cv = complex_step([&](const VectorXc& x) { return forward_dynamics_c(arm, qc, x, tc); }, qd);
    const MatrixXd cu = complex_step([&](const VectorXc& x) { return forward_dynamics_c(arm, qc, qdc, x); }, tau);
    EXPECT_LT(rel_err(aq, cq), 1e-10) << "trial " << trial << " N " << N;
    EXPECT_LT(rel_err(av, cv), 1e-10) << "trial " << trial << " N " << N;
    EXPECT_LT(rel_err(au, cu), 1e-10) << "trial " << trial << " N " << N;
  }
}

TEST_P(DerivativesBothModels, Rk4StepDerivativesMatchComplexStep) {
  std::mt19937 gen(GetParam() ? 31 : 32);
  for (int trial = 0; trial < 6; ++trial) {
    const flexarm::Arm arm = random_arm(gen, GetParam());
    const int N = arm.dof(), n = arm.n_links();
    VectorXd q, qd, tau;
    random_state(arm, gen, q, qd, tau);
    VectorXd x(2 * N);
    x << q, qd;
    const double dt = 0.5 * flexarm::stable_step_limit(flexarm::Method::rk4, arm.max_angular_frequency());
    const double h = std::isfinite(dt) ? dt : 1e-3;
    flexarm::DerivativeWorkspace dws(arm);
    VectorXd x1(2 * N), x2(2 * N);
    MatrixXd A(2 * N, 2 * N), B(2 * N, n);
    flexarm::step_derivatives(arm, dws, x, tau, h, flexarm::Method::rk4, x1, A, B);
    flexarm::step(arm, dws, x, tau, h, flexarm::Method::rk4, x2);
    EXPECT_EQ((x1 - x2).cwiseAbs().maxCoeff(), 0.0);
    const VectorXc xc = x.cast<C>(), tc = tau.cast<C>();
    EXPECT_LT(rel_err(x1, rk4_c(arm, xc, tc, h).real()), 1e-12);
    const MatrixXd cA = complex_step([&](const VectorXc& s) { return rk4_c(arm, s, tc, h); }, x);
    const MatrixXd cB = complex_step([&](const VectorXc& s) { return rk4_c(arm, xc, s, h); }, tau);
    EXPECT_LT(rel_err(A, cA), 1e-10) << "trial " << trial << " N " << N;
    EXPECT_LT(rel_err(B, cB), 1e-10) << "trial " << trial << " N " << N;
  }
}

INSTANTIATE_TEST_SUITE_P(Models, DerivativesBothModels, ::testing::Values(false, true),
                         [](const auto& info) { return info.param ? "stiffened" : "linear"; });

// Semi-implicit Euler: q̇⁺ = q̇ + dt q̈, q⁺ = q + dt q̇⁺, by complex step.
TEST(Derivatives, SemiImplicitEulerStepMatchesComplexStep) {
  std::mt19937 gen(41);
  const flexarm::Arm arm = random_arm(gen, true);
  const int N = arm.dof(), n = arm.n_links();
  VectorXd q, qd, tau;
  random_state(arm, gen, q, qd, tau);
  VectorXd x(2 * N);
  x << q, qd;
  const double h = 1e-4;
  auto euler_c = [&](const VectorXc& s, const VectorXc& u) {
    VectorXc out(2 * N);
    out.tail(N) = s.tail(N) + h * forward_dynamics_c(arm, s.head(N), s.tail(N), u);
    out.head(N) = s.head(N) + h * out.tail(N);
    return out;
  };
  flexarm::DerivativeWorkspace dws(arm);
  VectorXd x1(2 * N);
  MatrixXd A(2 * N, 2 * N), B(2 * N, n);
  flexarm::step_derivatives(arm, dws, x, tau, h, flexarm::Method::semi_implicit_euler, x1, A, B, false);
  const VectorXc xc = x.cast<C>(), tc = tau.cast<C>();
  EXPECT_LT(rel_err(x1, euler_c(xc, tc).real()), 1e-13);
  EXPECT_LT(rel_err(A, complex_step([&](const VectorXc& s) { return euler_c(s, tc); }, x)), 1e-10);
  EXPECT_LT(rel_err(B, complex_step([&](const VectorXc& s) { return euler_c(xc, s); }, tau)), 1e-10);
}

// Rollout sensitivities against central differences of whole rollouts.
TEST(Derivatives, RolloutSensitivitiesMatchDifferencesOfRollouts) {
  std::mt19937 gen(51);
  const flexarm::Arm arm = random_arm(gen, true);
  const int N = arm.dof(), n = arm.n_links(), K = 4, kSub = 8;
  VectorXd q, qd, tau;
  random_state(arm, gen, q, qd, tau);
  VectorXd x0(2 * N);
  x0 << q, 0.1 * qd;
  MatrixXd U = MatrixXd::Random(K, n) * 0.5;
  const double dt = 0.01;
  const flexarm::Rollout r = flexarm::rollout(arm, x0, U, dt, flexarm::Method::rk4, kSub);
  ASSERT_EQ(r.states.rows(), K + 1);
  ASSERT_EQ(r.dxK_dU.cols(), K * n);
  // The states are those of repeated steps.
  flexarm::DerivativeWorkspace dws(arm);
  VectorXd x = x0, xn(2 * N);
  for (int k = 0; k < K; ++k)
    for (int s = 0; s < kSub; ++s) {
      flexarm::step(arm, dws, x, U.row(k).transpose(), dt / kSub, flexarm::Method::rk4, xn, false);
      x = xn;
    }
  EXPECT_LT(rel_err(r.states.row(K).transpose(), x), 1e-14);
  auto final_state = [&](const VectorXd& x0_, const MatrixXd& U_) {
    return VectorXd(flexarm::rollout(arm, x0_, U_, dt, flexarm::Method::rk4, kSub, false).states.row(K).transpose());
  };
  // Complex step of the whole rollout (exact) ...
  auto final_c = [&](const VectorXc& x0_, const MatrixXc& U_) {
    VectorXc s = x0_;
    for (int k = 0; k < K; ++k)
      for (int j = 0; j < kSub; ++j) s = rk4_c(arm, s, U_.row(k).transpose(), dt / kSub);
    return s;
  };
  const MatrixXc Uc = U.cast<C>();
  const MatrixXd cx = complex_step([&](const VectorXc& s) { return final_c(s, Uc); }, x0);
  const VectorXd u_flat = Eigen::Map<const VectorXd>(MatrixXd(U.transpose()).data(), K * n);  // row k: u_k
  const MatrixXd cu = complex_step(
      [&](const VectorXc& s) {
        MatrixXc Us(K, n);
        for (int k = 0; k < K; ++k) Us.row(k) = s.segment(k * n, n).transpose();
        return final_c(x0.cast<C>(), Us);
      },
      u_flat);
  EXPECT_LT(rel_err(r.dxK_dx0, cx), 1e-10);
  EXPECT_LT(rel_err(r.dxK_dU, cu), 1e-10);
  // ... and central differences of whole rollouts (the double code path end
  // to end), column by column against the column's own scale.
  const double e = 1e-5;
  for (int j = 0; j < 2 * N; ++j) {
    VectorXd p = x0, m = x0;
    p[j] += e;
    m[j] -= e;
    const VectorXd fd = (final_state(p, U) - final_state(m, U)) / (2 * e);
    EXPECT_LT(rel_err(r.dxK_dx0.col(j), fd), 1e-5) << "x0 column " << j;
  }
  for (int k = 0; k < K; ++k)
    for (int j = 0; j < n; ++j) {
      MatrixXd p = U, m = U;
      p(k, j) += e;
      m(k, j) -= e;
      const VectorXd fd = (final_state(x0, p) - final_state(x0, m)) / (2 * e);
      EXPECT_LT(rel_err(r.dxK_dU.col(k * n + j), fd), 1e-5) << "U column " << k * n + j;
    }
}

// Rigid pendulum hanging along +x (gravity (g, 0)), angle θ from the x axis:
// I θ̈ = τ − b θ̇ − (m g l/2 + m_p g l) sin θ, so
// A = [[0, 1], [−(m g l/2 + m_p g l) cos θ / I, −b / I]], B = [0, 1/I].
TEST(Derivatives, LinearisedPendulumIsTheClosedForm) {
  flexarm::Link link;
  link.length = 0.7;
  link.mass_per_length = 1.3;
  link.flexural_rigidity = 10.0;
  link.modes = 0;
  const double g = 9.81, b = 0.07, Jh = 0.02, mp = 0.4, Jp = 0.003;
  const flexarm::Arm arm({link}, {{0.0, Jh, b}}, {mp, Jp}, Eigen::Vector2d(g, 0.0));
  const double l = link.length, m = link.mass_per_length * l;
  const double I = m * l * l / 3.0 + Jh + mp * l * l + Jp;
  for (double theta : {0.0, 0.4, 1.3, -2.0}) {
    VectorXd q(1), qd(1), tau(1);
    q << theta;
    qd << 0.8;
    tau << 0.3;
    auto [A, B] = flexarm::linearize(arm, q, qd, tau);
    EXPECT_NEAR(A(0, 0), 0.0, 1e-15);
    EXPECT_NEAR(A(0, 1), 1.0, 1e-15);
    EXPECT_NEAR(A(1, 0), -(m * g * l / 2 + mp * g * l) * std::cos(theta) / I, 1e-13);
    EXPECT_NEAR(A(1, 1), -b / I, 1e-14);
    EXPECT_NEAR(B(1, 0), 1.0 / I, 1e-13);
  }
}

// One clamped link with its joint locked, at rest and straight: the modal
// rows of ∂f/∂δ are K and M_δδ = I (modes normalised with no tip body), so
// δ̈ = −M_δδ⁻¹ ∂f/∂δ δ = −diag(ω_j²) δ with ω_j = (β_j l)² √(EI / (ρ l⁴)),
// β_j l the roots of cos βl cosh βl = −1.
TEST(Derivatives, ClampedLinkWithJointLockedHasTheBeamFrequencies) {
  for (bool stiff : {false, true}) {
    flexarm::Link link;
    link.length = 0.9;
    link.mass_per_length = 0.6;
    link.flexural_rigidity = 4.0;
    link.modes = 3;
    const flexarm::Arm arm({link}, {{0.0, 0.05, 0.0}}, {}, Eigen::Vector2d::Zero(), stiff);
    const int N = arm.dof();
    VectorXd zero = VectorXd::Zero(N);
    flexarm::DerivativeWorkspace dws(arm);
    MatrixXd dq(N, N), dqd(N, N);
    flexarm::inverse_dynamics_derivatives(arm, dws, zero, zero, zero, dq, dqd);
    const MatrixXd M = flexarm::mass_matrix(arm, zero);
    const MatrixXd Alock = -M.bottomRightCorner(3, 3).lu().solve(dq.bottomRightCorner(3, 3));
    const double roots[3] = {1.8751040687119611, 4.6940911329741746, 7.8547574382376126};
    const double c = std::sqrt(link.flexural_rigidity / (link.mass_per_length * std::pow(link.length, 4)));
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        const double w2 = std::pow(roots[i] * roots[i] * c, 2);
        EXPECT_NEAR(Alock(i, j), i == j ? -w2 : 0.0, 1e-9 * w2) << i << "," << j << " stiff " << stiff;
      }
  }
}

TEST(Derivatives, BadInputsThrowNamingTheArgument) {
  std::mt19937 gen(61);
  const flexarm::Arm arm = random_arm(gen, true);
  const int N = arm.dof(), n = arm.n_links();
  flexarm::DerivativeWorkspace dws(arm);
  VectorXd q = VectorXd::Zero(N), x = VectorXd::Zero(2 * N), u = VectorXd::Zero(n), xn(2 * N);
  MatrixXd A(N, N), B(N, N), Bt(N, n);
  auto message = [](auto&& f) {
    try {
      f();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  EXPECT_NE(message([&] { flexarm::inverse_dynamics_derivatives(arm, dws, VectorXd::Zero(N + 1), q, q, A, B); }).find("q ="),
            std::string::npos);
  VectorXd bad = q;
  bad[0] = NAN;
  EXPECT_NE(message([&] { flexarm::forward_dynamics_derivatives(arm, dws, q, bad, u, A, B, Bt); }).find("qd[0]"),
            std::string::npos);
  EXPECT_NE(message([&] { flexarm::step(arm, dws, x, u, 0.0, flexarm::Method::rk4, xn); }).find("dt"),
            std::string::npos);
  EXPECT_NE(message([&] { flexarm::step(arm, dws, x, u, NAN, flexarm::Method::rk4, xn); }).find("dt"),
            std::string::npos);
  EXPECT_NE(message([&] { flexarm::step(arm, dws, x, u, 10.0, flexarm::Method::rk4, xn); }).find("unstable"),
            std::string::npos);
  EXPECT_NE(message([&] { flexarm::step(arm, dws, x, u, 1e-4, flexarm::Method::dopri5, xn); }).find("method"),
            std::string::npos);
  EXPECT_NE(message([&] { flexarm::rollout(arm, x, MatrixXd::Zero(3, n + 1), 0.01); }).find("U ="), std::string::npos);
  flexarm::Link other;
  other.length = 1.0;
  other.mass_per_length = 1.0;
  other.flexural_rigidity = 1.0;
  other.modes = N - 1;  // same N with one link, different shape
  const flexarm::Arm arm2({other}, {{0.0, 0.1, 0.0}});
  if (arm2.dof() == N && arm2.n_links() != n) {
    EXPECT_NE(message([&] { flexarm::inverse_dynamics_derivatives(arm2, dws, q, q, q, A, B); }).find("workspace"),
              std::string::npos);
  }
  // The same links with an elastic joint: one more coordinate and the same mode counts. The
  // workspace of the rigid-joint arm was taken for it (a heap overflow under ASan, garbage out).
  std::vector<flexarm::Hub> hubs = arm.hubs();
  flexarm::ElasticJoint joint;
  joint.stiffness = 5.0;
  joint.rotor_inertia = 1e-4;
  joint.gear_ratio = 10.0;
  hubs[0].joint = joint;
  const flexarm::Arm elastic(arm.links(), hubs, arm.payload(), arm.gravity(), arm.geometry());
  ASSERT_EQ(elastic.dof(), N + 1);
  EXPECT_FALSE(dws.fits(elastic));
  const VectorXd qe = VectorXd::Zero(N + 1), ue = VectorXd::Zero(n);
  MatrixXd Ae(N + 1, N + 1), Be(N + 1, N + 1), Bte(N + 1, n);
  EXPECT_NE(message([&] { flexarm::forward_dynamics_derivatives(elastic, dws, qe, qe, ue, Ae, Be, Bte); })
                .find("workspace"),
            std::string::npos);
}

}  // namespace
