// Cholesky factorisation and solves for the small symmetric positive-definite
// mass matrix (internal). Plain loops: for the N of an arm (6 to a few dozen)
// they are several times faster than a general blocked factorisation.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <stdexcept>
#include <string>

namespace flexarm::detail {

// M ← its lower Cholesky factor L (in the lower triangle; the upper is left).
// size >= 0: factor only the leading size × size block (the rest untouched).
inline void cholesky_factor_in_place(Eigen::MatrixXd& M, Eigen::Index size = -1) {
  const Eigen::Index N = size < 0 ? M.rows() : size;
  for (Eigen::Index j = 0; j < N; ++j) {
    double d = M(j, j);
    for (Eigen::Index k = 0; k < j; ++k) d -= M(j, k) * M(j, k);
    if (!(d > 0.0))
      throw std::domain_error("the mass matrix is not positive definite at this state (pivot " +
                              std::to_string(j) + " = " + std::to_string(d) +
                              "): check the arm parameters and that the state is finite");
    const double ljj = std::sqrt(d);
    M(j, j) = ljj;
    for (Eigen::Index i = j + 1; i < N; ++i) {
      double v = M(i, j);
      for (Eigen::Index k = 0; k < j; ++k) v -= M(i, k) * M(j, k);
      M(i, j) = v / ljj;
    }
  }
}

// b ← (L Lᵀ)⁻¹ b for every column of b (a vector or a matrix); size >= 0: with
// the leading size × size block of L on the first size rows of b only.
template <class Mat>
void cholesky_solve(const Eigen::MatrixXd& L, Mat&& b, Eigen::Index size = -1) {
  const Eigen::Index N = size < 0 ? L.rows() : size;
  for (Eigen::Index c = 0; c < b.cols(); ++c) {
    for (Eigen::Index i = 0; i < N; ++i) {
      double v = b(i, c);
      for (Eigen::Index k = 0; k < i; ++k) v -= L(i, k) * b(k, c);
      b(i, c) = v / L(i, i);
    }
    for (Eigen::Index i = N - 1; i >= 0; --i) {
      double v = b(i, c);
      for (Eigen::Index k = i + 1; k < N; ++k) v -= L(k, i) * b(k, c);
      b(i, c) = v / L(i, i);
    }
  }
}

// Solves M x = b in place (M is overwritten by its factor).
inline void cholesky_solve_in_place(Eigen::MatrixXd& M, Eigen::VectorXd& b) {
  cholesky_factor_in_place(M);
  cholesky_solve(M, b);
}

}  // namespace flexarm::detail
