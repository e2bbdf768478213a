// The operation tape (cpp/src/tape.hpp, tape_model.cpp) that flexarm.casadi
// replays on casadi.SX: recorded once at no particular state, evaluated in
// double it must be the templated pass at every state (no recorded branch on
// data), bit for bit where nothing but the recording differs, and the
// recorded forward dynamics must be the library's forward dynamics (its M
// comes from the separate composite-inertia routine) to round-off.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <random>
#include <vector>

#include "flexarm/arm.hpp"
#include "flexarm/dynamics.hpp"
#include "dual.hpp"
#include "mass_matrix_pass.hpp"
#include "recursive_pass.hpp"
#include "tape_model.hpp"

namespace {

using flexarm::detail::Rec;
using flexarm::detail::Tape;

flexarm::Arm make_arm(const std::vector<int>& modes, bool stiff) {
  std::vector<flexarm::Link> links;
  std::vector<flexarm::Hub> hubs;
  for (std::size_t i = 0; i < modes.size(); ++i) {
    flexarm::Link l;
    l.length = 0.5 + 0.1 * i;
    l.mass_per_length = 0.7 + 0.2 * i;
    l.flexural_rigidity = 3.0 + 2.0 * i;
    l.modes = modes[i];
    l.damping_ratio = {0.02};
    links.push_back(l);
    hubs.push_back({i == 0 ? 0.0 : 0.4, 0.01, 0.05});
  }
  return flexarm::Arm(links, hubs, {0.2, 1e-3}, Eigen::Vector2d(0.0, -9.81), stiff);
}

Eigen::VectorXd random_vector(std::mt19937& gen, int n, double s) {
  std::uniform_real_distribution<double> u(-s, s);
  Eigen::VectorXd v(n);
  for (int k = 0; k < n; ++k) v[k] = u(gen);
  return v;
}

class TapeTest : public ::testing::TestWithParam<std::tuple<std::vector<int>, bool>> {};

TEST_P(TapeTest, InverseDynamicsIsThePassAtEveryState) {
  const auto& [modes, stiff] = GetParam();
  const flexarm::Arm arm = make_arm(modes, stiff);
  const int N = arm.dof();
  const Tape tape = flexarm::detail::record_model(arm, "inverse_dynamics", false);
  ASSERT_EQ(static_cast<int>(tape.inputs.size()), 3 * N);
  std::mt19937 gen(7);
  flexarm::detail::PassResult<double> res;
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::VectorXd q = random_vector(gen, N, 1.0), qd = random_vector(gen, N, 2.0),
                          qdd = random_vector(gen, N, 3.0);
    std::vector<double> in(3 * N);
    for (int k = 0; k < N; ++k) in[k] = q[k], in[N + k] = qd[k], in[2 * N + k] = qdd[k];
    const std::vector<double> out = tape.evaluate(in);
    std::vector<double> ref(N);
    flexarm::detail::recursive_pass(arm, res, q.data(), qd.data(), qdd.data(), true, ref.data());
    for (int k = 0; k < N; ++k) {
      const double expect = ref[k] + (arm.stiffness_diagonal()[k] * q[k] + arm.damping_diagonal()[k] * qd[k]);
      EXPECT_EQ(out[k], expect) << "row " << k;  // the same operations in the same order
    }
    // And the library's inverse dynamics (the linear model's production path is separate code).
    const Eigen::VectorXd lib = flexarm::inverse_dynamics(arm, q, qd, qdd);
    for (int k = 0; k < N; ++k) EXPECT_NEAR(out[k], lib[k], 1e-12 * (1.0 + lib.cwiseAbs().maxCoeff()));
  }
}

TEST_P(TapeTest, ForwardDynamicsIsTheLibrarys) {
  const auto& [modes, stiff] = GetParam();
  const flexarm::Arm arm = make_arm(modes, stiff);
  const int N = arm.dof(), n = arm.n_links();
  const Tape tape = flexarm::detail::record_model(arm, "forward_dynamics", false);
  std::mt19937 gen(11);
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::VectorXd q = random_vector(gen, N, 0.3), qd = random_vector(gen, N, 1.0),
                          tau = random_vector(gen, n, 1.0);
    std::vector<double> in(2 * N + n);
    for (int k = 0; k < N; ++k) in[k] = q[k], in[N + k] = qd[k];
    for (int k = 0; k < n; ++k) in[2 * N + k] = tau[k];
    const std::vector<double> out = tape.evaluate(in);
    const Eigen::VectorXd ref = flexarm::forward_dynamics(arm, q, qd, tau);
    const double scale = ref.cwiseAbs().maxCoeff();
    for (int k = 0; k < N; ++k) EXPECT_NEAR(out[k], ref[k], 1e-11 * scale) << "row " << k;
  }
}

