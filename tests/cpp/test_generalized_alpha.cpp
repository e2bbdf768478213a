// GeneralizedAlpha on ResidualSystems that are not arms (docs/theory.md §10).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <stdexcept>
#include <string>

#include "flexarm/generalized_alpha.hpp"

namespace flexarm {
namespace {

// M q̈ + C q̇ + K q + c3 q³ = 0 (c3 element-wise: a hardening spring).
class Oscillators final : public ResidualSystem {
 public:
  Oscillators(Eigen::MatrixXd M, Eigen::MatrixXd C, Eigen::MatrixXd K, double c3 = 0.0, bool exact_tangent = true)
      : M_(std::move(M)), C_(std::move(C)), K_(std::move(K)), c3_(c3), exact_(exact_tangent) {}
  int dof() const override { return static_cast<int>(M_.rows()); }
  double residual(double, const VectorRef& q, const VectorRef& qd, const VectorRef& qdd, Eigen::Ref<Eigen::VectorXd> r,
                  bool) override {
    r = M_ * qdd + C_ * qd + K_ * q + c3_ * q.array().cube().matrix();
    return std::max({(M_ * qdd).lpNorm<Eigen::Infinity>(), (C_ * qd).lpNorm<Eigen::Infinity>(),
                     (K_ * q).lpNorm<Eigen::Infinity>(), c3_ * q.array().cube().abs().maxCoeff()});
  }
  void mass_matrix(double, const VectorRef&, Eigen::Ref<Eigen::MatrixXd> M) override { M = M_; }
  void iteration_matrix(double, const VectorRef& q, const VectorRef&, const VectorRef&, double bp, double gp,
                        Eigen::Ref<Eigen::MatrixXd> S) override {
    S = bp * M_ + gp * C_ + K_;
    if (exact_) S.diagonal() += 3.0 * c3_ * q.array().square().matrix();
  }

 private:
  Eigen::MatrixXd M_, C_, K_;
  double c3_;
  bool exact_;
};

// Exact solution of the linear system from (q0, v0) at time t (matrix exponential by eigenvectors).
Eigen::VectorXd exact(const Eigen::MatrixXd& M, const Eigen::MatrixXd& C, const Eigen::MatrixXd& K,
                      const Eigen::VectorXd& q0, const Eigen::VectorXd& v0, double t) {
  const int n = static_cast<int>(M.rows());
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2 * n, 2 * n);
  A.topRightCorner(n, n).setIdentity();
  A.bottomLeftCorner(n, n) = -M.ldlt().solve(K);
  A.bottomRightCorner(n, n) = -M.ldlt().solve(C);
  Eigen::EigenSolver<Eigen::MatrixXd> es(A);
  Eigen::VectorXcd x0(2 * n);
  x0 << q0.cast<std::complex<double>>(), v0.cast<std::complex<double>>();
  const Eigen::VectorXcd c = es.eigenvectors().colPivHouseholderQr().solve(x0);
  const Eigen::VectorXcd e = (es.eigenvalues() * t).array().exp();
  return (es.eigenvectors() * (c.array() * e.array()).matrix()).real().head(n);
}

double run_error(Oscillators& sys, const Eigen::MatrixXd& M, const Eigen::MatrixXd& C, const Eigen::MatrixXd& K,
                 double h, double rho, JacobianUpdate update = JacobianUpdate::when_slow) {
  Eigen::VectorXd q0(2), v0(2);
  q0 << 1.0, -0.5;
  v0 << 0.0, 2.0;
  GeneralizedAlphaSettings s;
  s.rho_inf = rho;
  s.jacobian_update = update;
  GeneralizedAlpha ga(2, s);
  ga.initialize(sys, 0.0, q0, v0);
  const long steps = std::lround(2.0 / h);
  for (long k = 0; k < steps; ++k) ga.step(sys, k * h, h);
  return (ga.q() - exact(M, C, K, q0, v0, 2.0)).lpNorm<Eigen::Infinity>();
}

TEST(GeneralizedAlpha, SecondOrderOnACoupledDampedLinearSystem) {
  Eigen::MatrixXd M(2, 2), C(2, 2), K(2, 2);
  M << 2.0, 0.3, 0.3, 1.0;
  C << 0.2, -0.05, -0.05, 0.1;
  K << 40.0, -10.0, -10.0, 30.0;
  for (double rho : {0.0, 0.6, 1.0}) {
    Oscillators sys(M, C, K);
    const double e1 = run_error(sys, M, C, K, 0.01, rho), e2 = run_error(sys, M, C, K, 0.005, rho);
    EXPECT_NEAR(std::log2(e1 / e2), 2.0, 0.15) << "rho_inf = " << rho;
  }
}

TEST(GeneralizedAlpha, JacobianPoliciesGiveTheSameSolution) {
  Eigen::MatrixXd M = Eigen::MatrixXd::Identity(2, 2), C = Eigen::MatrixXd::Zero(2, 2), K(2, 2);
  K << 100.0, -20.0, -20.0, 50.0;
  Oscillators a(M, C, K, 200.0), b(M, C, K, 200.0);
  Eigen::VectorXd q0(2), v0 = Eigen::VectorXd::Zero(2);
  q0 << 0.5, -0.3;
  GeneralizedAlphaSettings s;
  s.jacobian_update = JacobianUpdate::every_step;
  GeneralizedAlpha every(2, s);
  s.jacobian_update = JacobianUpdate::when_slow;
  GeneralizedAlpha slow(2, s);
  every.initialize(a, 0.0, q0, v0);
  slow.initialize(b, 0.0, q0, v0);
  for (int k = 0; k < 200; ++k) {
    every.step(a, k * 0.01, 0.01);
    slow.step(b, k * 0.01, 0.01);
  }
  EXPECT_LT((every.q() - slow.q()).lpNorm<Eigen::Infinity>(), 1e-8);
  EXPECT_EQ(every.factorizations(), 200);
  EXPECT_LT(slow.factorizations(), every.factorizations());
}

TEST(GeneralizedAlpha, RefusesRhoInfOutsideTheUnitInterval) {
  for (double rho : {-0.01, 1.01, std::nan("")}) {
    GeneralizedAlphaSettings s;
    s.rho_inf = rho;
    try {
      GeneralizedAlpha ga(1, s);
      FAIL() << "accepted rho_inf = " << rho;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("rho_inf"), std::string::npos);
    }
  }
}

