// Cholesky factorisation and solves for the small symmetric positive-definite
// mass matrix (internal). Plain loops: for the N of an arm (6 to a few dozen)
// they are several times faster than a general blocked factorisation.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <stdexcept>
#include <string>

namespace flexarm::detail {

[[noreturn]] inline void throw_not_positive_definite(Eigen::Index j, double d) {
  throw std::domain_error("the mass matrix is not positive definite at this state (pivot " + std::to_string(j) +
                          " = " + std::to_string(d) + "): check the arm parameters and that the state is finite");
}

// M ← its lower Cholesky factor L (in the lower triangle; the upper is left).
// size >= 0: factor only the leading size × size block (the rest untouched).
inline void cholesky_factor_in_place(Eigen::MatrixXd& M, Eigen::Index size = -1) {
  const Eigen::Index N = size < 0 ? M.rows() : size;
  for (Eigen::Index j = 0; j < N; ++j) {
    double d = M(j, j);
    for (Eigen::Index k = 0; k < j; ++k) d -= M(j, k) * M(j, k);
    if (!(d > 0.0)) throw_not_positive_definite(j, d);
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
// Row by row over all columns: every column sees the operations of a
// one-column solve in the same order (the same result, bit for bit), while the
// columns' independent chains of divisions overlap (a column at a time, each
// chain of 2N dependent divisions was latency-bound: bench/README.md).
template <class Mat>
void cholesky_solve(const Eigen::MatrixXd& L, Mat&& b, Eigen::Index size = -1) {
  const Eigen::Index N = size < 0 ? L.rows() : size, C = b.cols();
  for (Eigen::Index i = 0; i < N; ++i) {
    const double lii = L(i, i);
    for (Eigen::Index c = 0; c < C; ++c) {
      double v = b(i, c);
      for (Eigen::Index k = 0; k < i; ++k) v -= L(i, k) * b(k, c);
      b(i, c) = v / lii;
    }
  }
  for (Eigen::Index i = N - 1; i >= 0; --i) {
    const double lii = L(i, i);
    for (Eigen::Index c = 0; c < C; ++c) {
      double v = b(i, c);
      for (Eigen::Index k = i + 1; k < N; ++k) v -= L(k, i) * b(k, c);
      b(i, c) = v / lii;
    }
  }
}

// cholesky_factor_in_place then cholesky_solve for one vector, with the size
// N a compile-time constant: the same operations in the same order (the same
// result, bit for bit), on the column-major N × N array M and b. The lower
// triangle and b are worked on in local arrays (no store into M can alias the
// entries still to be read, so they stay in registers) with loops unrolled in
// full; the factor is stored back into M's lower triangle (the upper is left).
template <int N>
void cholesky_solve_fixed(double* M, double* b) {
  double L[N * N], x[N];
#pragma GCC unroll 16
  for (int j = 0; j < N; ++j) {
#pragma GCC unroll 16
    for (int i = j; i < N; ++i) L[i + N * j] = M[i + N * j];
    x[j] = b[j];
  }
#pragma GCC unroll 16
  for (int j = 0; j < N; ++j) {
    double d = L[j + N * j];
#pragma GCC unroll 16
    for (int k = 0; k < j; ++k) d -= L[j + N * k] * L[j + N * k];
    if (!(d > 0.0)) throw_not_positive_definite(j, d);
    const double ljj = std::sqrt(d);
    L[j + N * j] = ljj;
#pragma GCC unroll 16
    for (int i = j + 1; i < N; ++i) {
      double v = L[i + N * j];
#pragma GCC unroll 16
      for (int k = 0; k < j; ++k) v -= L[i + N * k] * L[j + N * k];
      L[i + N * j] = v / ljj;
    }
  }
#pragma GCC unroll 16
  for (int i = 0; i < N; ++i) {
    double v = x[i];
#pragma GCC unroll 16
    for (int k = 0; k < i; ++k) v -= L[i + N * k] * x[k];
    x[i] = v / L[i + N * i];
  }
#pragma GCC unroll 16
  for (int i = N - 1; i >= 0; --i) {
    double v = x[i];
#pragma GCC unroll 16
    for (int k = i + 1; k < N; ++k) v -= L[k + N * i] * x[k];
    x[i] = v / L[i + N * i];
  }
#pragma GCC unroll 16
  for (int j = 0; j < N; ++j) {
#pragma GCC unroll 16
    for (int i = j; i < N; ++i) M[i + N * j] = L[i + N * j];
    b[j] = x[j];
  }
}

// Solves M x = b in place (M is overwritten by its factor).
inline void cholesky_solve_in_place(Eigen::MatrixXd& M, Eigen::VectorXd& b) {
  double* m = M.data();
  double* v = b.data();
  switch (M.rows()) {  // the unrolled solve for the sizes of the usual arms (1 to 4 links of 1 to 2 modes, ...)
    case 2: return cholesky_solve_fixed<2>(m, v);
    case 3: return cholesky_solve_fixed<3>(m, v);
    case 4: return cholesky_solve_fixed<4>(m, v);
    case 5: return cholesky_solve_fixed<5>(m, v);
    case 6: return cholesky_solve_fixed<6>(m, v);
    case 7: return cholesky_solve_fixed<7>(m, v);
    case 8: return cholesky_solve_fixed<8>(m, v);
    case 9: return cholesky_solve_fixed<9>(m, v);
    case 10: return cholesky_solve_fixed<10>(m, v);
    case 12: return cholesky_solve_fixed<12>(m, v);
    default:
      cholesky_factor_in_place(M);
      cholesky_solve(M, b);
  }
}

}  // namespace flexarm::detail
