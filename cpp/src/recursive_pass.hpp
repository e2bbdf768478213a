// The recursive Newton–Euler pass of the equations of motion (docs/theory.md
// §4, §8), written once for any scalar type S that has +, −, ×, / and
// sin/cos found by argument-dependent lookup or in std (double,
// std::complex<double>, dual numbers). It computes
//     out = M(q) q̈ + h(q, q̇) (+ G(q) with gravity)
// for the linear model and for the model with geometric stiffening (the axial
// shortening x − ½ δᵀH(x)δ of every link, docs/theory.md §8), and with the
// exact tip rotation ψ = asin(w'(l)) of the exact level (§19; its curvature
// term is a stiffness force, exact_curvature.hpp). Kane's form:
// Q_k = Σ ∫ρ (∂p/∂q_k)·p̈ dx + Σ m (∂r/∂q_k)·r̈ + Σ J (∂α/∂q_k) α̈, with
// resultant forces of everything beyond a joint and their moments about it.
//
// Every physical parameter is read through ArmParameters<P> (parameters.hpp):
// the ρ-weighted modal integrals of each link times its density scale, hub and
// payload values from π. P is double (the arm as built, or any other π) or the
// scalar type S itself (π as dual numbers or symbols). Internal header: the
// one implementation behind both models, every scalar type and the derivatives.
#pragma once

#include <cmath>
#include <complex>
#include <vector>

#include "flexarm/arm.hpp"
#include "flexarm/parameters.hpp"
#include "recursive_state.hpp"
#include "exact_curvature.hpp"
#include "joint_pass.hpp"
#include "shortening_terms.hpp"

