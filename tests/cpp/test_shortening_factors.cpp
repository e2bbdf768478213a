// The factored shortening field of links of many modes (docs/theory.md §8.9,
// shortening_terms.hpp) against the tensor form it replaces (the reference:
// ∫ρ H H and ∫ρ φ H contracted in full, add_stiffening_n / stiff_mass_terms),
// and its derivatives (dual numbers) against complex step through the whole model.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <complex>
#include <random>
#include <vector>

#include "flexarm/derivatives.hpp"
#include "flexarm/dynamics.hpp"
#include "mass_matrix_pass.hpp"

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using flexarm::LinkModes;

LinkModes modes_of(int m, double tip_mass, double tip_inertia) {
  flexarm::Link link;
  link.length = 0.6;
  link.mass_per_length = 0.4;
  link.flexural_rigidity = 3.0;
  link.modes = m;
  return LinkModes(link, tip_mass, tip_inertia, true);
}

double rel(const MatrixXd& a, const MatrixXd& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(b.cwiseAbs().maxCoeff(), 1e-300);
}

TEST(ShorteningFactors, ReproduceTheTensorsWithFewFunctions) {
  for (int m : {5, 8, 12, 20}) {
    const LinkModes lm = modes_of(m, 0.3, 0.002);
    const int R = lm.shortening_rank(), P = m * (m + 1) / 2;
    const MatrixXd& U = lm.shortening_factors_packed();  // R × P
    ASSERT_EQ(U.cols(), P);
    EXPECT_LE(R, P) << "m " << m;
    if (m >= 8) {  // the rank of the shortening field, not m²/2
      EXPECT_LT(R, P) << "m " << m;
      EXPECT_LE(R, 3 * m + 3) << "m " << m;
    }
    EXPECT_LT(rel(U.transpose() * U, lm.shortening_inertia()), 1e-13) << "m " << m;
    MatrixXd coupling(m, m * m);
    const MatrixXd T = lm.shortening_projection() * U;  // m × P
    for (int j = 0; j < m; ++j)
      for (int k = 0; k < m; ++k) coupling.col(j * m + k) = T.col(lm.pair_index()(j, k));
    EXPECT_LT(rel(coupling, lm.shortening_coupling()), 1e-13) << "m " << m;
    // The unpacked factors are the packed ones, symmetric in (j, k).
    const MatrixXd& F = lm.shortening_factors();
    for (int r = 0; r < R; ++r)
      for (int j = 0; j < m; ++j)
        for (int k = 0; k < m; ++k) ASSERT_EQ(F(j * R + r, k), U(r, lm.pair_index()(j, k)));
  }
}

