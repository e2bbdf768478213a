// The small Cholesky solve of the forward dynamics (cpp/src/cholesky.hpp):
// the unrolled fixed-size path against Eigen's LLT (an independent
// factorisation) and against the generic loops it must equal bit for bit.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

#include "cholesky.hpp"

namespace {

Eigen::MatrixXd random_spd(int N, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::MatrixXd A(N, N);
  for (int i = 0; i < N; ++i)
    for (int j = 0; j < N; ++j) A(i, j) = u(rng);
  // Scales of a mass matrix: entries from 1e-3 to 1e1.
  Eigen::VectorXd s(N);
  for (int i = 0; i < N; ++i) s[i] = std::pow(10.0, -3.0 + 4.0 * (i % 4) / 3.0);
  return s.asDiagonal() * (A * A.transpose() + N * Eigen::MatrixXd::Identity(N, N)) * s.asDiagonal();
}

}  // namespace

TEST(Cholesky, SolveInPlaceEqualsEigenLltAndTheGenericLoopsForEverySize) {
  std::mt19937_64 rng(7);
  for (int N = 1; N <= 14; ++N) {
    const Eigen::MatrixXd M = random_spd(N, rng);
    const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(N, -1.0, 2.0);
    const Eigen::VectorXd truth = M.llt().solve(b);
    Eigen::MatrixXd F = M;
    Eigen::VectorXd x = b;
    flexarm::detail::cholesky_solve_in_place(F, x);
    EXPECT_LT((x - truth).norm(), 1e-12 * truth.norm()) << "N = " << N;
    // The generic loops: the same factor and solution, bit for bit.
    Eigen::MatrixXd G = M;
    Eigen::VectorXd y = b;
    flexarm::detail::cholesky_factor_in_place(G);
    flexarm::detail::cholesky_solve(G, y);
    EXPECT_TRUE(x == y) << "N = " << N;
    EXPECT_TRUE(F.triangularView<Eigen::Lower>().toDenseMatrix() == G.triangularView<Eigen::Lower>().toDenseMatrix())
        << "N = " << N;
  }
}

TEST(Cholesky, ManyColumnsAtOnceEqualOneColumnAtATimeAndEigenLlt) {
  // The derivatives solve M X = B for the 2N + n columns of B in one call
  // (row by row over the columns): every column must come out as its own
  // one-column solve, bit for bit, and solve the system (Eigen's LLT).
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int N : {1, 3, 6, 13}) {
    Eigen::MatrixXd L = random_spd(N, rng);
    const Eigen::MatrixXd M = L;
    flexarm::detail::cholesky_factor_in_place(L);
    const int C = 2 * N + 2;
    Eigen::MatrixXd B(N, C);
    for (int i = 0; i < N; ++i)
      for (int c = 0; c < C; ++c) B(i, c) = u(rng);
    Eigen::MatrixXd X = B;
    flexarm::detail::cholesky_solve(L, X);
    const Eigen::MatrixXd truth = M.llt().solve(B);
    EXPECT_LT((X - truth).norm(), 1e-12 * truth.norm()) << "N = " << N;
    for (int c = 0; c < C; ++c) {
      Eigen::VectorXd x = B.col(c);
      flexarm::detail::cholesky_solve(L, x);
      EXPECT_TRUE(x == X.col(c)) << "N = " << N << ", column " << c;
    }
    // A block of columns of a bigger matrix (how the derivatives call it).
    Eigen::MatrixXd W = Eigen::MatrixXd::Zero(N, C + 3);
    W.middleCols(1, C) = B;
    flexarm::detail::cholesky_solve(L, W.middleCols(1, C));
    EXPECT_TRUE(W.middleCols(1, C) == X) << "N = " << N;
  }
}

TEST(Cholesky, NotPositiveDefiniteNamesThePivot) {
  for (int N : {3, 6, 13}) {
    Eigen::MatrixXd M = Eigen::MatrixXd::Identity(N, N);
    M(2, 2) = -1.0;
    Eigen::VectorXd b = Eigen::VectorXd::Ones(N);
    try {
      flexarm::detail::cholesky_solve_in_place(M, b);
      ADD_FAILURE() << "no error for N = " << N;
    } catch (const std::domain_error& e) {
      EXPECT_NE(std::string(e.what()).find("pivot 2"), std::string::npos) << e.what();
    }
  }
}