// With parameters, π and gravity are inputs: the tape at any other π and g is
// the templated pass with that π (on an arm with that gravity), and the tape's
// derivative with respect to each π_k (a difference: the equations are linear
// in π) equals the dual-number derivative through the templated pass.
TEST_P(TapeTest, ParametersAreInputs) {
  const auto& [modes, stiff] = GetParam();
  const flexarm::Arm arm = make_arm(modes, stiff);
  const int N = arm.dof();
  const Tape tape = flexarm::detail::record_model(arm, "inverse_dynamics", true);
  const int P = arm.parameters().size();
  ASSERT_EQ(static_cast<int>(tape.inputs.size()), 3 * N + 2 + P);
  std::mt19937 gen(3);
  const Eigen::VectorXd q = random_vector(gen, N, 1.0), qd = random_vector(gen, N, 2.0),
                        qdd = random_vector(gen, N, 3.0);
  std::uniform_real_distribution<double> u(0.5, 1.5);
  flexarm::ArmParameters<double> pi = arm.parameters();
  for (int k = 0; k < P; ++k) pi[k] = pi[k] * u(gen) + 0.01 * u(gen);  // another arm of the same basis
  const Eigen::Vector2d g(0.3, -7.0);
  std::vector<double> in(3 * N + 2 + P);
  for (int k = 0; k < N; ++k) in[k] = q[k], in[N + k] = qd[k], in[2 * N + k] = qdd[k];
  in[3 * N] = g.x();
  in[3 * N + 1] = g.y();
  for (int k = 0; k < P; ++k) in[3 * N + 2 + k] = pi[k];
  const std::vector<double> out = tape.evaluate(in);
  const flexarm::Arm arm_g = arm.with_gravity(g);
  flexarm::detail::PassResult<double> res;
  std::vector<double> ref(N), kd(N);
  flexarm::detail::recursive_pass(arm_g, pi, res, q.data(), qd.data(), qdd.data(), true, ref.data());
  flexarm::detail::stiffness_damping_forces(arm_g, pi, q.data(), qd.data(), kd.data());
  double scale = 0.0;
  for (int k = 0; k < N; ++k) scale = std::max(scale, std::abs(ref[k]));
  for (int k = 0; k < N; ++k) EXPECT_NEAR(out[k], ref[k] + kd[k], 1e-13 * scale) << "row " << k;
  // ∂/∂π_k by dual numbers through the pass, at the arm's own π.
  using D = flexarm::detail::Dual<1>;
  std::vector<D> qD(q.data(), q.data() + N), qdD(qd.data(), qd.data() + N), qddD(qdd.data(), qdd.data() + N);
  std::vector<D> outD(N), kdD(N);
  flexarm::detail::PassResult<D> resD;
  for (int k = 0; k < P; ++k) {
    flexarm::ArmParameters<D> piD = arm.parameters().cast<D>();
    piD[k].d[0] = 1.0;
    flexarm::detail::recursive_pass(arm, piD, resD, qD.data(), qdD.data(), qddD.data(), true, outD.data());
    flexarm::detail::stiffness_damping_forces(arm, piD, qD.data(), qdD.data(), kdD.data());
    std::vector<double> lo = in, hi = in;
    lo[3 * N] = hi[3 * N] = arm.gravity().x();
    lo[3 * N + 1] = hi[3 * N + 1] = arm.gravity().y();
    for (int j = 0; j < P; ++j) lo[3 * N + 2 + j] = hi[3 * N + 2 + j] = arm.parameters()[j];
    hi[3 * N + 2 + k] += 1.0;  // linear in π: the difference is the derivative
    const std::vector<double> a = tape.evaluate(lo), b = tape.evaluate(hi);
    for (int r = 0; r < N; ++r)
      EXPECT_NEAR(b[r] - a[r], outD[r].d[0] + kdD[r].d[0], 1e-12 * (scale + std::abs(a[r])))
          << arm.parameter_names()[k] << ", row " << r;
  }
}

INSTANTIATE_TEST_SUITE_P(Arms, TapeTest,
                         ::testing::Combine(::testing::Values(std::vector<int>{0}, std::vector<int>{2, 2},
                                                              std::vector<int>{3, 0, 1}, std::vector<int>{5}),
                                            ::testing::Bool()));

TEST(Tape, FoldsConstantsSimplifiesAndSharesNodes) {
  Tape tape;
  flexarm::detail::TapeScope scope(tape);
  const Rec x = Rec::input(), y = Rec::input();
  const Rec a = x * y, b = y * x;  // commutative: one node
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ((x * 1.0).id, x.id);
  EXPECT_TRUE((x * 0.0).is(0.0));
  EXPECT_EQ((x + 0.0).id, x.id);
  EXPECT_TRUE((Rec(2.0) * Rec(3.0)).is(6.0));
  EXPECT_EQ(sin(x).id, sin(x).id);
  const Rec s = sqrt(x), t = asin(y);
  tape.outputs = {(a + s - t / y).node()};
  tape.prune();
  const std::vector<double> out = tape.evaluate({0.25, 0.5});
  EXPECT_DOUBLE_EQ(out[0], 0.25 * 0.5 + std::sqrt(0.25) - std::asin(0.5) / 0.5);
}

TEST(Tape, RefusesUnknownKindsAndPoints) {
  const flexarm::Arm arm = make_arm({2}, true);
  EXPECT_THROW(flexarm::detail::record_model(arm, "jacobian", false), std::invalid_argument);
  EXPECT_THROW(flexarm::detail::record_model(arm, "point", false, 1, 0.1), std::invalid_argument);
  EXPECT_THROW(flexarm::detail::record_model(arm, "point", false, 0, 2.0), std::invalid_argument);
}

}  // namespace
