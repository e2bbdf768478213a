// The parameters π the equations are linear in (docs/theory.md §17,
// parameters.hpp). Every term of M q̈ + h + K q + D q̇ + G is linear and
// homogeneous in π for a fixed mode basis (gravity given), so
//   f(π) = Y π,  f(π + t e_k) − f(π) = t Y_k  (exactly linear in t),
// which fails as soon as one value is read from the arm instead of from π.
// The dual-number instantiation with π itself as the scalar type gives Y by
// forward differentiation; it must agree with the differences.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <complex>
#include <random>
#include <vector>

#include "dual.hpp"
#include "flexarm/arm.hpp"
#include "flexarm/dynamics.hpp"
#include "mass_matrix_pass.hpp"

namespace {

using Eigen::VectorXd;

flexarm::Arm test_arm(bool stiffening) {
  std::vector<flexarm::Link> links(3);
  const double l[] = {0.7, 0.5, 0.4}, rho[] = {1.3, 0.8, 0.5}, ei[] = {40.0, 12.0, 6.0};
  const int m[] = {3, 0, 2};
  for (int i = 0; i < 3; ++i) {
    links[i].length = l[i];
    links[i].mass_per_length = rho[i];
    links[i].flexural_rigidity = ei[i];
    links[i].modes = m[i];
    links[i].damping_ratio = {0.01 * (i + 1)};
  }
  std::vector<flexarm::Hub> hubs = {{0.6, 0.011, 0.1}, {0.4, 0.006, 0.2}, {0.3, 0.004, 0.05}};
  return flexarm::Arm(links, hubs, {0.25, 0.003}, Eigen::Vector2d(1.5, -9.81), stiffening);
}

// M(π) q̈ + h + G + K q + D q̇ with π given (double).
VectorXd full_force(const flexarm::Arm& arm, const flexarm::ArmParameters<double>& par, const VectorXd& q,
                    const VectorXd& qd, const VectorXd& qdd) {
  flexarm::detail::PassResult<double> res;
  res.resize(arm);
  VectorXd f(arm.dof()), kd(arm.dof());
  flexarm::detail::recursive_pass(arm, par, res, q.data(), qd.data(), qdd.data(), true, f.data());
  flexarm::detail::stiffness_damping_forces(arm, par, q.data(), qd.data(), kd.data());
  return f + kd;
}

void random_state(const flexarm::Arm& arm, std::mt19937& gen, VectorXd& q, VectorXd& qd, VectorXd& qdd) {
  std::normal_distribution<double> normal(0.0, 1.0);
  q.resize(arm.dof());
  qd.resize(arm.dof());
  qdd.resize(arm.dof());
  for (int k = 0; k < arm.dof(); ++k) {
    const double s = k < arm.n_links() ? 1.0 : 0.03;
    q[k] = s * normal(gen);
    qd[k] = s * normal(gen);
    qdd[k] = normal(gen);
  }
}

}  // namespace

TEST(Parameters, LayoutNamesAndNominalValues) {
  const flexarm::Arm arm = test_arm(false);
  const auto& par = arm.parameters();
  // 3 links: (2 + m_i) each, 3 hubs × 3, payload 2.
  EXPECT_EQ(par.size(), (2 + 3) + (2 + 0) + (2 + 2) + 9 + 2);
  const auto names = arm.parameter_names();
  ASSERT_EQ(static_cast<int>(names.size()), par.size());
  EXPECT_EQ(names[0], "links[0].density_scale");
  EXPECT_EQ(names[par.modal_damping_index(2, 1)], "links[2].modal_damping[1]");
  EXPECT_EQ(names[par.payload_inertia_index()], "payload.inertia");
  EXPECT_DOUBLE_EQ(par.density_scale(1), 1.0);
  EXPECT_DOUBLE_EQ(par.rigidity_scale(2), 1.0);
  EXPECT_DOUBLE_EQ(par.hub_friction(1), 0.2);
  EXPECT_DOUBLE_EQ(par.payload_mass(), 0.25);
  // c_ij = 2 ζ_ij ω_ij, and D and K come from π.
  EXPECT_DOUBLE_EQ(par.modal_damping(0, 2), 2.0 * 0.01 * arm.modes(0).omega()[2]);
  EXPECT_DOUBLE_EQ(arm.damping_diagonal()[arm.mode_index(2) + 1], par.modal_damping(2, 1));
  EXPECT_EQ(arm.parameter_vector().size(), par.size());
}

TEST(Parameters, EquationsAreLinearAndHomogeneousInPi) {
  for (bool stiffening : {false, true}) {
    const flexarm::Arm arm = test_arm(stiffening);
    const auto& nominal = arm.parameters();
    std::mt19937 gen(3);
    VectorXd q, qd, qdd;
    random_state(arm, gen, q, qd, qdd);
    const VectorXd f0 = full_force(arm, nominal, q, qd, qdd);
    // The nominal π through the view is the arm's own inverse dynamics.
    const VectorXd id = flexarm::inverse_dynamics(arm, q, qd, qdd);
    EXPECT_LT((f0 - id).cwiseAbs().maxCoeff(), 1e-14 * id.cwiseAbs().maxCoeff());
    // f(π) = Σ_k π_k Y_k with Y_k = f(π + e_k) − f(π), and each column is
    // exactly linear: f(π + 2 e_k) − f(π + e_k) = Y_k.
    VectorXd sum = VectorXd::Zero(arm.dof());
    for (int k = 0; k < nominal.size(); ++k) {
      auto p1 = nominal, p2 = nominal;
      p1[k] += 1.0;
      p2[k] += 2.0;
      const VectorXd Yk = full_force(arm, p1, q, qd, qdd) - f0;
      const VectorXd Yk2 = full_force(arm, p2, q, qd, qdd) - full_force(arm, p1, q, qd, qdd);
      EXPECT_LT((Yk - Yk2).cwiseAbs().maxCoeff(), 1e-11 * (1.0 + f0.cwiseAbs().maxCoeff())) << "parameter " << k;
      sum += nominal[k] * Yk;
    }
    EXPECT_LT((sum - f0).cwiseAbs().maxCoeff(), 1e-11 * f0.cwiseAbs().maxCoeff()) << "stiffening " << stiffening;
  }
}

