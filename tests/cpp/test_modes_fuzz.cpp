// Fuzzing the mode solver over (μ, η, count): for random tip bodies spanning
// nine orders of magnitude, every root must be isolated (the Wittrick–Williams
// count steps by exactly one across it), be a sign change of the frequency
// equation, and give a mode shape that meets both tip conditions and the
// normalisation to round-off.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "flexarm/modes.hpp"

namespace {

double log_uniform_or_zero(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  if (u(rng) < 0.1) return 0.0;
  return std::pow(10.0, -6.0 + 9.0 * u(rng));  // 1e-6 .. 1e3
}

}  // namespace

TEST(ModesFuzz, RandomTipBodiesAndCounts) {
  std::mt19937_64 rng(20261213);
  std::uniform_int_distribution<int> count_dist(1, 30);
  for (int trial = 0; trial < 300; ++trial) {
    const double mu = log_uniform_or_zero(rng), eta = log_uniform_or_zero(rng);
    const int count = count_dist(rng);
    Eigen::VectorXd r = flexarm::frequency_roots(count, mu, eta);
    ASSERT_EQ(r.size(), count);
    for (int k = 0; k < count; ++k) {
      ASSERT_TRUE(std::isfinite(r[k]));
      if (k > 0) ASSERT_GT(r[k], r[k - 1]) << "mu=" << mu << " eta=" << eta;
      const double below = r[k] * (1.0 - 1e-10), above = r[k] * (1.0 + 1e-10);
      ASSERT_EQ(flexarm::count_roots_below(below, mu, eta), k) << "mu=" << mu << " eta=" << eta << " k=" << k;
      ASSERT_EQ(flexarm::count_roots_below(above, mu, eta), k + 1) << "mu=" << mu << " eta=" << eta;
      const double fb = flexarm::frequency_equation(r[k] * (1.0 - 1e-7), mu, eta);
      const double fa = flexarm::frequency_equation(r[k] * (1.0 + 1e-7), mu, eta);
      ASSERT_LE(fa * fb, 0.0) << "no sign change at root " << k << " mu=" << mu << " eta=" << eta;
    }
    // Physical link with this tip body: ρ l = 1.3, l = 0.8.
    flexarm::Link link;
    link.length = 0.8;
    link.mass_per_length = 1.3 / 0.8;
    link.flexural_rigidity = 2.0;
    link.modes = count;
    const double ml = mu * 1.3, jl = eta * 1.3 * 0.8 * 0.8;
    flexarm::LinkModes modes(link, ml, jl);
    for (int j = 0; j < count; ++j) {
      Eigen::Vector2d res = modes.tip_condition_residual(j);
      ASSERT_LT(res.maxCoeff(), 1e-12) << "mode " << j << " mu=" << mu << " eta=" << eta;
    }
    const Eigen::VectorXd& v = modes.tip_value();
    const Eigen::VectorXd& s = modes.tip_slope();
    Eigen::MatrixXd mass = modes.beam_mass_matrix() + ml * v * v.transpose() + jl * s * s.transpose();
    // Round-off, amplified by the conditioning of a mode whose tip slope is
    // pinned near zero by a large tip inertia (η λ³ up to ~1e8 here): the
    // shape coefficients carry errors of eps·(1 + η λ³) in the tip conditions.
    const double lmax = r[count - 1];
    const double conditioning = 1.0 + mu * lmax + eta * lmax * lmax * lmax;
    Eigen::MatrixXd err = (mass - Eigen::MatrixXd::Identity(count, count)).cwiseAbs();
    ASSERT_LT(err.maxCoeff(), 1e-13 + 1e-17 * conditioning) << "mu=" << mu << " eta=" << eta;
  }
}
