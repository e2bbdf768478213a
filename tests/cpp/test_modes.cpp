// Mode solver (docs/theory.md §5) against published values and the boundary
// conditions themselves.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

#include "flexarm/modes.hpp"

using flexarm::frequency_roots;

TEST(FrequencyRoots, ClampedFreeTextbookValues) {
  // Blevins, Formulas for natural frequency and mode shape, table 8-1.
  const double expected[] = {1.87510407, 4.69409113, 7.85475744, 10.99554073, 14.13716839};
  Eigen::VectorXd r = frequency_roots(5);
  for (int k = 0; k < 5; ++k) EXPECT_NEAR(r[k], expected[k], 1e-8) << k;
  // Asymptotically λ_k = (k − 1/2)π to within e^{−λ}.
  Eigen::VectorXd r30 = frequency_roots(30);
  for (int k = 10; k < 30; ++k) EXPECT_NEAR(r30[k], (k + 0.5) * M_PI, 1e-12) << k;
}

TEST(FrequencyRoots, PublishedTipMassValues) {
  // μ = 1, η = 0: λ² = 1.557298, 16.25009, 50.89584, 105.1983, 179.2320.
  const double lam2[] = {1.557298, 16.25009, 50.89584, 105.1983, 179.2320};
  Eigen::VectorXd r = frequency_roots(5, 1.0, 0.0);
  for (int k = 0; k < 5; ++k) EXPECT_NEAR(r[k] * r[k] / lam2[k], 1.0, 2e-6) << k;
}

TEST(FrequencyRoots, RootsAreSimpleIncreasingAndZeroesOfTheEquation) {
  for (double mu : {0.0, 1e-3, 0.5, 10.0, 1e3})
    for (double eta : {0.0, 1e-3, 0.5, 10.0, 1e3}) {
      Eigen::VectorXd r = frequency_roots(30, mu, eta);
      for (int k = 0; k < 30; ++k) {
        if (k > 0) EXPECT_GT(r[k], r[k - 1]);
        // Exactly k roots below r_k, k + 1 just above it.
        EXPECT_EQ(flexarm::count_roots_below(r[k] * (1 - 1e-9), mu, eta), k);
        EXPECT_EQ(flexarm::count_roots_below(r[k] * (1 + 1e-9), mu, eta), k + 1);
      }
    }
}

TEST(FrequencyRoots, LargeTipMassGivesTheSpringMassLimit) {
  // A heavy point mass on a light cantilever: ω² = 3EI/(M l³), i.e. λ⁴ = 3/μ.
  const double mu = 1e3;
  Eigen::VectorXd r = frequency_roots(1, mu, 0.0);
  EXPECT_NEAR(std::pow(r[0], 4) * mu / 3.0, 1.0, 2e-3);
}

TEST(LinkModes, BoundaryConditionsAndOrthonormalityFor30Modes) {
  flexarm::Link link;
  link.length = 0.7;
  link.mass_per_length = 2.3;
  link.flexural_rigidity = 5.0;
  link.modes = 30;
  for (auto [ml, jl] : {std::pair{0.0, 0.0}, {1.0, 0.0}, {0.0, 0.05}, {0.8, 0.02}}) {
    flexarm::LinkModes modes(link, ml, jl);
    for (int j = 0; j < 30; ++j) {
      Eigen::Vector2d res = modes.tip_condition_residual(j);
      EXPECT_LT(res[0], 1e-13) << j;
      EXPECT_LT(res[1], 1e-13) << j;
      EXPECT_NEAR(modes.shape(j, 0.0, 0), 0.0, 1e-13);
      EXPECT_NEAR(modes.shape(j, 0.0, 1) / modes.beta()[j], 0.0, 1e-13);
      EXPECT_GT(modes.tip_value()[j], 0.0);
    }
    const Eigen::VectorXd& v = modes.tip_value();
    const Eigen::VectorXd& s = modes.tip_slope();
    Eigen::MatrixXd mass = modes.beam_mass_matrix() + ml * v * v.transpose() + jl * s * s.transpose();
    EXPECT_LT((mass - Eigen::MatrixXd::Identity(30, 30)).cwiseAbs().maxCoeff(), 1e-12);
    Eigen::MatrixXd k = modes.beam_stiffness_matrix();
    Eigen::VectorXd w2 = modes.omega().array().square();
    EXPECT_LT((k - Eigen::MatrixXd(w2.asDiagonal())).cwiseAbs().maxCoeff() / w2.maxCoeff(), 1e-13);
  }
}

TEST(LinkModes, RigidLinkHasNoModes) {
  flexarm::Link link;
  link.modes = 0;
  flexarm::LinkModes modes(link, 1.0, 1.0);
  EXPECT_EQ(modes.count(), 0);
  EXPECT_EQ(modes.mass_integral().size(), 0);
}

TEST(LinkModes, BadInputThrowsInvalidArgumentNamingTheField) {
  flexarm::Link link;
  link.length = -1.0;
  try {
    flexarm::LinkModes modes(link, 0.0, 0.0);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("length"), std::string::npos) << e.what();
  }
  link.length = 1.0;
  link.flexural_rigidity = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(flexarm::LinkModes(link, 0.0, 0.0), std::invalid_argument);
  link.flexural_rigidity = 1.0;
  link.modes = -1;
  EXPECT_THROW(flexarm::LinkModes(link, 0.0, 0.0), std::invalid_argument);
  link.modes = 2;
  EXPECT_THROW(flexarm::LinkModes(link, -1.0, 0.0), std::invalid_argument);
  EXPECT_THROW(frequency_roots(-1), std::invalid_argument);
  EXPECT_THROW(frequency_roots(3, std::nan(""), 0.0), std::invalid_argument);
  EXPECT_THROW(frequency_roots(3, 0.0, -2.0), std::invalid_argument);
}