TEST(Parameters, MassMatrixReadsThePassParameters) {
  for (bool stiffening : {false, true}) {
    const flexarm::Arm arm = test_arm(stiffening);
    auto par = arm.parameters();
    for (int k = 0; k < par.size(); ++k) par[k] *= 1.0 + 0.1 * (k % 5);  // some other π
    std::mt19937 gen(11);
    VectorXd q, qd, qdd;
    random_state(arm, gen, q, qd, qdd);
    flexarm::detail::PassResult<double> res;
    res.resize(arm);
    Eigen::MatrixXd M(arm.dof(), arm.dof());
    flexarm::detail::mass_matrix(arm, par, res, q.data(), M);
    const VectorXd zero = VectorXd::Zero(arm.dof());
    VectorXd Mqdd(arm.dof());
    flexarm::detail::recursive_pass(arm, par, res, q.data(), zero.data(), qdd.data(), false, Mqdd.data());
    EXPECT_LT((M * qdd - Mqdd).cwiseAbs().maxCoeff(), 1e-13 * Mqdd.cwiseAbs().maxCoeff());
  }
}

TEST(Parameters, DualNumbersOverPiGiveTheRegressor) {
  using D = flexarm::detail::Dual<4>;
  const flexarm::Arm arm = test_arm(true);
  const auto& nominal = arm.parameters();
  std::mt19937 gen(5);
  VectorXd q, qd, qdd;
  random_state(arm, gen, q, qd, qdd);
  const VectorXd f0 = full_force(arm, nominal, q, qd, qdd);
  // Four parameters of different kinds: a density scale, a rigidity scale, a hub inertia, the payload mass.
  const int picks[4] = {nominal.density_scale_index(2), nominal.rigidity_scale_index(0), nominal.hub_inertia_index(1),
                        nominal.payload_mass_index()};
  flexarm::ArmParameters<D> par = nominal.cast<D>();
  for (int c = 0; c < 4; ++c) par[picks[c]].d[c] = 1.0;
  std::vector<D> xq(arm.dof()), xqd(arm.dof()), xqdd(arm.dof()), out(arm.dof()), kd(arm.dof());
  for (int k = 0; k < arm.dof(); ++k) {
    xq[k] = D(q[k]);
    xqd[k] = D(qd[k]);
    xqdd[k] = D(qdd[k]);
  }
  flexarm::detail::PassResult<D> res;
  res.resize(arm);
  flexarm::detail::recursive_pass(arm, par, res, xq.data(), xqd.data(), xqdd.data(), true, out.data());
  flexarm::detail::stiffness_damping_forces(arm, par, xq.data(), xqd.data(), kd.data());
  for (int c = 0; c < 4; ++c) {
    auto p1 = nominal;
    p1[picks[c]] += 1.0;
    const VectorXd Yk = full_force(arm, p1, q, qd, qdd) - f0;
    for (int r = 0; r < arm.dof(); ++r) {
      EXPECT_NEAR(out[r].v + kd[r].v, f0[r], 1e-12 * (1.0 + std::abs(f0[r])));
      EXPECT_NEAR(out[r].d[c] + kd[r].d[c], Yk[r], 1e-10 * (1.0 + Yk.cwiseAbs().maxCoeff())) << c << " " << r;
    }
  }
}

// The elementary functions exact link geometry needs for every scalar: sqrt and asin of a
// dual number against their closed-form derivatives (and a complex step of asin).
TEST(DualNumbers, SqrtAndAsinCarryTheirDerivatives) {
  using D = flexarm::detail::Dual<2>;
  for (double x : {0.01, 0.3, -0.7, 0.95}) {
    D a(x);
    a.d[0] = 1.0;
    a.d[1] = -2.0;
    const D s = asin(a);
    EXPECT_DOUBLE_EQ(s.v, std::asin(x));
    EXPECT_NEAR(s.d[0], 1.0 / std::sqrt(1.0 - x * x), 1e-14 / std::sqrt(1.0 - x * x));
    EXPECT_NEAR(s.d[1], -2.0 / std::sqrt(1.0 - x * x), 1e-13 / std::sqrt(1.0 - x * x));
    const double h = 1e-30;
    EXPECT_NEAR(s.d[0], std::asin(std::complex<double>(x, h)).imag() / h, 1e-13 / std::sqrt(1.0 - x * x));
    if (x > 0) {
      const D r = sqrt(a);
      EXPECT_NEAR(r.d[0], 0.5 / std::sqrt(x), 1e-14 / std::sqrt(x));
    }
  }
}
