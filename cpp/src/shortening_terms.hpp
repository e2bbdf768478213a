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
#include "shortening_kernels.hpp"

namespace flexarm::detail {

// Links of at least this many modes take the factored terms (fewer: the tensors).
constexpr int factored_shortening_min_modes = 5;

// (LinkModes computes the factors from the same count on, shortening_factors.cpp.)
inline bool factored_shortening(const LinkModes& lm) {
  return lm.count() >= factored_shortening_min_modes && lm.shortening_rank() > 0;
}

// Per link, the shortening coordinates at δ (PassResult::shortening, entries
// shortening_coordinate_count): a_r = U_r δ by mode (a[j·R + r] = (U_r δ)_j: each
// mode's R entries in a row, which the gram and the sums over r read), σ_r = ½ δ·a_r,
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
  gemv(static_cast<const S*>(a), R, R, m, d, sigma, false);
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
  return 6 * lm.shortening_rank() + m * (m + 1) / 2 + m;
}

// The factors of a_r and of −∫ρφψ_r in the own forces of add_stiffening_factored:
// coef_r = α̈ ω_r − α̇² σ_r + 2α̇ ω̇_r + σ̈_r, e_r = −(α̈ σ_r + 2α̇ σ̇_r) (a11 = α̇²); over
// unaliased arrays, so that the double instantiation vectorises.
template <class S>
void own_factors(int R, const S a1, const S a2, const S a11, const S* __restrict w0, const S* __restrict sg,
                 const S* __restrict w1, const S* __restrict sgd, const S* __restrict sgdd, S* __restrict coef,
                 S* __restrict e) {
  for (int r = 0; r < R; ++r) {
    coef[r] = a2 * w0[r] - a11 * sg[r] + 2.0 * (a1 * w1[r]) + sgdd[r];
    e[r] = -(a2 * sg[r] + 2.0 * (a1 * sgd[r]));
  }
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
  packed_pair_products(dd, m, vel + P, vel);  // (scratch: 2δ̇ after them)
  gemv(lm.shortening_factors_packed().data(), R, R, P, vel, sgdd, false);  // δ̇ᵀU_rδ̇
  const double* PhiT = lm.shortening_projection_transpose().data();  // R × m
  gemv(PhiT, R, R, m, dd, w1, false);
  gemv(a, R, R, m, dd, sgd, false);  // a_r·δ̇
  if (!zero_ddd) {
    gemv(a, R, R, m, ddd, coef, false);  // a_r·δ̈
    for (int r = 0; r < R; ++r) sgdd[r] += coef[r];
    gemv(PhiT, R, R, m, ddd, w2, false);
  }
  const S a11 = a1 * a1;
  for (int j = 0; j < m; ++j) own[j] += -Af.x * Cd[j] + a11 * Ed[j];
  own_factors(R, a1, a2, a11, w0, sg, static_cast<const S*>(w1), static_cast<const S*>(sgd),
              static_cast<const S*>(sgdd), coef, e);
  S ssd = S(0.0), kk = S(0.0);
  for (int r = 0; r < R; ++r) {
    ssd += sg[r] * sgd[r];
    kk += zero_ddd ? w0[r] * sgdd[r] : w0[r] * sgdd[r] - w2[r] * sg[r];
  }
  column_sums(a, PhiT, R, m, static_cast<const S*>(coef), static_cast<const S*>(e), own, true);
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
  S* nsg = scratch;  // −σ_r
  negated(sg, R, nsg);
  column_sums(a, lm.shortening_projection_transpose().data(), R, m, w, static_cast<const S*>(nsg), arm_b, false);
  gram_of(a, m, R, gram);
  return {Ed[2 * m + 1], 4.0 * Ed[2 * m]};  // δᵀEδ, 4Σσ_r² (after H(l)δ)
}

}  // namespace flexarm::detail
