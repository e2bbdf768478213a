// The mass matrix M(q) of docs/theory.md §4 and §8 for any scalar type S,
// from the composite inertias of the chain beyond each coordinate (O(N²)):
// M_ak = the momentum of everything the twist of coordinate k moves, under
// the twist of coordinate a. Every inertial value is read through
// ArmParameters<P> (density scales, hub and payload masses and inertias).
// Internal header; the one implementation behind every scalar type.
//
// Notation per link b: frame R_b = R(α_b), joint r_b, normal n_b = R_b e_y;
// modal integrals c_j = ∫ρφ_j, d_j = ∫ρxφ_j, Mφ = ∫ρφφᵀ.
#pragma once

#include "exact_curvature.hpp"
#include "joint_pass.hpp"
#include "kinematics_pass.hpp"

namespace flexarm::detail {

// Planar rigid-body inertia about a reference point o (a joint): mass, first
// moment Σ m (p − o), second moment Σ (m |p − o|² + J).
template <class S>
struct CompositeInertia {
  S m, I;
  V2<S> h;
  // Moves the reference point by −d (from o to o − d).
  void shift(const V2<S>& d) {
    I = I + (2.0 * dot2(d, h) + m * dot2(d, d));
    h = h + m * d;
  }
};

// Own-link terms of a bent, shortening link for M (docs/theory.md §8), before
// the density scale: Cd = ∫ρ (Hδ) dx, arm_b_j = ∫ρ [(Hδ)_j w − φ_j s] dx (the
// moment arm of mode j's axial motion), gram = ∫ρ (Hδ)(Hδ)ᵀ dx (m × m, row
// major; M reads its upper triangle, the only one the factored form fills).
// Returns (δᵀEδ, δᵀQδ) = (2∫ρ x s dx, 4∫ρ s² dx). The tensor form; links of
// many modes take stiff_mass_terms_factored (shortening_terms.hpp, §8.9).
template <int Fixed, class S>
std::pair<S, S> stiff_mass_terms(const LinkModes& lm, const S* d, S* Cd, S* arm_b, S* gram) {
  const int m = Fixed > 0 ? Fixed : lm.count();
  const auto& T3 = lm.shortening_coupling();
  const auto& W = lm.shortening_inertia();
  const auto& pairs = lm.pair_index();
  matvec(lm.shortening_mass(), d, Cd, m);
  // δ_l δ_k: formed once when m is a compile-time constant (the same products).
  S dd_fixed[Fixed > 0 ? Fixed * Fixed : 1];
  if constexpr (Fixed > 0)
    for (int l = 0; l < m; ++l)
      for (int k = 0; k < m; ++k) dd_fixed[l * m + k] = d[l] * d[k];
  auto dd = [&](int l, int k) -> S {
    if constexpr (Fixed > 0)
      return dd_fixed[l * m + k];
    else
      return d[l] * d[k];
  };
  for (int j = 0; j < m; ++j) {
    S bd = S(0.0), pj = S(0.0);
    for (int l = 0; l < m; ++l)
      for (int k = 0; k < m; ++k) {
        bd += T3(l, j * m + k) * dd(l, k);
        pj += T3(j, l * m + k) * dd(l, k);
      }
    arm_b[j] = bd - 0.5 * pj;
  }
  for (int i = 0; i < m; ++i)
    for (int j = i; j < m; ++j) {
      S v = S(0.0);
      for (int r = 0; r < m; ++r)
        for (int t = 0; t < m; ++t) v += W(pairs(i, r), pairs(j, t)) * dd(r, t);
      gram[i * m + j] = gram[j * m + i] = v;
    }
  const S eE = quad(lm.shortening_first_moment(), d, d, m);
  S qQ = S(0.0);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j) qQ += d[i] * gram[i * m + j] * d[j];
  return {eE, qQ};
}

// The loops of the assembly run over a handful of coordinates (1 to ~N): left
// scalar, since their vectorised forms (with their prologues, epilogues and
// trip-count checks) cost more instructions than they save at these lengths.
#if defined(__GNUC__) && !defined(__clang__)
#define FLEXARM_SCALAR_LOOPS __attribute__((optimize("no-tree-vectorize")))
#else
#define FLEXARM_SCALAR_LOOPS
#endif

