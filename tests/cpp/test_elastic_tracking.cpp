// Tracking through elastic joints (docs/theory.md §21.7): the finite-difference
// weights are exact on polynomials up to their degree; the nonic profile is the
// degree-9 rest-to-rest polynomial; the refusals name the joint and the fix.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>

#include "elastic_tracking.hpp"
#include "flexarm/tracking.hpp"

using namespace flexarm;

TEST(ElasticTracking, DifferenceWeightsExactOnPolynomials) {
  // Uneven nodes around 0 (one-sided and centred): p(x) = Σ c_k x^k, k ≤ 6, gives p'(0) = c_1, p''(0) = 2 c_2.
  const double c[7] = {0.3, -1.1, 0.7, 2.0, -0.4, 0.9, -0.25};
  const double sets[2][7] = {{-0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3}, {0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.55}};
  for (const auto& x : sets) {
    double w[3][7];
    detail::difference_weights(x, 7, w);
    double d0 = 0, d1 = 0, d2 = 0;
    for (int j = 0; j < 7; ++j) {
      double p = 0, xp = 1;
      for (int k = 0; k < 7; ++k, xp *= x[j]) p += c[k] * xp;
      d0 += w[0][j] * p;
      d1 += w[1][j] * p;
      d2 += w[2][j] * p;
    }
    EXPECT_NEAR(d0, c[0], 1e-12);
    EXPECT_NEAR(d1, c[1], 1e-9);
    EXPECT_NEAR(d2, 2 * c[2], 1e-7);
  }
}

TEST(ElasticTracking, NonicRestToRestMatchesClosedForm) {
  const auto tr = JointTrajectory::rest_to_rest(Eigen::VectorXd::Constant(1, 0.5), Eigen::VectorXd::Constant(1, 1.5),
                                                2.0, Interpolation::nonic);
  EXPECT_EQ(tr.continuity(), 4);
  Eigen::VectorXd th(1), thd(1), thdd(1);
  for (double t : {0.0, 0.3, 1.0, 1.7, 2.0}) {
    tr.evaluate(t, th, thd, thdd);
    const double s = t / 2.0;
    const double p = std::pow(s, 5) * (126 - 420 * s + 540 * s * s - 315 * s * s * s + 70 * s * s * s * s);
    EXPECT_NEAR(th[0], 0.5 + p, 1e-13);
  }
}

TEST(ElasticTracking, RefusesNonC4TrajectoryAndCompleteRotor) {
  Link l;
  l.length = 0.5;
  l.mass_per_length = 0.2;
  l.flexural_rigidity = 1.0;
  l.modes = 1;
  ElasticJoint j;
  j.stiffness = 4.0;
  j.rotor_inertia = 0.01;
  Hub h0{0.0, 0.1, 0.0}, h1{1.0, 0.1, 0.0};
  h1.joint = j;
  const Arm arm({l, l}, {h0, h1}, Payload{0.1, 5e-4});
  TrackingOptions o;
  o.dt = 1e-3;
  const Eigen::VectorXd a = Eigen::VectorXd::Zero(2), b = Eigen::VectorXd::Constant(2, 0.5);
  try {
    track(arm, JointTrajectory::rest_to_rest(a, b, 1.0, Interpolation::quintic), o);
    FAIL() << "a quintic trajectory was accepted";
  } catch (const std::invalid_argument& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("elastic joint 1"), std::string::npos) << m;
    EXPECT_NE(m.find("nonic"), std::string::npos) << m;
  }
  const auto res = track(arm, JointTrajectory::rest_to_rest(a, b, 1.0, Interpolation::nonic), o);
  EXPECT_EQ(res.q.cols(), arm.dof());
  EXPECT_EQ(res.tau.col(0), res.link_torques.col(0));  // the rigid joint: its torque acts on the link
  j.rotor = RotorModel::complete;
  h1.joint = j;
  const Arm complete({l, l}, {h0, h1}, Payload{0.1, 5e-4});
  EXPECT_THROW(track(complete, JointTrajectory::rest_to_rest(a, b, 1.0, Interpolation::nonic), o),
               std::invalid_argument);
}
