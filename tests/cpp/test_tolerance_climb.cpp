// The tolerance mode's climb (flexarm/tolerance.hpp, docs/theory.md §11.1) on
// synthetic runs whose error law is known exactly: y(t; k) = s(t) + C(t) k^−p.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>

#include "flexarm/tolerance.hpp"

namespace flexarm {
namespace {

constexpr int kSamples = 101;

// Signal 0: sin(2πt) (range 2) with the error c·sin(5t)·k^−p; signal 1: t² (range 1) with c·t·k^−p.
ClimbRun synthetic_run(long k, int p, double c) {
  ClimbRun r;
  r.k = k;
  r.t = Eigen::VectorXd::LinSpaced(kSamples, 0.0, 1.0);
  r.y.resize(kSamples, 2);
  const double e = c * std::pow(static_cast<double>(k), -p);
  for (int j = 0; j < kSamples; ++j) {
    const double t = r.t[j];
    r.y(j, 0) = std::sin(2.0 * M_PI * t) + e * std::sin(5.0 * t);
    r.y(j, 1) = t * t + e * t;
  }
  return r;
}

ClimbProblem synthetic_problem(int p, double c, double tolerance) {
  ClimbProblem pb;
  pb.run = [p, c](long k) { return synthetic_run(k, p, c); };
  pb.order = p;
  pb.k0 = 1;
  pb.tolerance = tolerance;
  pb.floors = Eigen::Vector2d(1e-6, 1e-6);
  pb.names = {"sine", "square"};
  pb.output_dt = 1e-2;
  pb.intervals = 100;
  return pb;
}

TEST(ToleranceClimb, EstimatesAnExactPowerLawAndMeetsTheTarget) {
  for (int p : {2, 4}) {
    const ClimbOutcome out = climb_to_tolerance(synthetic_problem(p, 0.5, 1e-5));
    const double e = 0.5 * std::pow(static_cast<double>(out.k), -p);
    // the true errors relative to the ranges: max|sin 5t| = 1 over [0, 1] / 2 (sine), 1 / 1 (square)
    // (to the sampling of max|sin 5t| and of the ranges, which include the run's own error)
    EXPECT_NEAR(out.estimate.relative[0], e / 2.0, 1e-3 * e) << p;
    EXPECT_NEAR(out.estimate.relative[1], e, 1e-4 * e) << p;
    EXPECT_LE(e, 1e-5) << p;
    EXPECT_GE(out.ks.size(), 3u);
    EXPECT_EQ(out.ks.back() == out.k || out.ks[out.ks.size() - 2] == out.k, true);
  }
}

TEST(ToleranceClimb, MinRunsFourTakesASecondTriple) {
  ClimbProblem pb = synthetic_problem(4, 1e-3, 1e-3);
  const ClimbOutcome three = climb_to_tolerance(pb);
  EXPECT_EQ(three.ks.size(), 3u);  // (1, 2, 4) meets it
  pb.min_runs = 4;
  const ClimbOutcome four = climb_to_tolerance(pb);
  ASSERT_EQ(four.ks.size(), 4u);
  EXPECT_EQ(four.ks[3], 8);
  EXPECT_EQ(four.k, 8);
}

// The message of the std::domain_error the climb throws ("" when it throws none).
std::string budget_message(const ClimbProblem& pb) {
  try {
    climb_to_tolerance(pb);
  } catch (const std::domain_error& e) {
    return e.what();
  }
  return "";
}

TEST(ToleranceClimb, ABudgetTooSmallNamesTheSignalAndTheStep) {
  ClimbProblem pb = synthetic_problem(1, 10.0, 1e-6);
  pb.max_steps = 10000;  // 100 steps per output interval at most
  const std::string what = budget_message(pb);
  EXPECT_NE(what.find("tolerance = 1e-06 cannot be reached"), std::string::npos) << what;
  EXPECT_NE(what.find("the error estimate of square"), std::string::npos) << what;
  EXPECT_NE(what.find("would take more than 10000 steps"), std::string::npos) << what;
}

TEST(ToleranceClimb, ABudgetReachedBeforeTheFirstEstimateSaysSoWithoutOne) {
  // The second of the first three runs (k = 2) already exceeds the budget: no estimate to name yet.
  ClimbProblem pb = synthetic_problem(4, 1.0, 1e-3);
  pb.max_steps = 150;  // 1.5 steps per output interval
  const std::string what = budget_message(pb);
  EXPECT_EQ(what.find("the error estimate of"), std::string::npos) << what;
  EXPECT_NE(what.find("would take more than 150 steps"), std::string::npos) << what;
}

}  // namespace
}  // namespace flexarm
