// The own-link terms of geometric stiffening (docs/theory.md §8) for links of
// many modes, from the factored shortening field of docs/theory.md §8.9:
// H(x) = Σ_r U_r ψ_r(x) with ψ_r orthonormal under ρ (LinkModes::shortening_factors),
// so that s(x) = ½δᵀH(x)δ = Σ_r σ_r ψ_r(x) with σ_r = ½ δᵀU_rδ and
// H(x)δ = Σ_r a_r ψ_r(x) with a_r = U_r δ. Every integral of the axial motion is
// then a sum over the R ≈ 3m basis functions: O(R m²) per call instead of the
// m⁴ contractions of the tensors ∫ρ H H and ∫ρ φ H (the reference, kept for
// links of few modes, where those are cheaper). For any scalar type S.
// Internal header.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <utility>

#include "flexarm/modes.hpp"
#include "recursive_state.hpp"

namespace flexarm::detail {

// Links of at least this many modes take the factored terms (fewer: the tensors).
constexpr int factored_shortening_min_modes = 5;

// (LinkModes computes the factors from the same count on, shortening_factors.cpp.)
inline bool factored_shortening(const LinkModes& lm) {
  return lm.count() >= factored_shortening_min_modes && lm.shortening_rank() > 0;
}

// Σ_j a_j x_j over m entries (a: double or S).
template <class A, class S>
inline S sum_products(const A* a, const S* x, int m) {
  S v = S(0.0);
  for (int j = 0; j < m; ++j) v += a[j] * x[j];
  return v;
}

// The dense kernels of the factored terms, one implementation for every S (the
// tape and the double pass must run the same operations in the same order): four
// columns at a time on unaliased arrays, so that the double instantiation vectorises.
// out (+)= F x for a column-major rows × cols matrix F of leading dimension ld
// (entries double or S).
template <class T, class S>
void gemv(const T* __restrict F, std::ptrdiff_t ld, int rows, int cols, const S* __restrict x, S* __restrict out,
          bool add) {
  int k = 0;
  if (!add) {  // the first columns assign (no separate zeroing)
    if (cols == 0) {
      for (int i = 0; i < rows; ++i) out[i] = S(0.0);
      return;
    }
    const T* __restrict c0 = F;
    const S x0 = x[0];
    if (cols >= 4) {
      const T* __restrict c1 = c0 + ld;
      const T* __restrict c2 = c1 + ld;
      const T* __restrict c3 = c2 + ld;
      const S x1 = x[1], x2 = x[2], x3 = x[3];
      for (int i = 0; i < rows; ++i) out[i] = (c0[i] * x0 + c1[i] * x1) + (c2[i] * x2 + c3[i] * x3);
      k = 4;
    } else {
      for (int i = 0; i < rows; ++i) out[i] = c0[i] * x0;
      k = 1;
    }
  }
  for (; k + 4 <= cols; k += 4) {
    const T* __restrict c0 = F + k * ld;
    const T* __restrict c1 = c0 + ld;
    const T* __restrict c2 = c1 + ld;
    const T* __restrict c3 = c2 + ld;
    const S x0 = x[k], x1 = x[k + 1], x2 = x[k + 2], x3 = x[k + 3];
    for (int i = 0; i < rows; ++i) out[i] += (c0[i] * x0 + c1[i] * x1) + (c2[i] * x2 + c3[i] * x3);
  }
  for (; k < cols; ++k) {
    const T* __restrict c = F + k * ld;
    const S xk = x[k];
    for (int i = 0; i < rows; ++i) out[i] += c[i] * xk;
  }
}
// out_k = F_kᵀ x and out2_k = F_kᵀ y for the columns F_k of a column-major rows × cols F.
template <class T, class S>
void dots2(const T* F, int rows, int cols, const S* x, const S* y, S* out, S* out2) {
  for (int k = 0; k < cols; ++k) {
    const T* col = F + static_cast<std::ptrdiff_t>(k) * rows;
    S u = S(0.0), v = S(0.0);
    for (int i = 0; i < rows; ++i) {
      u += col[i] * x[i];
      v += col[i] * y[i];
    }
    out[k] = u;
    out2[k] = v;
  }
}
// gram = A Aᵀ (m × m, symmetric) for the column-major m × R matrix A: the upper
// triangle by rank-one updates Σ_r a_r a_rᵀ, four at a time, mirrored.
template <class S>
void gram_of(const S* __restrict A, int m, int R, S* __restrict gram) {
  for (int i = 0; i < m; ++i) {
    S* __restrict row = gram + i * m;
    int r = 0;
    for (int j = i; j < m; ++j) row[j] = S(0.0);
    for (; r + 4 <= R; r += 4) {
      const S* __restrict a0 = A + r * m;
      const S* __restrict a1 = a0 + m;
      const S* __restrict a2 = a1 + m;
      const S* __restrict a3 = a2 + m;
      const S b0 = a0[i], b1 = a1[i], b2 = a2[i], b3 = a3[i];
      for (int j = i; j < m; ++j) row[j] += (a0[j] * b0 + a1[j] * b1) + (a2[j] * b2 + a3[j] * b3);
    }
    for (; r < R; ++r) {
      const S* __restrict a0 = A + r * m;
      const S b0 = a0[i];
      for (int j = i; j < m; ++j) row[j] += a0[j] * b0;
    }
    for (int j = 0; j < i; ++j) row[j] = gram[j * m + i];
  }
}

// Per link, the shortening coordinates at δ (PassResult::shortening): a_r = U_r δ
// (a[r·m + j]) and σ_r = ½ δ·a_r, R(m + 1) entries.
template <class S>
void shortening_coordinates(const LinkModes& lm, const S* d, S* a) {
  const int m = lm.count(), R = lm.shortening_rank();
  S* sigma = a + R * m;
  gemv(lm.shortening_factors().data(), R * m, R * m, m, d, a, false);
  for (int r = 0; r < R; ++r) sigma[r] = 0.5 * sum_products(a + r * m, d, m);
}

// Scratch entries of add_stiffening_factored.
inline int factored_pass_scratch(const LinkModes& lm) {
  const int m = lm.count();
  return 7 * lm.shortening_rank() + m * (m + 1) / 2 + 2 * m;
}

// The terms of add_stiffening_n (recursive_pass.hpp) from the factors: with
// ω_r = ∫ρ w ψ_r (and rates), σ̈_r = δ̇ᵀU_rδ̇ + a_r·δ̈,
//   own_j += −A_x (Cδ)_j + α̇² (Eδ)_j + Σ_r a_r,j (α̈ ω_r − α̇² σ_r + 2α̇ ω̇_r + σ̈_r)
//            − Σ_r (∫ρφ_jψ_r)(α̈ σ_r + 2α̇ σ̇_r),
//   ∫ρ|u|² += −δᵀEδ + Σσ_r², ∫ρ u·u̇ += −δ̇ᵀEδ + Σσ_r σ̇_r, ∫ρ u×ü += Σ (ω_r σ̈_r − ω̈_r σ_r).
// coords: the link's shortening coordinates, computed here unless `cached`.
template <class S>
void add_stiffening_factored(const LinkModes& lm, const S* d, const S* dd, const S* ddd, const V2<S>& Af,
                             const S& a1, const S& a2, S* coords, bool cached, S* scratch, S* own, S& I_u, S& J_u,
                             S& K_u) {
  const int m = lm.count(), R = lm.shortening_rank(), P = m * (m + 1) / 2;
  if (!cached) shortening_coordinates(lm, d, coords);
  const S* a = coords;          // a_r = U_r δ
  const S* sg = coords + R * m;  // σ_r
  S* sgd = scratch;             // σ̇_r, σ̈_r
  S* sgdd = sgd + R;
  S* w0 = sgdd + R;  // ω_r, ω̇_r, ω̈_r
  S* w1 = w0 + R;
  S* w2 = w1 + R;
  S* coef = w2 + R;   // the factors of a_r and of −∫ρφψ_r in own
  S* e = coef + R;
  S* vel = e + R;     // packed δ̇_j δ̇_k, off-diagonal pairs doubled
  S* Cd = vel + P;    // C δ, E δ
  S* Ed = Cd + m;
  const auto& pj = lm.pair_first();
  const auto& pk = lm.pair_second();
  for (int q = 0; q < P; ++q) {
    const int r = pj[q], s = pk[q];
    vel[q] = r == s ? dd[r] * dd[r] : 2.0 * (dd[r] * dd[s]);
  }
  gemv(lm.shortening_factors_packed().data(), R, R, P, vel, sgdd, false);  // δ̇ᵀU_rδ̇
  dots2(a, m, R, dd, ddd, sgd, coef);                                      // a_r·δ̇, a_r·δ̈
  for (int r = 0; r < R; ++r) sgdd[r] += coef[r];
  const double* PhiT = lm.shortening_projection_transpose().data();  // R × m
  gemv(PhiT, R, R, m, d, w0, false);
  gemv(PhiT, R, R, m, dd, w1, false);
  gemv(PhiT, R, R, m, ddd, w2, false);
  const auto& C = lm.shortening_mass();
  const auto& E = lm.shortening_first_moment();
  gemv(C.data(), m, m, m, d, Cd, false);
  gemv(E.data(), m, m, m, d, Ed, false);
  const S a11 = a1 * a1;
  for (int j = 0; j < m; ++j) own[j] += -Af.x * Cd[j] + a11 * Ed[j];
  S ss = S(0.0), ssd = S(0.0), kk = S(0.0);
  for (int r = 0; r < R; ++r) {
    coef[r] = a2 * w0[r] - a11 * sg[r] + 2.0 * (a1 * w1[r]) + sgdd[r];
    e[r] = -(a2 * sg[r] + 2.0 * (a1 * sgd[r]));
    ss += sg[r] * sg[r];
    ssd += sg[r] * sgd[r];
    kk += w0[r] * sgdd[r] - w2[r] * sg[r];
  }
  gemv(a, m, m, R, coef, own, true);
  gemv(lm.shortening_projection().data(), m, m, R, e, own, true);
  I_u = I_u - sum_products(d, Ed, m) + ss;
  J_u = J_u - sum_products(Ed, dd, m) + ssd;
  K_u = K_u + kk;
}

// Scratch entries of stiff_mass_terms_factored.
inline int factored_mass_scratch(const LinkModes& lm) { return lm.shortening_rank(); }

// The terms of stiff_mass_terms (mass_matrix_pass.hpp) from the factors:
// arm_b_j = Σ_r (a_r,j ω_r − (∫ρφ_jψ_r) σ_r), gram = Σ_r a_r a_rᵀ, δᵀQδ = 4Σσ_r².
// coords: receives the link's shortening coordinates (for the pass at this q).
template <class S>
std::pair<S, S> stiff_mass_terms_factored(const LinkModes& lm, const S* d, S* Cd, S* arm_b, S* gram, S* coords,
                                          S* scratch) {
  const int m = lm.count(), R = lm.shortening_rank();
  shortening_coordinates(lm, d, coords);
  const S* a = coords;
  const S* sg = coords + R * m;
  S* w = scratch;  // ω_r = ∫ρ w ψ_r, then −σ_r
  gemv(lm.shortening_mass().data(), m, m, m, d, Cd, false);
  gemv(lm.shortening_projection_transpose().data(), R, R, m, d, w, false);
  gemv(a, m, m, R, w, arm_b, false);
  for (int r = 0; r < R; ++r) w[r] = -sg[r];
  gemv(lm.shortening_projection().data(), m, m, R, w, arm_b, true);
  gram_of(a, m, R, gram);
  S ss = S(0.0);
  for (int r = 0; r < R; ++r) ss += sg[r] * sg[r];
  const auto& E = lm.shortening_first_moment();
  S eE = S(0.0);
  for (int j = 0; j < m; ++j) {
    S row = S(0.0);
    for (int k = 0; k < m; ++k) row += E(j, k) * d[k];
    eE += d[j] * row;
  }
  return {eE, 4.0 * ss};
}

}  // namespace flexarm::detail
