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
#include <algorithm>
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
// tape and the double pass must run the same operations in the same order): eight
// or four columns at a time on unaliased arrays, so that the double instantiation
// vectorises. out (+)= F x for a column-major rows × cols matrix F of leading
// dimension ld (entries double or S).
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
    if (cols >= 12 && rows >= 64) {  // long columns: twelve in one sweep
      const T* __restrict c1 = c0 + ld;
      const T* __restrict c2 = c1 + ld;
      const T* __restrict c3 = c2 + ld;
      const T* __restrict c4 = c3 + ld;
      const T* __restrict c5 = c4 + ld;
      const T* __restrict c6 = c5 + ld;
      const T* __restrict c7 = c6 + ld;
      const T* __restrict c8 = c7 + ld;
      const T* __restrict c9 = c8 + ld;
      const T* __restrict c10 = c9 + ld;
      const T* __restrict c11 = c10 + ld;
      const S x1 = x[1], x2 = x[2], x3 = x[3], x4 = x[4], x5 = x[5], x6 = x[6], x7 = x[7];
      const S x8 = x[8], x9 = x[9], x10 = x[10], x11 = x[11];
      for (int i = 0; i < rows; ++i)
        out[i] = (((c0[i] * x0 + c1[i] * x1) + (c2[i] * x2 + c3[i] * x3)) +
                  ((c4[i] * x4 + c5[i] * x5) + (c6[i] * x6 + c7[i] * x7))) +
                 ((c8[i] * x8 + c9[i] * x9) + (c10[i] * x10 + c11[i] * x11));
      k = 12;
    } else if (cols >= 8) {
      const T* __restrict c1 = c0 + ld;
      const T* __restrict c2 = c1 + ld;
      const T* __restrict c3 = c2 + ld;
      const T* __restrict c4 = c3 + ld;
      const T* __restrict c5 = c4 + ld;
      const T* __restrict c6 = c5 + ld;
      const T* __restrict c7 = c6 + ld;
      const S x1 = x[1], x2 = x[2], x3 = x[3], x4 = x[4], x5 = x[5], x6 = x[6], x7 = x[7];
      for (int i = 0; i < rows; ++i)
        out[i] = ((c0[i] * x0 + c1[i] * x1) + (c2[i] * x2 + c3[i] * x3)) +
                 ((c4[i] * x4 + c5[i] * x5) + (c6[i] * x6 + c7[i] * x7));
      k = 8;
    } else if (cols >= 4) {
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
  for (; k + 8 <= cols; k += 8) {
    const T* __restrict c0 = F + k * ld;
    const T* __restrict c1 = c0 + ld;
    const T* __restrict c2 = c1 + ld;
    const T* __restrict c3 = c2 + ld;
    const T* __restrict c4 = c3 + ld;
    const T* __restrict c5 = c4 + ld;
    const T* __restrict c6 = c5 + ld;
    const T* __restrict c7 = c6 + ld;
    const S x0 = x[k], x1 = x[k + 1], x2 = x[k + 2], x3 = x[k + 3];
    const S x4 = x[k + 4], x5 = x[k + 5], x6 = x[k + 6], x7 = x[k + 7];
    for (int i = 0; i < rows; ++i)
      out[i] += ((c0[i] * x0 + c1[i] * x1) + (c2[i] * x2 + c3[i] * x3)) +
                ((c4[i] * x4 + c5[i] * x5) + (c6[i] * x6 + c7[i] * x7));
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
// out_k = F_kᵀ x for the columns F_k of a column-major rows × cols F (leading
// dimension rows): eight or four columns at a time, each column's sum in order of the rows
// (as sum_products).
template <class T, class S>
void gemv_t(const T* __restrict F, int rows, int cols, const S* __restrict x, S* __restrict out) {
  int k = 0;
  for (; k + 8 <= cols; k += 8) {
    const T* __restrict c = F + static_cast<std::ptrdiff_t>(k) * rows;
    S u0 = S(0.0), u1 = S(0.0), u2 = S(0.0), u3 = S(0.0), u4 = S(0.0), u5 = S(0.0), u6 = S(0.0), u7 = S(0.0);
    for (int i = 0; i < rows; ++i) {
      const S xi = x[i];
      u0 += c[i] * xi;
      u1 += c[rows + i] * xi;
      u2 += c[2 * rows + i] * xi;
      u3 += c[3 * rows + i] * xi;
      u4 += c[4 * rows + i] * xi;
      u5 += c[5 * rows + i] * xi;
      u6 += c[6 * rows + i] * xi;
      u7 += c[7 * rows + i] * xi;
    }
    out[k] = u0;
    out[k + 1] = u1;
    out[k + 2] = u2;
    out[k + 3] = u3;
    out[k + 4] = u4;
    out[k + 5] = u5;
    out[k + 6] = u6;
    out[k + 7] = u7;
  }
  for (; k + 4 <= cols; k += 4) {
    const T* __restrict c = F + static_cast<std::ptrdiff_t>(k) * rows;
    S u0 = S(0.0), u1 = S(0.0), u2 = S(0.0), u3 = S(0.0);
    for (int i = 0; i < rows; ++i) {
      const S xi = x[i];
      u0 += c[i] * xi;
      u1 += c[rows + i] * xi;
      u2 += c[2 * rows + i] * xi;
      u3 += c[3 * rows + i] * xi;
    }
    out[k] = u0;
    out[k + 1] = u1;
    out[k + 2] = u2;
    out[k + 3] = u3;
  }
  for (; k < cols; ++k) out[k] = sum_products(F + static_cast<std::ptrdiff_t>(k) * rows, x, rows);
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
// gram = A Aᵀ (m × m, symmetric; row major, the upper triangle j >= i only) for the
// column-major m × R matrix A: 4 × 4 tiles (rows i..i+3, columns j..j+3, j > i) and
// the triangles of the 4 × 4 diagonal blocks, each entry a sum over r in order held
// in registers; the entries beyond the last whole block one by one.
template <class S>
void gram_tile(const S* __restrict A, int m, int R, int i, int j, S* __restrict gram) {
  S g[4][4];
  for (int u = 0; u < 4; ++u)
    for (int t = 0; t < 4; ++t) g[u][t] = S(0.0);
  for (int r = 0; r < R; ++r) {
    const S* __restrict ar = A + r * m;
    const S c0 = ar[j], c1 = ar[j + 1], c2 = ar[j + 2], c3 = ar[j + 3];
    for (int u = 0; u < 4; ++u) {
      const S b = ar[i + u];
      g[u][0] += b * c0;
      g[u][1] += b * c1;
      g[u][2] += b * c2;
      g[u][3] += b * c3;
    }
  }
  for (int u = 0; u < 4; ++u)
    for (int t = 0; t < 4; ++t) gram[(i + u) * m + j + t] = g[u][t];
}
template <class S>
void gram_diagonal_tile(const S* __restrict A, int m, int R, int i, S* __restrict gram) {
  S g00 = S(0.0), g01 = S(0.0), g02 = S(0.0), g03 = S(0.0), g11 = S(0.0), g12 = S(0.0), g13 = S(0.0);
  S g22 = S(0.0), g23 = S(0.0), g33 = S(0.0);
  for (int r = 0; r < R; ++r) {
    const S* __restrict ar = A + r * m + i;
    const S c0 = ar[0], c1 = ar[1], c2 = ar[2], c3 = ar[3];
    g00 += c0 * c0;
    g01 += c0 * c1;
    g02 += c0 * c2;
    g03 += c0 * c3;
    g11 += c1 * c1;
    g12 += c1 * c2;
    g13 += c1 * c3;
    g22 += c2 * c2;
    g23 += c2 * c3;
    g33 += c3 * c3;
  }
  S* __restrict row = gram + i * m + i;
  row[0] = g00, row[1] = g01, row[2] = g02, row[3] = g03;
  row += m;
  row[1] = g11, row[2] = g12, row[3] = g13;
  row += m;
  row[2] = g22, row[3] = g23;
  row[m + 3] = g33;
}
template <class S>
void gram_of(const S* __restrict A, int m, int R, S* __restrict gram) {
  const int m4 = m - m % 4;
  for (int i = 0; i < m4; i += 4) {
    gram_diagonal_tile(A, m, R, i, gram);
    for (int j = i + 4; j < m4; j += 4) gram_tile(A, m, R, i, j, gram);
  }
  for (int i = 0; i < m; ++i)  // the entries outside the blocks: columns from m4 on
    for (int j = std::max(i, m4); j < m; ++j) {
      S v = S(0.0);
      for (int r = 0; r < R; ++r) v += A[r * m + i] * A[r * m + j];
      gram[i * m + j] = v;
    }
}

// Per link, the shortening coordinates at δ (PassResult::shortening, entries
// shortening_coordinate_count): a_r = U_r δ (a[r·m + j]), σ_r = ½ δ·a_r,
// ω_r = ∫ρ w ψ_r, Cδ, Eδ, H(l)δ (C = ∫ρ H, E = ∫ρ x H, H(l): all symmetric), Σσ_r² and δᵀEδ.
// have_tip: Cδ and H(l)δ are already in place (position kinematics, at this δ).
template <class S>
void shortening_coordinates(const LinkModes& lm, const S* d, S* a, bool have_tip = false) {
  const int m = lm.count(), R = lm.shortening_rank();
  S* sigma = a + R * m;
  S* omega = sigma + R;
  S* Cd = omega + R;
  S* Ed = Cd + m;
  if (!have_tip) {
    gemv(lm.shortening_mass().data(), m, m, m, d, Cd, false);
    gemv(lm.tip_shortening().data(), m, m, m, d, Ed + m, false);
  }
  gemv(lm.shortening_factors().data(), R * m, R * m, m, d, a, false);
  gemv_t(a, m, R, d, sigma);
  gemv(lm.shortening_projection_transpose().data(), R, R, m, d, omega, false);
  gemv(lm.shortening_first_moment().data(), m, m, m, d, Ed, false);
  S ss = S(0.0);
  for (int r = 0; r < R; ++r) {
    sigma[r] = 0.5 * sigma[r];
    ss += sigma[r] * sigma[r];
  }
  Ed[2 * m] = ss;
  Ed[2 * m + 1] = sum_products(d, static_cast<const S*>(Ed), m);
}
// Cδ and H(l)δ among a link's shortening coordinates.
template <class S>
const S* shortening_coordinates_Cd(const LinkModes& lm, const S* coords) {
  return coords + lm.shortening_rank() * (lm.count() + 2);
}
template <class S>
const S* shortening_coordinates_Hl(const LinkModes& lm, const S* coords) {
  return shortening_coordinates_Cd(lm, coords) + 2 * lm.count();
}

// Scratch entries of add_stiffening_factored.
inline int factored_pass_scratch(const LinkModes& lm) {
  const int m = lm.count();
  return 6 * lm.shortening_rank() + m * (m + 1) / 2;
}

// The terms of add_stiffening_n (recursive_pass.hpp) from the factors: with
// ω_r = ∫ρ w ψ_r (and rates), σ̈_r = δ̇ᵀU_rδ̇ + a_r·δ̈,
//   own_j += −A_x (Cδ)_j + α̇² (Eδ)_j + Σ_r a_r,j (α̈ ω_r − α̇² σ_r + 2α̇ ω̇_r + σ̈_r)
//            − Σ_r (∫ρφ_jψ_r)(α̈ σ_r + 2α̇ σ̇_r),
//   ∫ρ|u|² += −δᵀEδ + Σσ_r², ∫ρ u·u̇ += −δ̇ᵀEδ + Σσ_r σ̇_r, ∫ρ u×ü += Σ (ω_r σ̈_r − ω̈_r σ_r).
// coords: the link's shortening coordinates, computed here unless `cached`.
// zero_ddd: δ̈ = 0 (the bias of forward dynamics), so that its terms, exact zeros, are skipped.
template <class S>
void add_stiffening_factored(const LinkModes& lm, const S* d, const S* dd, const S* ddd, const V2<S>& Af,
                             const S& a1, const S& a2, S* coords, bool cached, S* scratch, S* own, S& I_u, S& J_u,
                             S& K_u, bool zero_ddd = false) {
  const int m = lm.count(), R = lm.shortening_rank(), P = m * (m + 1) / 2;
  if (!cached) shortening_coordinates(lm, d, coords);
  const S* a = coords;           // a_r = U_r δ
  const S* sg = coords + R * m;  // σ_r
  const S* w0 = sg + R;          // ω_r
  const S* Cd = w0 + R;          // C δ, E δ
  const S* Ed = Cd + m;
  const S& ss = Ed[2 * m];       // Σσ_r²
  const S& eE = Ed[2 * m + 1];  // δᵀEδ
  S* sgd = scratch;  // σ̇_r, σ̈_r
  S* sgdd = sgd + R;
  S* w1 = sgdd + R;  // ω̇_r, ω̈_r
  S* w2 = w1 + R;
  S* coef = w2 + R;  // the factors of a_r and of −∫ρφψ_r in own
  S* e = coef + R;
  S* vel = e + R;  // packed δ̇_j δ̇_k, off-diagonal pairs doubled
  for (int j = 0, q = 0; j < m; ++j) {  // the pairs (j, k >= j) row by row (LinkModes::pair_first)
    const S dj = dd[j];
    vel[q++] = dj * dj;
    for (int k = j + 1; k < m; ++k) vel[q++] = 2.0 * (dj * dd[k]);
  }
  gemv(lm.shortening_factors_packed().data(), R, R, P, vel, sgdd, false);  // δ̇ᵀU_rδ̇
  const double* PhiT = lm.shortening_projection_transpose().data();  // R × m
  gemv(PhiT, R, R, m, dd, w1, false);
  if (zero_ddd) {
    gemv_t(a, m, R, dd, sgd);  // a_r·δ̇
  } else {
    dots2(a, m, R, dd, ddd, sgd, coef);  // a_r·δ̇, a_r·δ̈
    for (int r = 0; r < R; ++r) sgdd[r] += coef[r];
    gemv(PhiT, R, R, m, ddd, w2, false);
  }
  const S a11 = a1 * a1;
  for (int j = 0; j < m; ++j) own[j] += -Af.x * Cd[j] + a11 * Ed[j];
  for (int r = 0; r < R; ++r) {
    coef[r] = a2 * w0[r] - a11 * sg[r] + 2.0 * (a1 * w1[r]) + sgdd[r];
    e[r] = -(a2 * sg[r] + 2.0 * (a1 * sgd[r]));
  }
  S ssd = S(0.0), kk = S(0.0);
  for (int r = 0; r < R; ++r) {
    ssd += sg[r] * sgd[r];
    kk += zero_ddd ? w0[r] * sgdd[r] : w0[r] * sgdd[r] - w2[r] * sg[r];
  }
  gemv(a, m, m, R, coef, own, true);
  gemv(lm.shortening_projection().data(), m, m, R, e, own, true);
  I_u = I_u - eE + ss;
  J_u = J_u - sum_products(Ed, dd, m) + ssd;
  K_u = K_u + kk;
}

// Scratch entries of stiff_mass_terms_factored.
inline int factored_mass_scratch(const LinkModes& lm) { return lm.shortening_rank(); }

// The terms of stiff_mass_terms (mass_matrix_pass.hpp) from the factors:
// arm_b_j = Σ_r (a_r,j ω_r − (∫ρφ_jψ_r) σ_r), gram = Σ_r a_r a_rᵀ (its upper triangle),
// δᵀQδ = 4Σσ_r².
// coords: receives the link's shortening coordinates (for the pass at this q);
// have_tip: their Cδ and H(l)δ are in place (shortening_coordinates).
template <class S>
std::pair<S, S> stiff_mass_terms_factored(const LinkModes& lm, const S* d, S* Cd, S* arm_b, S* gram, S* coords,
                                          S* scratch, bool have_tip = false) {
  const int m = lm.count(), R = lm.shortening_rank();
  shortening_coordinates(lm, d, coords, have_tip);
  const S* a = coords;
  const S* sg = coords + R * m;
  const S* w = sg + R;  // ω_r = ∫ρ w ψ_r
  const S* Cdc = w + R;
  const S* Ed = Cdc + m;
  for (int j = 0; j < m; ++j) Cd[j] = Cdc[j];
  gemv(a, m, m, R, w, arm_b, false);
  S* nsg = scratch;  // −σ_r
  for (int r = 0; r < R; ++r) nsg[r] = -sg[r];
  gemv(lm.shortening_projection().data(), m, m, R, nsg, arm_b, true);
  gram_of(a, m, R, gram);
  return {Ed[2 * m + 1], 4.0 * Ed[2 * m]};  // δᵀEδ, 4Σσ_r² (after H(l)δ)
}

}  // namespace flexarm::detail