// Random δ, rates, frame acceleration and rates through both forms of the pass
// terms and of the mass-matrix terms.
TEST(ShorteningFactors, OwnLinkTermsEqualTheTensorForm) {
  std::mt19937 gen(5);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int m : {5, 7, 12}) {
    const LinkModes lm = modes_of(m, 0.1, 0.0005);
    ASSERT_TRUE(flexarm::detail::factored_shortening(lm));
    const int P = m * (m + 1) / 2;
    for (int trial = 0; trial < 5; ++trial) {
      VectorXd d(m), dd(m), ddd(m);
      for (int j = 0; j < m; ++j) {
        const double scale = 0.05 / (1.0 + j);
        d[j] = scale * normal(gen);
        dd[j] = 20.0 * scale * normal(gen);
        ddd[j] = 400.0 * scale * normal(gen);
      }
      const flexarm::detail::V2<double> Af{normal(gen), normal(gen)};
      const double a1 = 3.0 * normal(gen), a2 = 10.0 * normal(gen);
      std::vector<double> s1(8 * m + 4 * P + 2 * m * m), s2(flexarm::detail::factored_pass_scratch(lm));
      std::vector<double> coords(flexarm::detail::shortening_coordinate_count(m, lm.shortening_rank()));
      std::vector<double> coords2(coords.size());
      VectorXd own1 = VectorXd::Zero(m), own2 = VectorXd::Zero(m);
      double I1 = 1.0, J1 = 0.0, K1 = 0.0, I2 = 1.0, J2 = 0.0, K2 = 0.0;
      flexarm::detail::add_stiffening_n<0>(lm, d.data(), dd.data(), ddd.data(), Af, a1, a2, s1.data(), own1.data(),
                                           I1, J1, K1);
      flexarm::detail::add_stiffening_factored(lm, d.data(), dd.data(), ddd.data(), Af, a1, a2, coords.data(), false,
                                               s2.data(), own2.data(), I2, J2, K2);
      EXPECT_LT(rel(own2, own1), 1e-12) << "m " << m;
      // Scalars against their own stiffening parts (I_u starts at 1).
      EXPECT_NEAR(I2, I1, 1e-12 * std::abs(I1 - 1.0)) << "m " << m;
      EXPECT_NEAR(J2, J1, 1e-12 * std::abs(J1)) << "m " << m;
      EXPECT_NEAR(K2, K1, 1e-12 * std::abs(K1)) << "m " << m;

      VectorXd Cd1(m), Cd2(m), b1(m), b2(m);
      MatrixXd g1(m, m), g2(m, m);
      std::vector<double> s3(flexarm::detail::factored_mass_scratch(lm));
      const auto r1 = flexarm::detail::stiff_mass_terms<0>(lm, d.data(), Cd1.data(), b1.data(), g1.data());
      const auto r2 =
          flexarm::detail::stiff_mass_terms_factored(lm, d.data(), Cd2.data(), b2.data(), g2.data(), coords2.data(),
                                                     s3.data());
      // The mass matrix leaves the coordinates the pass computes.
      EXPECT_EQ(coords2, coords);
      // ... and the pass from them (cached) gives the same terms.
      VectorXd own3 = VectorXd::Zero(m);
      double I3 = 1.0, J3 = 0.0, K3 = 0.0;
      flexarm::detail::add_stiffening_factored(lm, d.data(), dd.data(), ddd.data(), Af, a1, a2, coords2.data(), true,
                                               s2.data(), own3.data(), I3, J3, K3);
      EXPECT_EQ(own3, own2);
      EXPECT_LT(rel(Cd2, Cd1), 1e-14);
      EXPECT_LT(rel(b2, b1), 1e-12) << "m " << m;
      // gram is row major, upper triangle (j >= i): the lower one of the column-major view.
      const MatrixXd l1 = g1.triangularView<Eigen::Lower>(), l2 = g2.triangularView<Eigen::Lower>();
      EXPECT_LT(rel(l2, l1), 1e-12) << "m " << m;
      EXPECT_NEAR(r2.first, r1.first, 1e-14 * std::abs(r1.first));
      EXPECT_NEAR(r2.second, r1.second, 1e-12 * std::abs(r1.second)) << "m " << m;
    }
  }
}

// An arm of 6 and 5 modes (both links factored), stiffened, with gravity.
flexarm::Arm many_mode_arm() {
  std::vector<flexarm::Link> links(2);
  links[0].length = 0.6;
  links[0].mass_per_length = 0.5;
  links[0].flexural_rigidity = 4.0;
  links[0].modes = 6;
  links[1].length = 0.4;
  links[1].mass_per_length = 0.3;
  links[1].flexural_rigidity = 2.0;
  links[1].modes = 5;
  links[0].damping_ratio = links[1].damping_ratio = {0.02};
  std::vector<flexarm::Hub> hubs = {{0.0, 0.01, 0.05}, {0.5, 0.004, 0.02}};
  return flexarm::Arm(links, hubs, {0.2, 0.001}, Eigen::Vector2d(1.0, -9.81), true);
}

