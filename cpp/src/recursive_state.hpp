// State of the generic recursive pass of the equations of motion, for any
// scalar type S (double, complex or dual numbers for exact derivatives):
// the frame, motion and resultant forces of every link (docs/theory.md §4, §8).
// Plain data, internal to the library (a Workspace holds one, opaquely).
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "flexarm/arm.hpp"
#include "flexarm/workspace.hpp"

namespace flexarm::detail {

template <class S>
struct V2 {
  S x, y;
};
template <class S>
inline V2<S> operator+(const V2<S>& a, const V2<S>& b) {
  return {a.x + b.x, a.y + b.y};
}
template <class S>
inline V2<S> operator*(const S& k, const V2<S>& a) {
  return {k * a.x, k * a.y};
}
template <class S>
inline S cross(const V2<S>& a, const V2<S>& b) {
  return a.x * b.y - a.y * b.x;
}

// Entries of the shortening coordinates of a link of m modes and shortening rank R
// (shortening_terms.hpp): a_r (R m), σ_r, ω_r (R each), Cδ, Eδ and H(l)δ (m each), Σσ_r², δᵀEδ.
inline int shortening_coordinate_count(int m, int R) { return R > 0 ? R * (m + 2) + 3 * m + 2 : 0; }

// Per-link results of the pass.
template <class S>
struct PassFrame {
  S alpha, alpha_dot, alpha_ddot, c, s;  // frame angle, rates, cos, sin
  V2<S> r, v, a;                          // joint position, velocity, acceleration (minus g)
  V2<S> force;                            // resultant of links >= i and hubs > i (world)
  S moment;                               // about joint i of everything beyond it (hub i included)
  S cw, cwd, cwdd;                        // ∫ρw and rates
  S wl, wld, wldd;                        // w(l) and rates
  S sl, sld, sldd;                        // shortening of the tip s(l) and rates (0: linear)
  S sx, sxd, sxdd;                        // ∫ρ s dx and rates (0: linear)
  S tip_turn;                             // ∂ψ/∂w'(l) of the tip rotation ψ: 1, or 1/√(1 − w'(l)²) (exact)
};

// Frames and motion of every link (the recursive pass, or position kinematics
// alone), the rigid-motion twists of every coordinate (position kinematics,
// for M and the Jacobians) and scratch space.
template <class S>
struct PassResult {
  std::vector<PassFrame<S>> links;
  PassFrame<S> tip;  // r, v, a of the end effector; alpha.. of the payload
  // Twists: coordinate k moves the material beyond it with angular rate
  // omega[k] about the point center[k] plus the translation translation[k]
  // (θ_i turns about joint i; δ_ij translates by R_i[−(H(l)δ)_j, φ_j(l)] and
  // turns by φ_j'(l) about joint i+1). Kept relative to the joints, not the
  // world origin, so that large tip slopes do not cancel against far positions.
  std::vector<S> omega;
  std::vector<V2<S>> translation, center;
  std::vector<V2<S>> velocity_at, velocity_at_joint;  // scratch of M: twist velocities at joints b+1, b
  std::vector<S> buffer;
  // The shortening coordinates of every link with factored stiffening terms
  // (shortening_terms.hpp, docs/theory.md §8.9) from entry shortening_at[i]; they
  // depend on q only, so the pass at the q of the frames (frames_ready) reuses
  // those of the mass matrix (or of an earlier pass). shortening_ready: they hold q.
  std::vector<S> shortening;
  std::vector<int> shortening_at;
  bool shortening_ready = false;
  // Arm::shape_id() of the arm the buffers were last sized for (0: none yet).
  std::uint64_t sized_for = 0;
  // Sizes the buffers for `arm` (a no-op when they already fit: no allocation
  // in the hot path); the check covers every link's mode count, not only N. For
  // the arm of the last call (its shape_id) it returns at once: nothing to check.
  void resize(const Arm& arm) {
    if (arm.shape_id() == sized_for) return;
    resize_for(arm);
    sized_for = arm.shape_id();
  }
  void resize_for(const Arm& arm) {
    int mmax = 0;
    for (int i = 0; i < arm.n_links(); ++i) mmax = std::max(mmax, arm.mode_count(i));
    const int pairs = mmax * (mmax + 1) / 2;
    std::size_t need = static_cast<std::size_t>(12 * mmax + 4 * pairs + 3 * mmax * mmax + 1);
    if (static_cast<int>(links.size()) != arm.n_links()) links.assign(arm.n_links(), PassFrame<S>{});
    if (arm.geometric_stiffening()) need += resize_shortening(arm);
    if (buffer.size() < need) buffer.assign(need, S(0.0));
    const std::size_t N = static_cast<std::size_t>(arm.dof());
    if (omega.size() != N) {
      const V2<S> zero{S(0.0), S(0.0)};
      omega.assign(N, S(0.0));
      for (auto* v : {&translation, &center, &velocity_at, &velocity_at_joint}) v->assign(N, zero);
    }
  }
  // The offsets of the shortening coordinates (sized to fit); returns the extra
  // scratch of the factored terms (docs/theory.md §8.9).
  std::size_t resize_shortening(const Arm& arm) {
    int extra = 0;
    if (shortening_at.size() != links.size() + 1) shortening_at.assign(links.size() + 1, 0);
    for (int i = 0; i < arm.n_links(); ++i) {
      const int R = arm.modes(i).shortening_rank();
      shortening_at[i + 1] = shortening_at[i] + shortening_coordinate_count(arm.mode_count(i), R);
      extra = std::max(extra, 8 * R);
    }
    if (shortening.size() < static_cast<std::size_t>(shortening_at.back()))
      shortening.assign(shortening_at.back(), S(0.0));
    return static_cast<std::size_t>(extra);
  }
};

}  // namespace flexarm::detail

namespace flexarm {
// The workspace's frames (workspace.hpp): the pass in double.
struct Workspace::Frames : detail::PassResult<double> {};
}  // namespace flexarm
