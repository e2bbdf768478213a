// Position kinematics of docs/theory.md §3 and §8 for any scalar type S: the
// frame of every link (angle, cos, sin, joint position), the first moments
// ∫ρw and ∫ρs of every link, the end effector, and the rigid-motion twist of
// every generalised coordinate (what M and the Jacobians are built from).
// Internal header; the one implementation behind every scalar type.
#pragma once

#include "flexarm/arm.hpp"
#include "flexarm/parameters.hpp"
#include "recursive_state.hpp"
#include "recursive_pass.hpp"

namespace flexarm::detail {

template <class S>
inline V2<S> perp(const V2<S>& v) {  // rotation by +90°
  return {-v.y, v.x};
}
template <class S>
inline S dot2(const V2<S>& a, const V2<S>& b) {
  return a.x * b.x + a.y * b.y;
}
// Velocity at p of the twist of coordinate a (res.translation, .omega, .center).
template <class S>
inline V2<S> twist_velocity(const PassResult<S>& res, int a, const V2<S>& p) {
  const V2<S> lever{p.x - res.center[a].x, p.y - res.center[a].y};
  return res.translation[a] + res.omega[a] * perp(lever);
}

// Fills res.links[i].{alpha, c, s, r, cw, wl, sl, sx}, res.tip.{r, alpha} and
// the twists at q. Fixed > 0: every link has exactly Fixed modes.
template <int Fixed, class S, class P>
void position_kinematics_n(const Arm& arm, const ArmParameters<P>& par, PassResult<S>& res, const S* q) {
  res.resize(arm);
  res.shortening_ready = false;  // a new q: the mass matrix fills them (§8.9)
  const int n = arm.n_links();
  const bool stiffening = arm.geometric_stiffening(), exact = arm.exact_geometry();
  S alpha = S(0.0);
  V2<S> r{S(0.0), S(0.0)};
  S* g = res.buffer.data();  // H(l)δ of the current link
  for (int i = 0; i < n; ++i) {
    const LinkModes& lm = arm.modes(i);
    const int m = Fixed > 0 ? Fixed : lm.count(), k0 = arm.mode_index(i);
    const S* d = q + k0;
    PassFrame<S>& st = res.links[i];
    alpha += q[i];
    st.alpha = alpha;
    st.c = cos(alpha);
    st.s = sin(alpha);
    st.r = r;
    // θ_i rotates everything beyond joint i about r_i.
    res.omega[i] = S(1.0);
    res.translation[i] = {S(0.0), S(0.0)};
    res.center[i] = r;
    st.cw = par.density_scale(i) * dot(lm.mass_integral(), d, m);
    st.wl = dot(lm.tip_value(), d, m);
    st.sl = st.sx = S(0.0);
    const bool stiff = stiffening && m > 0;
    if (stiff) {
      // The tip shortens by s(l) = ½ δᵀH(l)δ (docs/theory.md §8).
      if (Fixed == 0 && factored_shortening(lm)) {
        // H(l)δ and Cδ straight into the link's shortening coordinates (§8.9; the mass
        // matrix completes them).
        S* coords = res.shortening.data() + res.shortening_at[i];
        S* Cd = coords + lm.shortening_rank() * (m + 2);
        g = Cd + 2 * m;
        gemv(lm.shortening_mass().data(), m, m, m, d, Cd, false);
        gemv(lm.tip_shortening().data(), m, m, m, d, g, false);
        st.sx = par.density_scale(i) * (0.5 * dot_s(d, static_cast<const S*>(Cd), m));
      } else {
        g = res.buffer.data();
        sym_matvec<Fixed>(lm.tip_shortening(), d, g, m);
        st.sx = par.density_scale(i) * (0.5 * sym_quad<Fixed>(lm.shortening_mass(), d, d, g + m, m));
      }
      st.sl = 0.5 * dot_s(g, d, m);
    }
    const V2<S> r_next = r + rotate(st.c, st.s, V2<S>{lm.length() - st.sl, st.wl});
    const V2<S> tangent{st.c, st.s}, normal{-st.s, st.c};
    // δ_ij moves everything beyond joint i+1 by R_i [−(H(l)δ)_j, φ_j(l)] and
    // turns it by φ_j'(l) ∂ψ/∂w'(l) about r_{i+1}: the tip turns by ψ = w'(l),
    // or at the exact level by ψ = asin(w'(l)) (docs/theory.md §19).
    const S ts = dot(lm.tip_slope(), d, m);
    S turn = S(1.0);
    if (exact && m > 0) {
      const double sv = real_value(ts);
      if (!(std::abs(sv) < 1.0)) throw SlopeError(i, sv, lm.length());
      turn = 1.0 / sqrt(1.0 - ts * ts);
    }
    for (int j = 0; j < m; ++j) {
      const int k = k0 + j;
      res.omega[k] = lm.tip_slope()[j] * turn;
      res.translation[k] = S(lm.tip_value()[j]) * normal;
      if (stiff) res.translation[k] = res.translation[k] + (-g[j]) * tangent;
      res.center[k] = r_next;
    }
    alpha += (exact && m > 0) ? asin(ts) : ts;
    r = r_next;
  }
  res.tip.r = r;
  res.tip.alpha = alpha;
}

template <class S, class P>
void position_kinematics(const Arm& arm, const ArmParameters<P>& par, PassResult<S>& res, const S* q) {
  switch (uniform_mode_count(arm)) {
    case 1: return position_kinematics_n<1>(arm, par, res, q);
    case 2: return position_kinematics_n<2>(arm, par, res, q);
    case 3: return position_kinematics_n<3>(arm, par, res, q);
    case 4: return position_kinematics_n<4>(arm, par, res, q);
    default: return position_kinematics_n<0>(arm, par, res, q);
  }
}

}  // namespace flexarm::detail