// M(q) into M (anything with M(i, j) = value for S values). Runs the position
// kinematics first (res then holds the frames and twists at q).
// The coordinates proximal to link b's modes are θ_0..θ_b and the modes of the
// links before b, which are the contiguous rows n .. mode_index(b) − 1: two plain
// ranges. Every entry of the linear model is formed by the same operations in the
// same order as a coordinate-by-coordinate assembly (the same M, bit for bit); with
// stiffening, the axial motion of a mode is folded into its coefficients once (nj, wj:
// the same sums, rounded differently), so that its entries cost the same products as
// the linear ones; the loops read the
// twists through local pointers and the link's values from locals, so that the
// stores into M (which may alias any S) force no reloads.
template <int Fixed, class S, class P, class Mat>
FLEXARM_SCALAR_LOOPS void mass_matrix_n(const Arm& arm, const ArmParameters<P>& par, PassResult<S>& res, const S* q,
                                        Mat& M) {
  position_kinematics_n<Fixed>(arm, par, res, q);
  const int n = arm.n_links();
  const bool stiffening = arm.geometric_stiffening();
  const S* omega = res.omega.data();
  const V2<S>* translation = res.translation.data();
  const V2<S>* center = res.center.data();
  V2<S>* vel_next = res.velocity_at.data();       // twist velocities at r_{b+1}
  V2<S>* vel_joint = res.velocity_at_joint.data();  // and at r_b
  CompositeInertia<S> composite{S(par.payload_mass()), S(par.payload_inertia()), V2<S>{S(0.0), S(0.0)}};
  for (int b = n - 1; b >= 0; --b) {
    const LinkModes& lm = arm.modes(b);
    const PassFrame<S>& st = res.links[b];
    const int m = Fixed > 0 ? Fixed : lm.count(), k0 = arm.mode_index(b);
    const double rho = lm.mass_per_length(), l = lm.length();
    const P sr = par.density_scale(b);
    const S* d = q + k0;
    const V2<S> rb = st.r, r_next = (b + 1 < n) ? res.links[b + 1].r : res.tip.r;
    // Every coordinate before link b's modes: θ_0..θ_b, then rows n .. k0 − 1.
    auto for_each_proximal = [&](auto&& f) {
      for (int a = 0; a <= b; ++a) f(a);
      for (int a = n; a < k0; ++a) f(a);
    };
    const bool stiff = stiffening && m > 0;
    for_each_proximal([&](int a) {
      const V2<S> lever{rb.x - center[a].x, rb.y - center[a].y};
      vel_joint[a] = translation[a] + omega[a] * perp(lever);
      if (m > 0) {
        const V2<S> lever_next{r_next.x - center[a].x, r_next.y - center[a].y};
        vel_next[a] = translation[a] + omega[a] * perp(lever_next);
      }
    });
    S* Cd = res.buffer.data();
    S* arm_b = Cd + m;
    S* gram = arm_b + m;
    std::pair<S, S> shortening{S(0.0), S(0.0)};
    if (stiff && Fixed == 0 && factored_shortening(lm))
      shortening = stiff_mass_terms_factored(lm, d, Cd, arm_b, gram, res.shortening.data() + res.shortening_at[b],
                                             gram + m * m, true);  // Cδ, H(l)δ from the kinematics
    else if (stiff)
      shortening = stiff_mass_terms<Fixed>(lm, d, Cd, arm_b, gram);
    const V2<S> tangent{st.c, st.s}, normal{-st.s, st.c};
    if (m > 0) {
      const V2<S> Sh = perp(composite.h);
      const double* c_int = lm.mass_integral().data();
      const double* d_int = lm.first_moment_integral().data();
      const auto& Mphi = lm.beam_mass_matrix();
      for (int j = 0; j < m; ++j) {
        const int k = k0 + j;
        // δ_bj turns about r_{b+1} itself: its velocity there is the translation.
        const V2<S> vk = translation[k];
        const S wk = omega[k];
        // Momentum (linear Pm, angular L about r_{b+1}) of C_{b+1} under the twist of δ_bj.
        const V2<S> Pm = composite.m * vk + wk * Sh;
        const S L = dot2(vk, Sh) + wk * composite.I;
        // ∫ρ φ_j n_b·(velocity of twist a at p) = c_j n_b·v_a(r_b) + ω_a d_j; stiffened, the
        // axial motion −(H(x)δ)_j along the tangent adds −(Cδ)_j t_b·v_a(r_b) + ω_a arm_j,
        // folded into the mode's coefficients once: nj·v_a(r_b) + ω_a wj.
        const P cj = sr * c_int[j], dj = sr * d_int[j];
        V2<S> nj{S(0.0), S(0.0)};
        S wj = S(0.0);
        if (stiff) {
          const S sCd = sr * Cd[j];
          nj = {cj * normal.x - sCd * tangent.x, cj * normal.y - sCd * tangent.y};
          wj = dj + sr * arm_b[j];
        }
        for_each_proximal([&](int a) {
          const S wa = omega[a];
          const V2<S> vj = vel_joint[a];
          const S own = stiff ? dot2(nj, vj) + wa * wj : cj * dot2(normal, vj) + wa * dj;
          const S value = own + dot2(vel_next[a], Pm) + wa * L;
          M(a, k) = value;
          M(k, a) = value;
        });
        for (int i = 0; i <= j; ++i) {
          const int a = k0 + i;
          S value = sr * Mphi(i, j) + dot2(translation[a], Pm) + omega[a] * L;
          if (stiff) value += sr * gram[i * m + j];
          M(a, k) = value;
          M(k, a) = value;
        }
      }
    }
    // Composite beyond joint b about r_b: C_{b+1} moved from r_{b+1} to r_b,
    // link b (deformed; shortened: ∫ρu = [S1 − ∫ρs, cᵀδ], ∫ρ|u|² gains
    // −2∫ρxs + ∫ρs²) and hub b.
    composite.shift(rotate(st.c, st.s, V2<S>{l - st.sl, st.wl}));  // r_{b+1} − r_b
    composite.m = composite.m + (sr * (rho * l) + par.hub_mass(b));
    composite.h = composite.h + rotate(st.c, st.s, V2<S>{sr * (0.5 * rho * l * l) - st.sx, st.cw});
    const S own_inertia = rho * l * l * l / 3.0 + quad(lm.beam_mass_matrix(), d, d, m) - shortening.first +
                          0.25 * shortening.second;
    composite.I = composite.I + (sr * own_inertia + par.hub_inertia(b));
    // Joint column θ_b: a pure rotation about r_b, so at r_b Pm = S h, L = I.
    const V2<S> Pm = perp(composite.h);
    const S L = composite.I;
    for_each_proximal([&](int a) {
      const S value = dot2(vel_joint[a], Pm) + omega[a] * L;
      M(a, b) = value;
      M(b, a) = value;
    });
  }
  res.shortening_ready = true;  // the coordinates of every factored link at q (§8.9)
}