void bent_state(const flexarm::Arm& arm, VectorXd& q, VectorXd& qd, VectorXd& tau) {
  const int N = arm.dof();
  q.resize(N);
  qd.resize(N);
  tau = Eigen::Vector2d(0.3, -0.2);
  for (int k = 0; k < N; ++k) {
    q[k] = 0.7 * std::sin(1.0 + 2.0 * k);
    qd[k] = 1.5 * std::cos(0.5 + 3.0 * k);
  }
  for (int i = 0; i < arm.n_links(); ++i)
    for (int j = 0; j < arm.mode_count(i); ++j) {
      const int k = arm.mode_index(i) + j;
      q[k] *= 0.02 / (1.0 + j * j);  // tip slopes of a few per cent
      qd[k] *= 0.3 / (1.0 + j);
    }
}

using C = std::complex<double>;
using VectorXc = Eigen::VectorXcd;

VectorXc forward_dynamics_c(const flexarm::Arm& arm, const VectorXc& q, const VectorXc& qd, const VectorXc& tau) {
  const int N = arm.dof();
  flexarm::detail::PassResult<C> res;
  const VectorXc zero = VectorXc::Zero(N);
  Eigen::MatrixXcd M(N, N);
  flexarm::detail::mass_matrix(arm, arm.parameters(), res, q.data(), M);
  VectorXc bias(N);
  flexarm::detail::recursive_pass(arm, res, q.data(), qd.data(), zero.data(), true, bias.data());
  VectorXc rhs = -bias - arm.stiffness_diagonal().cast<C>().cwiseProduct(q) -
                 arm.damping_diagonal().cast<C>().cwiseProduct(qd);
  rhs.head(arm.n_links()) += tau;
  return M.partialPivLu().solve(rhs);  // LU: no conjugation
}

TEST(ShorteningFactors, ForwardDynamicsDerivativesMatchComplexStep) {
  const flexarm::Arm arm = many_mode_arm();
  ASSERT_TRUE(flexarm::detail::factored_shortening(arm.modes(0)));
  ASSERT_TRUE(flexarm::detail::factored_shortening(arm.modes(1)));
  const int N = arm.dof(), n = arm.n_links();
  VectorXd q, qd, tau;
  bent_state(arm, q, qd, tau);
  flexarm::DerivativeWorkspace dws(arm);
  VectorXd qdd(N);
  MatrixXd aq(N, N), av(N, N), au(N, n);
  flexarm::forward_dynamics_derivatives(arm, dws, q, qd, tau, qdd, aq, av, au);
  EXPECT_LT(rel(qdd, flexarm::forward_dynamics(arm, q, qd, tau)), 1e-12);
  EXPECT_LT(rel(forward_dynamics_c(arm, q.cast<C>(), qd.cast<C>(), tau.cast<C>()).real(), qdd), 1e-11);
  const double h = 1e-30;
  MatrixXd cq(N, N), cv(N, N);
  for (int k = 0; k < N; ++k) {
    VectorXc x = q.cast<C>(), v = qd.cast<C>();
    x[k] += C(0.0, h);
    cq.col(k) = forward_dynamics_c(arm, x, qd.cast<C>(), tau.cast<C>()).imag() / h;
    v[k] += C(0.0, h);
    cv.col(k) = forward_dynamics_c(arm, q.cast<C>(), v, tau.cast<C>()).imag() / h;
  }
  EXPECT_LT(rel(aq, cq), 1e-10);
  EXPECT_LT(rel(av, cv), 1e-10);
}

// M from the composite inertias equals the columns of the pass (both factored):
// the two evaluations of the axial inertia agree.
TEST(ShorteningFactors, MassMatrixIsThePassColumns) {
  const flexarm::Arm arm = many_mode_arm();
  const int N = arm.dof();
  VectorXd q, qd, tau;
  bent_state(arm, q, qd, tau);
  const MatrixXd M = flexarm::mass_matrix(arm, q);
  flexarm::detail::PassResult<double> res;
  const VectorXd zero = VectorXd::Zero(N);
  MatrixXd cols(N, N);
  VectorXd out(N);
  for (int k = 0; k < N; ++k) {
    const VectorXd e = VectorXd::Unit(N, k);
    flexarm::detail::recursive_pass(arm, res, q.data(), zero.data(), e.data(), false, out.data());
    cols.col(k) = out;
  }
  EXPECT_LT(rel(cols, M), 1e-13);
}

}  // namespace
