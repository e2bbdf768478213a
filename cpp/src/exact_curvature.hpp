// The exact-curvature correction of the bending energy (docs/theory.md §19)
// for any scalar type S (double, complex, dual numbers): its gradient
//   ∂U_c/∂δ_j = Σ_q W_q [a (g − 1) φ_j'' + a² b g² φ_j'],
// a = w''(x_q), b = w'(x_q), g = 1/(1 − b²), W_q = EI × weight. The dual
// numbers of the exact derivatives give its Hessian from this one function.
// Internal header.
#pragma once

#include <cmath>
#include <complex>

#include "flexarm/exact_curvature.hpp"

namespace flexarm::detail {

inline double real_value(double x) { return x; }
inline double real_value(const std::complex<double>& x) { return x.real(); }
template <class S>
inline double real_value(const S& x) {
  return x.v;
}

// out[j] += ∂U_c/∂δ_j for the link's modal coordinates d (m entries). Throws
// SlopeError when |w'| >= 1 at a node (the real part, for complex and dual).
template <class S>
void add_curvature_force(const CurvatureQuadrature& cq, int link, const S* d, S* out) {
  const int m = cq.modes(), Q = cq.points();
  const auto& P1 = cq.slopes();
  const auto& P2 = cq.curvatures();
  const auto& W = cq.weights();
  for (int q = 0; q < Q; ++q) {
    const double* p1 = P1.data() + static_cast<std::ptrdiff_t>(q) * m;
    const double* p2 = P2.data() + static_cast<std::ptrdiff_t>(q) * m;
    S b = S(0.0), a = S(0.0);
    for (int j = 0; j < m; ++j) {
      b += p1[j] * d[j];
      a += p2[j] * d[j];
    }
    const double bv = real_value(b);
    if (!(std::abs(bv) < 1.0)) throw SlopeError(link, bv, cq.nodes()[q]);
    const S g = 1.0 / (1.0 - b * b);
    const S c2 = W[q] * (a * (g - 1.0));     // coefficient of φ_j''
    const S c1 = W[q] * (a * a * b * g * g);  // coefficient of φ_j'
    for (int j = 0; j < m; ++j) out[j] += c2 * p2[j] + c1 * p1[j];
  }
}

}  // namespace flexarm::detail