TEST(GeneralizedAlpha, NewtonFailureNamesTheTimeAndAHint) {
  // A hardening spring whose tangent the iteration matrix leaves out, with a
  // step far too large for it.
  Eigen::MatrixXd M = Eigen::MatrixXd::Identity(2, 2), C = Eigen::MatrixXd::Zero(2, 2),
                  K = Eigen::MatrixXd::Identity(2, 2);
  Oscillators sys(M, C, K, 1e6, false);
  GeneralizedAlphaSettings s;
  s.jacobian_update = JacobianUpdate::every_step;  // no rebuild at the iterate
  s.max_halvings = 0;                              // no splitting of the failed step
  GeneralizedAlpha ga(2, s);
  Eigen::VectorXd q0 = Eigen::VectorXd::Constant(2, 1.0), v0 = Eigen::VectorXd::Zero(2);
  ga.initialize(sys, 0.0, q0, v0);
  try {
    ga.step(sys, 0.0, 0.1);
    FAIL() << "no error";
  } catch (const std::domain_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("t = 0 s"), std::string::npos) << m;
    EXPECT_NE(m.find("smaller dt or a lower rho_inf"), std::string::npos) << m;
  }
}

// A step whose iterations fail is redone in 2, 4 or 8 parts: the result is
// that of the smaller steps (a second integrator making them itself), and
// the steps that converge are not changed.
TEST(GeneralizedAlpha, FailedStepIsRedoneInParts) {
  Eigen::MatrixXd M = Eigen::MatrixXd::Identity(2, 2), C = Eigen::MatrixXd::Zero(2, 2),
                  K = Eigen::MatrixXd::Identity(2, 2);
  const double c3 = 1e3;  // fails at h = 0.1 (the matrix lacks its tangent), converges in parts
  Oscillators sys(M, C, K, c3, false), fine_sys(M, C, K, c3, false);
  GeneralizedAlphaSettings s;
  s.jacobian_update = JacobianUpdate::every_step;
  GeneralizedAlpha ga(2, s), fine(2, s);
  Eigen::VectorXd q0 = Eigen::VectorXd::Constant(2, 1.0), v0 = Eigen::VectorXd::Zero(2);
  ga.initialize(sys, 0.0, q0, v0);
  ga.step(sys, 0.0, 0.1);
  ASSERT_EQ(ga.split_steps(), 1);
  EXPECT_EQ(ga.steps(), 1);
  // The same interval by a second integrator in parts of 2^k (the first k that converges).
  bool done = false;
  for (int parts = 2; parts <= 8 && !done; parts *= 2) {
    GeneralizedAlphaSettings f = s;
    f.max_halvings = 0;
    GeneralizedAlpha g(2, f);
    g.initialize(fine_sys, 0.0, q0, v0);
    try {
      for (int j = 0; j < parts; ++j) g.step(fine_sys, j * (0.1 / parts), j + 1 == parts ? 0.1 - j * (0.1 / parts) : 0.1 / parts);
      EXPECT_LT((g.q() - ga.q()).lpNorm<Eigen::Infinity>(), 1e-12) << parts << " parts";
      done = true;
    } catch (const std::domain_error&) {
    }
  }
  EXPECT_TRUE(done);
}

}  // namespace
}  // namespace flexarm