template <class S, class P, class Mat>
void mass_matrix(const Arm& arm, const ArmParameters<P>& par, PassResult<S>& res, const S* q, Mat& M) {
  switch (uniform_mode_count(arm)) {
    case 1: mass_matrix_n<1>(arm, par, res, q, M); break;
    case 2: mass_matrix_n<2>(arm, par, res, q, M); break;
    case 3: mass_matrix_n<3>(arm, par, res, q, M); break;
    case 4: mass_matrix_n<4>(arm, par, res, q, M); break;
    default: mass_matrix_n<0>(arm, par, res, q, M); break;
  }
  if (arm.n_elastic() > 0) joint_mass_matrix(arm, par, res, M);
}

// K q + D q̇ (docs/theory.md §4, §21) into out: b_i θ̇_i on the joints,
// s_EI,i ω_ij² δ_ij + c_ij δ̇_ij on the modes (K from the nominal ω² times the
// rigidity scale: the basis is fixed). At the exact level the stiffness force
// gains the exact-curvature force s_EI,i ∂U_c/∂δ (docs/theory.md §19).
template <class S, class P>
void stiffness_damping_forces(const Arm& arm, const ArmParameters<P>& par, const S* q, const S* qd, S* out) {
  for (int i = 0; i < arm.n_links(); ++i) {
    out[i] = par.hub_friction(i) * qd[i];
    const LinkModes& lm = arm.modes(i);
    const P& se = par.rigidity_scale(i);
    for (int j = 0, k = arm.mode_index(i); j < lm.count(); ++j, ++k) {
      const double w = lm.omega()[j];
      out[k] = (se * (w * w)) * q[k] + par.modal_damping(i, j) * qd[k];
    }
    if (arm.exact_geometry() && lm.count() > 0)
      add_curvature_force(arm.curvature(i), i, q + arm.mode_index(i), out + arm.mode_index(i), se);
  }
  // Elastic joints (docs/theory.md §21): spring, damper and motor friction.
  if (arm.n_elastic() == 0) return;
  for (int k = arm.link_dof(); k < arm.dof(); ++k) out[k] = S(0.0);
  add_joint_forces(arm, par, q, qd, out);
}

}  // namespace flexarm::detail