namespace flexarm::detail {

using std::asin;
using std::cos;
using std::sin;
using std::sqrt;

template <class S>
inline V2<S> rotate(const S& c, const S& s, const V2<S>& u) {  // R(α) u
  return {c * u.x - s * u.y, s * u.x + c * u.y};
}
template <class S>
inline V2<S> rotate_back(const S& c, const S& s, const V2<S>& u) {  // R(α)ᵀ u
  return {c * u.x + s * u.y, c * u.y - s * u.x};
}
// The mode count of every link when they all have the same (else 0): selects
// the compile-time specialisations of the passes.
inline int uniform_mode_count(const Arm& arm) {
  int fixed = arm.n_links() > 0 ? arm.mode_count(0) : 0;
  for (int i = 1; i < arm.n_links(); ++i)
    if (arm.mode_count(i) != fixed) fixed = 0;
  return fixed;
}

// Σ_j x_j y_j.
template <class S>
inline S dot_s(const S* x, const S* y, int m) {
  S v = S(0.0);
  for (int j = 0; j < m; ++j) v += x[j] * y[j];
  return v;
}

// Σ_j a_j x_j for double coefficients a.
template <class S, class Coef>
inline S dot(const Coef& a, const S* x, int m) {
  S v = S(0.0);
  for (int j = 0; j < m; ++j) v += a[j] * x[j];
  return v;
}
// xᵀ A y for a double matrix A.
template <class S, class Mat>
inline S quad(const Mat& A, const S* x, const S* y, int m) {
  S v = S(0.0);
  for (int j = 0; j < m; ++j) {
    S row = S(0.0);
    for (int k = 0; k < m; ++k) row += A(j, k) * y[k];
    v += x[j] * row;
  }
  return v;
}
// out = A x for a double matrix A.
template <class S, class Mat>
inline void matvec(const Mat& A, const S* x, S* out, int m) {
  for (int j = 0; j < m; ++j) {
    S v = S(0.0);
    for (int k = 0; k < m; ++k) v += A(j, k) * x[k];
    out[j] = v;
  }
}
// out = A x for a symmetric double matrix A (H(l), ∫ρ H): with a compile-time
// mode count the unrolled rows, else column by column (A(k, j) = A(j, k): the
// vectorised kernel of shortening_terms.hpp).
template <int Fixed, class S, class Mat>
inline void sym_matvec(const Mat& A, const S* x, S* out, int m) {
  if constexpr (Fixed > 0) {
    matvec(A, x, out, m);
  } else {
    gemv(A.data(), A.rows(), m, m, x, out, false);
  }
}
// xᵀ A y for a symmetric double matrix A; tmp: m entries of scratch.
template <int Fixed, class S, class Mat>
inline S sym_quad(const Mat& A, const S* x, const S* y, S* tmp, int m) {
  if constexpr (Fixed > 0) {
    return quad(A, x, y, m);
  } else {
    gemv(A.data(), A.rows(), m, m, y, tmp, false);
    return dot_s(x, tmp, m);
  }
}

// The own-link terms that the shortening adds (docs/theory.md §8) to the
// modal forces `own` and to ∫ρ|u|², ∫ρ u·u̇ and ∫ρ u×ü of link lm, with
// δ, δ̇, δ̈ = d, dd, ddd, the frame joint acceleration Af and the frame rates
// a1 = α̇, a2 = α̈. scratch: 8m + 4P + 2m² entries.
// Fixed: the mode count as a compile-time constant (0: read it from lm), so
// that the small loops of the usual 1–4 modes are unrolled. Links of many modes
// take add_stiffening_factored (shortening_terms.hpp, §8.9) instead: the same
// terms at O(R m²) rather than the m⁴ of these tensor contractions.
// ZeroQdd: δ̈ = 0 (ddd all zero, as in the bias pass of the forward dynamics):
// the terms in δ̈ are left out, which changes no result (each is an exact 0 added).
template <int Fixed, bool ZeroQdd = false, class S>
void add_stiffening_n(const LinkModes& lm, const S* d, const S* dd, const S* ddd, const V2<S>& Af, const S& a1,
                      const S& a2, S* scratch, S* own, S& I_u, S& J_u, S& K_u) {
  const int m = Fixed > 0 ? Fixed : lm.count(), P = m * (m + 1) / 2;
  const auto& C = lm.shortening_mass();
  const auto& E = lm.shortening_first_moment();
  const auto& T3 = lm.shortening_coupling();  // (l, j·m + k) = ∫ρ φ_l H_jk
  const auto& W = lm.shortening_inertia();    // packed ∫ρ H_p H_p'
  const auto& pj = lm.pair_first();
  const auto& pk = lm.pair_second();
  S* Cd = scratch;        // C δ
  S* Ed = Cd + m;         // E δ
  S* p = Ed + m;          // p_j = δᵀ P_j δ = 2 ∫ρ φ_j s
  S* pd = p + m;          // ∫ρ φ_j ṡ
  S* Bd = pd + m;         // (B δ)_j = ∫ρ (Hδ)_j w
  S* Bdd = Bd + m;        // (Ḃ δ)_j = ∫ρ (Hδ)_j ẇ
  S* Qd = Bdd + m;        // (Q δ)_j = 2 ∫ρ (Hδ)_j s
  S* Td = Qd + m;         // (T δ)_j = ∫ρ (Hδ)_j s̈
  S* wdd = Td + m;        // packed δ_r δ_s (off-diagonal pairs doubled)
  S* wcc = wdd + P;       // packed δ̇_r δ̇_s + δ_r δ̈_s, symmetrised the same way
  S* Qp = wcc + P;        // packed Q_jk = Σ W(jk, rs) δ_r δ_s
  S* Tp = Qp + P;         // packed T_jk = Σ W(jk, rs) (δ̇_r δ̇_s + δ_r δ̈_s)
  S* B = Tp + P;          // B_jk = Σ_l δ_l T3(l, jk)
  S* Bdot = B + m * m;    // Ḃ_jk = Σ_l δ̇_l T3(l, jk)
  matvec(C, d, Cd, m);
  matvec(E, d, Ed, m);
  for (int jk = 0; jk < m * m; ++jk) {
    S v = S(0.0), vd = S(0.0);
    for (int l = 0; l < m; ++l) {
      v += T3(l, jk) * d[l];
      vd += T3(l, jk) * dd[l];
    }
    B[jk] = v;
    Bdot[jk] = vd;
  }
  for (int j = 0; j < m; ++j) {
    S vp = S(0.0), vpd = S(0.0), vb = S(0.0), vbd = S(0.0);
    for (int l = 0; l < m; ++l) {
      S row = S(0.0), rowd = S(0.0);
      for (int k = 0; k < m; ++k) {
        row += T3(j, l * m + k) * d[k];
        rowd += T3(j, l * m + k) * dd[k];
      }
      vp += d[l] * row;
      vpd += d[l] * rowd;
      vb += B[j * m + l] * d[l];
      vbd += Bdot[j * m + l] * d[l];
    }
    p[j] = vp;
    pd[j] = vpd;
    Bd[j] = vb;
    Bdd[j] = vbd;
  }
  for (int q = 0; q < P; ++q) {
    const int r = pj[q], s = pk[q];
    if (r == s) {
      wdd[q] = d[r] * d[r];
      wcc[q] = ZeroQdd ? dd[r] * dd[r] : dd[r] * dd[r] + d[r] * ddd[r];
    } else {
      wdd[q] = 2.0 * (d[r] * d[s]);
      wcc[q] = ZeroQdd ? 2.0 * (dd[r] * dd[s]) : 2.0 * (dd[r] * dd[s]) + d[r] * ddd[s] + d[s] * ddd[r];
    }
  }
  for (int q = 0; q < P; ++q) {
    S vq = S(0.0), vt = S(0.0);
    for (int q2 = 0; q2 < P; ++q2) {
      vq += W(q, q2) * wdd[q2];
      vt += W(q, q2) * wcc[q2];
    }
    Qp[q] = vq;
    Tp[q] = vt;
  }
  for (int j = 0; j < m; ++j) Qd[j] = Td[j] = S(0.0);
  S dQd = S(0.0), dQdd = S(0.0);  // δᵀQδ, δᵀQδ̇
  for (int q = 0; q < P; ++q) {
    const int r = pj[q], s = pk[q];
    Qd[r] += Qp[q] * d[s];
    Td[r] += Tp[q] * d[s];
    if (r != s) {
      Qd[s] += Qp[q] * d[r];
      Td[s] += Tp[q] * d[r];
      dQdd += Qp[q] * (d[r] * dd[s] + d[s] * dd[r]);
    } else {
      dQdd += Qp[q] * (d[r] * dd[r]);
    }
    dQd += Qp[q] * wdd[q];
  }
  const S a11 = a1 * a1;
  for (int j = 0; j < m; ++j)
    own[j] += -Af.x * Cd[j] - 0.5 * (a2 * p[j]) - 2.0 * (a1 * pd[j]) + a2 * Bd[j] + a11 * (Ed[j] - 0.5 * Qd[j]) +
              2.0 * (a1 * Bdd[j]) + Td[j];
  I_u = I_u - dot_s(d, Ed, m) + 0.25 * dQd;
  J_u = J_u - dot_s(Ed, dd, m) + 0.5 * dQdd;
  S dBd = S(0.0), dBdd = S(0.0);  // δ̇ᵀBδ̇, δᵀBδ̈
  for (int j = 0; j < m; ++j)
    for (int k = 0; k < m; ++k) {
      dBd += dd[j] * B[j * m + k] * dd[k];
      if constexpr (!ZeroQdd) dBdd += d[j] * B[j * m + k] * ddd[k];
    }
  if constexpr (ZeroQdd)
    K_u = K_u + dBd;
  else
    K_u = K_u - 0.5 * dot_s(p, ddd, m) + dBd + dBdd;
}

// The pass. q, qd, qdd: N entries each; out: N entries. with_gravity adds G
// (a uniform field is the base accelerating by −g). kinematics_ready: res holds
// the position pass (position_kinematics_n, e.g. of the mass matrix) at this q and
// π, whose r, ∫ρw, w(l), s(l) and ∫ρs of every link are used as they are (the
// same values this pass would compute, bit for bit). frames_ready: res.links[i].c
// and .s already hold cos α_i, sin α_i for this q.
// Fixed > 0: every link has exactly Fixed modes (compile-time loop bounds).
// ZeroQdd: qdd is all zero (the bias h + G of the forward dynamics): every term
// in q̈ is left out at compile time. Each of them is an exact zero added to or
// subtracted from the others, so the outputs are those of the general pass, bit
// for bit (qdd must still point to N zeros: the rotors' and the factored
// stiffening terms read it).
// Long by design: the outward sweep and the inward sweep share each link's
// local state and the compile-time mode count; it is the hot path of every
// evaluation, and pieces would pass that state through calls.
template <int Fixed, bool ZeroQdd = false, class S, class P>
void recursive_pass_n(const Arm& arm, const ArmParameters<P>& par, PassResult<S>& res, const S* q, const S* qd,
                      const S* qdd, bool with_gravity, S* out, bool frames_ready, bool kinematics_ready = false) {
  frames_ready = frames_ready || kinematics_ready;
  if (!frames_ready) res.resize(arm);  // frames_ready: sized by the pass that made them
  // The shortening coordinates of the frames' q are reused (§8.9).
  const bool coords_ready = frames_ready && res.shortening_ready;
  res.shortening_ready = false;
  const int n = arm.n_links();
  const bool stiff = arm.geometric_stiffening(), exact = arm.exact_geometry();
  S alpha = S(0.0), ad = S(0.0), add = S(0.0);
  V2<S> r{S(0.0), S(0.0)}, v{S(0.0), S(0.0)};
  V2<S> A{S(0.0), S(0.0)};
  if (with_gravity) A = {S(-arm.gravity().x()), S(-arm.gravity().y())};
  S* gbuf = res.buffer.data();  // H(l)δ of the current link (m entries), reused per link

  // Forward pass: frames, joint velocities and accelerations (docs/theory.md §3, §8).
  for (int i = 0; i < n; ++i) {
    const LinkModes& lm = arm.modes(i);
    const int m = Fixed > 0 ? Fixed : lm.count(), k0 = arm.mode_index(i);
    const S* d = q + k0;
    const S* dd = qd + k0;
    const S* ddd = qdd + k0;
    PassFrame<S>& st = res.links[i];
    alpha += q[i];
    ad += qd[i];
    if constexpr (!ZeroQdd) add += qdd[i];
    st.alpha = alpha;
    st.alpha_dot = ad;
    st.alpha_ddot = add;
    if (!frames_ready) {
      st.c = cos(alpha);
      st.s = sin(alpha);
    }
    if (!kinematics_ready) st.r = r;
    st.v = v;
    st.a = A;
    const auto& phi_l = lm.tip_value();
    if (!kinematics_ready) st.wl = dot(phi_l, d, m);
    st.wld = dot(phi_l, dd, m);
    st.wldd = ZeroQdd ? S(0.0) : dot(phi_l, ddd, m);
    const P& sr = par.density_scale(i);  // every ρ-weighted integral of link i is scaled by it
    if (!kinematics_ready) st.cw = sr * dot(lm.mass_integral(), d, m);
    st.cwd = sr * dot(lm.mass_integral(), dd, m);
    st.cwdd = ZeroQdd ? S(0.0) : sr * dot(lm.mass_integral(), ddd, m);
    if (!kinematics_ready) st.sl = st.sx = S(0.0);
    st.sld = st.sldd = st.sxd = st.sxdd = S(0.0);
    if (stiff && m > 0) {
      const auto& Hl = lm.tip_shortening();
      const auto& C = lm.shortening_mass();
      S* tmp = gbuf + m;
      const S* Cd = tmp + m;  // C δ (H and C symmetric: δᵀC δ̇ = (Cδ)·δ̇)
      const S* Hd = gbuf;     // H(l)δ
      if (Fixed == 0 && factored_shortening(lm)) {
        // The link's shortening coordinates at q (§8.9), for the inward sweep too.
        S* coords = res.shortening.data() + res.shortening_at[i];
        if (!coords_ready) shortening_coordinates(lm, d, coords);
        Cd = shortening_coordinates_Cd(lm, static_cast<const S*>(coords));
        Hd = shortening_coordinates_Hl(lm, static_cast<const S*>(coords));
      } else {
        sym_matvec<Fixed>(C, d, tmp + m, m);
        sym_matvec<Fixed>(Hl, d, gbuf, m);
      }
      if (!kinematics_ready) st.sl = 0.5 * dot_s(Hd, d, m);
      st.sld = dot_s(Hd, dd, m);
      st.sldd = sym_quad<Fixed>(Hl, dd, dd, tmp, m);
      if constexpr (!ZeroQdd) st.sldd += dot_s(Hd, ddd, m);
      if (!kinematics_ready) st.sx = sr * (0.5 * dot_s(d, Cd, m));
      st.sxd = sr * dot_s(Cd, dd, m);
      S sxdd = sym_quad<Fixed>(C, dd, dd, tmp, m);
      if constexpr (!ZeroQdd) sxdd += dot_s(Cd, ddd, m);
      st.sxdd = sr * sxdd;
    }
    const double l = lm.length();
    // u(l) = [l − s(l), w(l)] in the frame; p̈ = r̈ + R(α̈ S u − α̇² u + 2α̇ S u̇ + ü).
    const S ux = l - st.sl, uy = st.wl, uxd = -st.sld, uyd = st.wld, uxdd = -st.sldd, uydd = st.wldd;
    const V2<S> du{ux, uy};
    const V2<S> dv{-ad * uy + uxd, ad * ux + uyd};
    const V2<S> da{-add * uy - ad * ad * ux - 2.0 * ad * uyd + uxdd, add * ux - ad * ad * uy + 2.0 * ad * uxd + uydd};
    if (kinematics_ready)
      r = i + 1 < n ? res.links[i + 1].r : res.tip.r;
    else
      r = r + rotate(st.c, st.s, du);
    v = v + rotate(st.c, st.s, dv);
    A = A + rotate(st.c, st.s, da);
    const auto& slope = lm.tip_slope();
    const S ts = dot(slope, d, m), tsd = dot(slope, dd, m), tsdd = ZeroQdd ? S(0.0) : dot(slope, ddd, m);
    if (exact && m > 0) {
      // ψ = asin(s) of the tip slope s (docs/theory.md §19): ψ̇ = ṡ/c,
      // ψ̈ = s̈/c + s ṡ²/c³ with c = √(1 − s²).
      const double sv = real_value(ts);
      if (!(std::abs(sv) < 1.0)) throw SlopeError(i, sv, l);
      const S ic = 1.0 / sqrt(1.0 - ts * ts);
      st.tip_turn = ic;
      alpha += asin(ts);
      ad += tsd * ic;
      if constexpr (ZeroQdd)
        add += ts * tsd * tsd * (ic * ic * ic);
      else
        add += tsdd * ic + ts * tsd * tsd * (ic * ic * ic);
    } else {
      st.tip_turn = S(1.0);
      alpha += ts;
      ad += tsd;
      if constexpr (!ZeroQdd) add += tsdd;
    }
  }
  res.tip.r = r;
  res.tip.v = v;
  res.tip.a = A;
  res.tip.alpha = alpha;
  res.tip.alpha_dot = ad;
  res.tip.alpha_ddot = add;

  // Backward pass.
  V2<S> F = S(par.payload_mass()) * A;
  S N = par.payload_inertia() * add;  // about the current distal joint
  S* b = res.buffer.data();
  for (int i = n - 1; i >= 0; --i) {
    const LinkModes& lm = arm.modes(i);
    PassFrame<S>& st = res.links[i];
    const int m = Fixed > 0 ? Fixed : lm.count(), k0 = arm.mode_index(i);
    const double rho = lm.mass_per_length(), l = lm.length();
    const P& sr = par.density_scale(i);
    const P mass = sr * (rho * l);
    const double S1 = 0.5 * rho * l * l, I0 = rho * l * l * l / 3.0;
    const S a1 = st.alpha_dot, a2 = st.alpha_ddot;
    const S* d = q + k0;
    const S* dd = qd + k0;
    const S* ddd = qdd + k0;
    // Frame components of the joint acceleration and of the distal force.
    const V2<S> Af = rotate_back(st.c, st.s, st.a);
    const V2<S> Ff = rotate_back(st.c, st.s, F);

    // Link i's own resultant (frame) and moment about r_i: ∫ρ u, ∫ρ u̇, ∫ρ ü.
    // (cw, sx and their rates are already scaled; the rest of link i's own
    // integrals are summed unscaled and scaled once.)
    const V2<S> U0{sr * S1 - st.sx, st.cw}, U1{-st.sxd, st.cwd}, U2{-st.sxdd, st.cwdd};
    S I_u = S(I0), J_u = S(0.0), K_u = S(0.0);  // ∫ρ|u|², ∫ρ u·u̇, ∫ρ u×ü
    if (m > 0) {
      const auto& Mphi = lm.beam_mass_matrix();
      const auto& c = lm.mass_integral();
      const auto& dmom = lm.first_moment_integral();
      S* Md = b;             // Mφ δ
      S* own = b + m;        // own-link generalised force of each mode
      S* g = b + 2 * m;      // H(l)δ (stiff only)
      matvec(Mphi, d, Md, m);
      for (int j = 0; j < m; ++j) {
        if constexpr (ZeroQdd) {
          own[j] = c[j] * Af.y + a2 * dmom[j] - a1 * a1 * Md[j];
        } else {
          S v1 = S(0.0);
          for (int k = 0; k < m; ++k) v1 += Mphi(j, k) * ddd[k];
          own[j] = c[j] * Af.y + a2 * dmom[j] + v1 - a1 * a1 * Md[j];
        }
      }
      I_u = I_u + dot_s(d, Md, m);
      J_u = dot_s(dd, Md, m);
      K_u = ZeroQdd ? S(0.0) : dot(dmom, ddd, m);
      if (stiff && Fixed == 0 && factored_shortening(lm))  // the coordinates from the outward sweep
        add_stiffening_factored(lm, d, dd, ddd, Af, a1, a2, res.shortening.data() + res.shortening_at[i], true,
                                b + 3 * m, own, I_u, J_u, K_u, ZeroQdd);
      else if (stiff)
        add_stiffening_n<Fixed, ZeroQdd>(lm, d, dd, ddd, Af, a1, a2, b + 3 * m, own, I_u, J_u, K_u);
      for (int j = 0; j < m; ++j) own[j] = sr * own[j];
      // Distal part: δ_j moves joint i+1 by R[−(H(l)δ)_j, φ_j(l)] and turns it by
      // φ_j'(l) ∂ψ/∂w'(l) (1 below the exact level).
      const auto& phi_l = lm.tip_value();
      const auto& slope = lm.tip_slope();
      const S* Hd = g;  // H(l)δ: among the coordinates of a factored link (outward sweep)
      if (stiff && Fixed == 0 && factored_shortening(lm))
        Hd = shortening_coordinates_Hl(lm, static_cast<const S*>(res.shortening.data() + res.shortening_at[i]));
      else if (stiff)
        sym_matvec<Fixed>(lm.tip_shortening(), d, g, m);
      const S Nt = st.tip_turn * N;  // the distal moment times ∂ψ/∂w'(l)
      for (int j = 0; j < m; ++j) {
        S value = own[j] + phi_l[j] * Ff.y + slope[j] * Nt;
        if (stiff) value -= Hd[j] * Ff.x;
        out[k0 + j] = value;
      }
    }
    I_u = sr * I_u;
    J_u = sr * J_u;
    K_u = sr * K_u;
    const V2<S> Fl{mass * Af.x - a2 * U0.y - a1 * a1 * U0.x - 2.0 * a1 * U1.y + U2.x,
                   mass * Af.y + a2 * U0.x - a1 * a1 * U0.y + 2.0 * a1 * U1.x + U2.y};
    const S N_link = cross(U0, Af) + a2 * I_u + 2.0 * a1 * J_u + K_u;
    // Move the distal moment from r_{i+1} to r_i (cross products are rotation
    // invariant, so frame components serve), add link i.
    const V2<S> ul{l - st.sl, st.wl};
    N = N + cross(ul, Ff) + N_link;
    F = F + rotate(st.c, st.s, Fl);
    st.force = F;
    F = F + S(par.hub_mass(i)) * st.a;
    N = N + par.hub_inertia(i) * a2;
    st.moment = N;
    out[i] = N;
  }
  res.shortening_ready = true;
}

// The pass with the mode count as a compile-time constant when every link
// has the same 1–4 modes (the usual arms: unrolled loops). par: π (the arm's
// own, arm.parameters(), or any other of the same layout).
template <class S, class P>
void recursive_pass(const Arm& arm, const ArmParameters<P>& par, PassResult<S>& res, const S* q, const S* qd,
                    const S* qdd, bool with_gravity, S* out, bool frames_ready = false) {
  switch (uniform_mode_count(arm)) {
    case 1: recursive_pass_n<1>(arm, par, res, q, qd, qdd, with_gravity, out, frames_ready); break;
    case 2: recursive_pass_n<2>(arm, par, res, q, qd, qdd, with_gravity, out, frames_ready); break;
    case 3: recursive_pass_n<3>(arm, par, res, q, qd, qdd, with_gravity, out, frames_ready); break;
    case 4: recursive_pass_n<4>(arm, par, res, q, qd, qdd, with_gravity, out, frames_ready); break;
    default: recursive_pass_n<0>(arm, par, res, q, qd, qdd, with_gravity, out, frames_ready); break;
  }
  // The rotors of elastic joints (docs/theory.md §21): no velocity-product or
  // gravity terms, their inertia only.
  if (arm.n_elastic() == 0) return;
  for (int k = arm.link_dof(); k < arm.dof(); ++k) out[k] = S(0.0);
  add_joint_inertial_forces(arm, par, res, qdd, out);
}

// The pass at q̈ = 0: out = h(q, q̇) (+ G), the bias of the forward dynamics,
// equal bit for bit to recursive_pass with zero accelerations but without
// their terms. zeros: N zero entries (read by the rotors' terms only).
// kinematics_ready: res holds the position pass at this q with this π (as
// mass_matrix leaves it), whose frames, joint positions and first moments are reused.
template <class S, class P>
void bias_pass(const Arm& arm, const ArmParameters<P>& par, PassResult<S>& res, const S* q, const S* qd,
               const S* zeros, bool with_gravity, S* out, bool kinematics_ready = false) {
  const bool k = kinematics_ready;
  switch (uniform_mode_count(arm)) {
    case 1: recursive_pass_n<1, true>(arm, par, res, q, qd, zeros, with_gravity, out, k, k); break;
    case 2: recursive_pass_n<2, true>(arm, par, res, q, qd, zeros, with_gravity, out, k, k); break;
    case 3: recursive_pass_n<3, true>(arm, par, res, q, qd, zeros, with_gravity, out, k, k); break;
    case 4: recursive_pass_n<4, true>(arm, par, res, q, qd, zeros, with_gravity, out, k, k); break;
    default: recursive_pass_n<0, true>(arm, par, res, q, qd, zeros, with_gravity, out, k, k); break;
  }
  if (arm.n_elastic() == 0) return;
  for (int k = arm.link_dof(); k < arm.dof(); ++k) out[k] = S(0.0);
  add_joint_inertial_forces(arm, par, res, zeros, out);
}

// The arm's own parameters.
template <class S>
void recursive_pass(const Arm& arm, PassResult<S>& res, const S* q, const S* qd, const S* qdd, bool with_gravity,
                    S* out, bool frames_ready = false) {
  recursive_pass(arm, arm.parameters(), res, q, qd, qdd, with_gravity, out, frames_ready);
}

}  // namespace flexarm::detail
