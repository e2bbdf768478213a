// The exact-curvature correction of the bending energy (docs/theory.md §19)
// for any scalar type S (double, complex, dual numbers): its gradient
//   ∂U_c/∂δ_j = Σ_q W_q [a (g − 1) φ_j'' + a² b g² φ_j'],
// a = w''(x_q), b = w'(x_q), g = 1/(1 − b²), W_q = EI × weight. The dual
// numbers of the exact derivatives give its Hessian from this one function.
// Internal header.
#pragma once

#include <algorithm>
#include <cmath>
#include <complex>
#include <type_traits>

#include "flexarm/exact_curvature.hpp"
#include "flexarm/link.hpp"

namespace flexarm::detail {

inline double real_value(double x) { return x; }
inline double real_value(const std::complex<double>& x) { return x.real(); }
template <class S>
inline double real_value(const S& x) {
  return x.v;
}

// out[j] += ∂U_c/∂δ_j for the link's modal coordinates d (m entries). Throws
// SlopeError when |w'| >= 1 at a node (the real part, for complex and dual).
// Fixed > 0: the mode count as a compile-time constant (unrolled loops).
// scale: the rigidity scale of the link (its EI relative to the nominal one).
// For double, the vectorised CurvatureQuadrature::add_correction_force.
template <int Fixed, class S, class P>
void add_curvature_force_n(const CurvatureQuadrature& cq, int link, const S* d, S* out, const P& scale) {
  constexpr int capacity = Fixed > 0 ? Fixed : max_modes_per_link;
  const int m = Fixed > 0 ? Fixed : cq.modes(), Q = cq.points();
  const double* P1 = cq.slopes().data();
  const double* P2 = cq.curvatures().data();
  const double* W = cq.weights().data();
  S acc[capacity];
  for (int j = 0; j < m; ++j) acc[j] = S(0.0);
  double bmax = 0.0;
  for (int q = 0; q < Q; ++q) {
    const double* p1 = P1 + static_cast<std::ptrdiff_t>(q) * m;
    const double* p2 = P2 + static_cast<std::ptrdiff_t>(q) * m;
    S b = S(0.0), a = S(0.0);
    for (int j = 0; j < m; ++j) {
      b += p1[j] * d[j];
      a += p2[j] * d[j];
    }
    const double bv = real_value(b);
    if (!(std::abs(bv) < 1.0)) throw SlopeError(link, bv, cq.nodes()[q]);
    bmax = std::max(bmax, std::abs(bv));
    const S bb = b * b;
    const S g = 1.0 / (1.0 - bb);
    const S c2 = W[q] * (a * (bb * g));      // coefficient of φ_j'': a (g − 1)
    const S c1 = W[q] * (a * a * b * g * g);  // coefficient of φ_j'
    for (int j = 0; j < m; ++j) acc[j] += c2 * p2[j] + c1 * p1[j];
  }
  double dv[capacity] = {};  // zeroed: gcc cannot see that the m entries read are written
  for (int j = 0; j < m; ++j) dv[j] = real_value(d[j]);
  cq.check_between_nodes(dv, link, bmax);
  for (int j = 0; j < m; ++j) out[j] += scale * acc[j];
}

template <class S, class P = double>
void add_curvature_force(const CurvatureQuadrature& cq, int link, const S* d, S* out, const P& scale = 1.0) {
  if constexpr (std::is_same_v<S, double> && std::is_same_v<P, double>) {
    thread_local Eigen::VectorXd scratch, force;
    const int m = cq.modes();
    if (scratch.size() < 4 * cq.points()) scratch.resize(4 * cq.points());
    if (force.size() < m) force.resize(m);
    force.head(m).setZero();
    cq.add_correction_force(Eigen::Map<const Eigen::VectorXd>(d, m), link, force.head(m), scratch);
    for (int j = 0; j < m; ++j) out[j] += scale * force[j];
    return;
  }
  switch (cq.modes()) {
    case 1: return add_curvature_force_n<1>(cq, link, d, out, scale);
    case 2: return add_curvature_force_n<2>(cq, link, d, out, scale);
    case 3: return add_curvature_force_n<3>(cq, link, d, out, scale);
    case 4: return add_curvature_force_n<4>(cq, link, d, out, scale);
    default: return add_curvature_force_n<0>(cq, link, d, out, scale);
  }
}

}  // namespace flexarm::detail
