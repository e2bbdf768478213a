// Equations of motion of docs/theory.md §4; the method is described in dynamics.hpp.
//
// Notation per link i: frame angle α_i, rotation R_i = R(α_i), joint r_i,
// normal n_i = R_i e_y; modal integrals c_j = ∫ρφ_j, d_j = ∫ρxφ_j,
// Mφ = ∫ρφφᵀ, S1 = ρl²/2, I0 = ρl³/3; cw = cᵀδ, w(l) = φ(l)ᵀδ.
// A point of link i is p = r_i + R_i u with u = [x, w(x)]; S is the rotation
// by +90°, so that d/dt R = α̇ S R.
#include "flexarm/dynamics.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "flexarm/validation.hpp"
#include "recursive_pass.hpp"

namespace flexarm {
namespace {

inline Eigen::Vector2d perp(const Eigen::Vector2d& v) { return {-v.y(), v.x()}; }  // S v
inline double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }
inline Eigen::Matrix2d rotation(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Eigen::Matrix2d R;
  R << c, -s, s, c;
  return R;
}

// xᵀ A x without a temporary.
inline double quad_form(const Eigen::MatrixXd& A, const VectorRef& x) {
  double v = 0.0;
  for (Eigen::Index j = 0; j < x.size(); ++j) {
    double row = 0.0;
    for (Eigen::Index k = 0; k < x.size(); ++k) row += A(j, k) * x[k];
    v += x[j] * row;
  }
  return v;
}

}  // namespace

namespace unchecked {

// ∂U_c/∂δ of every link into out (zero on the joint rows), exact level.
void add_curvature_forces(const Arm& arm, const VectorRef& q, Eigen::Ref<Eigen::VectorXd> out) {
  out.setZero();
  int Q = 0;
  for (int i = 0; i < arm.n_links(); ++i) Q = std::max(Q, arm.curvature(i).points());
  // Per-thread scratch of the vectorised quadrature (no allocation once it fits).
  thread_local Eigen::VectorXd scratch;
  if (scratch.size() < 4 * Q) scratch.resize(4 * Q);
  for (int i = 0; i < arm.n_links(); ++i) {
    const int m = arm.mode_count(i), k0 = arm.mode_index(i);
    if (m > 0) arm.curvature(i).add_correction_force(q.segment(k0, m), i, out.segment(k0, m), scratch);
  }
}

double curvature_energy(const Arm& arm, const VectorRef& q) {
  double e = 0.0;
  for (int i = 0; i < arm.n_links(); ++i) {
    const int m = arm.mode_count(i);
    if (m > 0) e += arm.curvature(i).correction_energy(q.segment(arm.mode_index(i), m), i);
  }
  return e;
}

void add_stiffness_force(const Arm& arm, Workspace& ws, const VectorRef& q, Eigen::Ref<Eigen::VectorXd> out) {
  out += arm.stiffness_diagonal().cwiseProduct(q);
  if (!arm.exact_geometry()) return;
  add_curvature_forces(arm, q, ws.curvature_force);
  out += ws.curvature_force;
}

void add_tangent_stiffness(const Arm& arm, const VectorRef& q, Eigen::Ref<Eigen::MatrixXd> S) {
  S.diagonal() += arm.stiffness_diagonal();
  if (!arm.exact_geometry()) return;
  for (int i = 0; i < arm.n_links(); ++i) {
    const int m = arm.mode_count(i), k0 = arm.mode_index(i);
    if (m > 0) arm.curvature(i).add_correction_hessian(q.segment(k0, m), i, S.block(k0, k0, m, m));
  }
}

// Positions and the rigid-motion twists of every coordinate (for M).
void position_kinematics(const Arm& arm, Workspace& ws, const VectorRef& q) {
  const int n = arm.n_links();
  double alpha = 0.0;
  Eigen::Vector2d r = Eigen::Vector2d::Zero();
  for (int i = 0; i < n; ++i) {
    const LinkModes& lm = arm.modes(i);
    const int m = lm.count(), k0 = arm.mode_index(i);
    auto& st = ws.links[i];
    alpha += q[i];
    st.alpha = alpha;
    st.R = rotation(alpha);
    st.r = r;
    // θ_i rotates everything beyond joint i about r_i.
    ws.omega[i] = 1.0;
    ws.translation.col(i).setZero();
    ws.center.col(i) = r;
    const auto delta = q.segment(k0, m);
    st.cw = lm.mass_integral().dot(delta);
    st.wl = lm.tip_value().dot(delta);
    const Eigen::Vector2d normal = st.R.col(1);
    if (arm.geometric_stiffening() && m > 0) {
      // The tip shortens by s(l) = ½ δᵀH(l)δ (docs/theory.md §8): δ_ij moves
      // joint i+1 by R_i [−(H(l)δ)_j, φ_j(l)] and turns it by φ_j'(l).
      auto g = ws.shortening_gradient.segment(k0, m);
      g.noalias() = lm.tip_shortening() * delta;
      st.sl = 0.5 * g.dot(delta);
      st.sx = 0.5 * quad_form(lm.shortening_mass(), delta);
      const Eigen::Vector2d r_next = r + st.R * Eigen::Vector2d(lm.length() - st.sl, st.wl);
      const Eigen::Vector2d tangent = st.R.col(0);
      // Exact level (docs/theory.md §19): the tip turns by ψ = asin(s), s = w'(l).
      const double s = lm.tip_slope().dot(delta);
      double turn = 1.0;
      if (arm.exact_geometry()) {
        if (!(std::abs(s) < 1.0)) throw SlopeError(i, s, lm.length());
        turn = 1.0 / std::sqrt(1.0 - s * s);
      }
      for (int j = 0; j < m; ++j) {
        ws.omega[k0 + j] = lm.tip_slope()[j] * turn;
        ws.translation.col(k0 + j) = lm.tip_value()[j] * normal - g[j] * tangent;
        ws.center.col(k0 + j) = r_next;
      }
      alpha += arm.exact_geometry() ? std::asin(s) : s;
      r = r_next;
      continue;
    }
    const Eigen::Vector2d r_next = r + st.R * Eigen::Vector2d(lm.length(), st.wl);
    // δ_ij translates everything beyond joint i+1 by R_i [0, φ_j(l)] and
    // turns it by φ_j'(l) about r_{i+1}.
    for (int j = 0; j < m; ++j) {
      const double w = lm.tip_slope()[j];
      ws.omega[k0 + j] = w;
      ws.translation.col(k0 + j) = lm.tip_value()[j] * normal;
      ws.center.col(k0 + j) = r_next;
    }
    alpha += lm.tip_slope().dot(delta);
    r = r_next;
  }
  ws.tip = r;
  ws.tip_alpha = alpha;
}
}  // namespace unchecked

namespace {
// Solves M x = b in place for the small symmetric positive-definite M
// (M is overwritten by its Cholesky factor in the lower triangle). Plain
// loops: for the N of an arm (6 to a few dozen) this is several times
// faster than a general blocked factorisation.
void cholesky_solve_in_place(Eigen::MatrixXd& M, Eigen::VectorXd& b) {
  const Eigen::Index N = M.rows();
  for (Eigen::Index j = 0; j < N; ++j) {
    double d = M(j, j);
    for (Eigen::Index k = 0; k < j; ++k) d -= M(j, k) * M(j, k);
    if (!(d > 0.0))
      throw std::domain_error("the mass matrix is not positive definite at this state (pivot " +
                              std::to_string(j) + " = " + std::to_string(d) +
                              "): check the arm parameters and that the state is finite");
    const double ljj = std::sqrt(d);
    M(j, j) = ljj;
    for (Eigen::Index i = j + 1; i < N; ++i) {
      double v = M(i, j);
      for (Eigen::Index k = 0; k < j; ++k) v -= M(i, k) * M(j, k);
      M(i, j) = v / ljj;
    }
  }
  for (Eigen::Index i = 0; i < N; ++i) {
    double v = b[i];
    for (Eigen::Index k = 0; k < i; ++k) v -= M(i, k) * b[k];
    b[i] = v / M(i, i);
  }
  for (Eigen::Index i = N - 1; i >= 0; --i) {
    double v = b[i];
    for (Eigen::Index k = i + 1; k < N; ++k) v -= M(k, i) * b[k];
    b[i] = v / M(i, i);
  }
}

// Planar rigid-body inertia about a reference point o (a joint): mass, first
// moment Σ m (p − o), second moment Σ (m |p − o|² + J).
struct Inertia {
  double m = 0.0;
  Eigen::Vector2d h = Eigen::Vector2d::Zero();
  double I = 0.0;
  // Moves the reference point by −d (from o to o − d).
  void shift(const Eigen::Vector2d& d) {
    I += 2.0 * d.dot(h) + m * d.squaredNorm();
    h += m * d;
  }
};

// Own-link terms of a bent, shortening link for M (docs/theory.md §8), into
// ws: stiff_a = ∫ρ (Hδ) dx = Cδ, stiff_b_j = ∫ρ [(Hδ)_j w − φ_j s] dx (the
// moment arm of mode j's axial motion), stiff_gram = ∫ρ (Hδ)(Hδ)ᵀ dx.
// Returns (δᵀEδ, δᵀQδ) = (2∫ρ x s dx, 4∫ρ s² dx).
template <int Fixed>
std::pair<double, double> stiff_mass_terms_n(const LinkModes& lm, const VectorRef& delta, Workspace& ws) {
  const int m = Fixed > 0 ? Fixed : lm.count();
  const auto& T3 = lm.shortening_coupling();
  auto Cd = ws.stiff_a.head(m);
  auto arm_b = ws.stiff_b.head(m);
  auto gram = ws.stiff_gram.topLeftCorner(m, m);
  const Eigen::MatrixXd& W = lm.shortening_inertia();
  const Eigen::MatrixXi& pairs = lm.pair_index();
  Cd.noalias() = lm.shortening_mass() * delta;
  for (int j = 0; j < m; ++j) {
    double bd = 0.0, pj = 0.0;
    for (int l = 0; l < m; ++l)
      for (int k = 0; k < m; ++k) {
        bd += T3(l, j * m + k) * delta[l] * delta[k];
        pj += T3(j, l * m + k) * delta[l] * delta[k];
      }
    arm_b[j] = bd - 0.5 * pj;
  }
  for (int i = 0; i < m; ++i)
    for (int j = i; j < m; ++j) {
      double v = 0.0;
      for (int r = 0; r < m; ++r)
        for (int t = 0; t < m; ++t) v += W(pairs(i, r), pairs(j, t)) * delta[r] * delta[t];
      gram(i, j) = gram(j, i) = v;
    }
  const double eE = quad_form(lm.shortening_first_moment(), delta);
  double qQ = 0.0;
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j) qQ += delta[i] * gram(i, j) * delta[j];
  return {eE, qQ};
}

// The usual 1–4 modes with compile-time loop bounds.
std::pair<double, double> stiff_mass_terms(const LinkModes& lm, const VectorRef& delta, Workspace& ws) {
  switch (lm.count()) {
    case 1: return stiff_mass_terms_n<1>(lm, delta, ws);
    case 2: return stiff_mass_terms_n<2>(lm, delta, ws);
    case 3: return stiff_mass_terms_n<3>(lm, delta, ws);
    case 4: return stiff_mass_terms_n<4>(lm, delta, ws);
    default: return stiff_mass_terms_n<0>(lm, delta, ws);
  }
}

}  // namespace

namespace unchecked {

void mass_matrix(const Arm& arm, Workspace& ws, const VectorRef& q, Eigen::Ref<Eigen::MatrixXd> M) {
  position_kinematics(arm, ws, q);
  const int n = arm.n_links();
  // Velocity at point p of the twist of coordinate a.
  auto twist_velocity = [&](int a, const Eigen::Vector2d& p) -> Eigen::Vector2d {
    return ws.translation.col(a) + ws.omega[a] * perp(p - ws.center.col(a));
  };
  // Composite inertia of everything beyond joint b+1 about r_{b+1}; starts
  // as the payload about the tip.
  Inertia composite;
  composite.m = arm.payload().mass;
  composite.I = arm.payload().inertia;
  for (int b = n - 1; b >= 0; --b) {
    const LinkModes& lm = arm.modes(b);
    const auto& st = ws.links[b];
    const int m = lm.count(), k0 = arm.mode_index(b);
    const double rho = lm.mass_per_length(), l = lm.length();
    const auto delta = q.segment(k0, m);
    const Eigen::Vector2d r_next = (b + 1 < n) ? ws.links[b + 1].r : ws.tip;

    // Every coordinate before link b's modes: θ_0..θ_b and the modes of links < b.
    auto for_each_proximal = [&](auto&& f) {
      for (int a = 0; a <= b; ++a) f(a);
      for (int c = 0; c < b; ++c)
        for (int i = 0; i < arm.mode_count(c); ++i) f(arm.mode_index(c) + i);
    };

    // Twist velocities at joints b and b+1, once per link.
    for_each_proximal([&](int a) { ws.velocity_at_joint.col(a) = twist_velocity(a, st.r); });
    const bool stiff = arm.geometric_stiffening() && m > 0;
    std::pair<double, double> shortening{0.0, 0.0};
    if (stiff) shortening = stiff_mass_terms(lm, delta, ws);
    if (m > 0) {
      for_each_proximal([&](int a) { ws.velocity_at.col(a) = twist_velocity(a, r_next); });
      const Eigen::Vector2d normal = st.R.col(1);
      const Eigen::Vector2d Sh = perp(composite.h);
      for (int j = 0; j < m; ++j) {
        const int k = k0 + j;
        // δ_bj turns about r_{b+1} itself: its velocity there is the translation.
        const Eigen::Vector2d vk = ws.translation.col(k);
        const double wk = ws.omega[k];
        // Momentum (linear P, angular L about r_{b+1}) of C_{b+1} under the twist of δ_bj.
        const Eigen::Vector2d P = composite.m * vk + wk * Sh;
        const double L = vk.dot(Sh) + wk * composite.I;
        const double cj = lm.mass_integral()[j], dj = lm.first_moment_integral()[j];
        for_each_proximal([&](int a) {
          const double wa = ws.omega[a];
          // ∫ρ φ_j n_b·(velocity of twist a at p) = c_j n_b·v_a(r_b) + ω_a d_j.
          double own = cj * normal.dot(ws.velocity_at_joint.col(a)) + wa * dj;
          // Shortening: the axial motion −(H(x)δ)_j along the tangent.
          if (stiff) own += -ws.stiff_a[j] * st.R.col(0).dot(ws.velocity_at_joint.col(a)) + wa * ws.stiff_b[j];
          const double value = own + ws.velocity_at.col(a).dot(P) + wa * L;
          M(a, k) = value;
          M(k, a) = value;
        });
        for (int i = 0; i <= j; ++i) {
          const int a = k0 + i;
          double value = lm.beam_mass_matrix()(i, j) + ws.translation.col(a).dot(P) + ws.omega[a] * L;
          if (stiff) value += ws.stiff_gram(i, j);
          M(a, k) = value;
          M(k, a) = value;
        }
      }
    }

    // Composite beyond joint b about r_b: C_{b+1} moved from r_{b+1} to r_b,
    // link b (deformed) and hub b.
    if (stiff) {
      // Shortened link: ∫ρu = [S1 − ∫ρs, cᵀδ], ∫ρ|u|² gains −2∫ρxs + ∫ρs².
      composite.shift(st.R * Eigen::Vector2d(l - st.sl, st.wl));
      composite.m += rho * l + arm.hub(b).mass;
      composite.h += st.R * Eigen::Vector2d(0.5 * rho * l * l - st.sx, st.cw);
      composite.I += rho * l * l * l / 3.0 + delta.dot(lm.beam_mass_matrix() * delta) - shortening.first +
                     0.25 * shortening.second + arm.hub(b).inertia;
    } else {
      composite.shift(st.R * Eigen::Vector2d(l, st.wl));  // r_{b+1} − r_b
      composite.m += rho * l + arm.hub(b).mass;
      composite.h += st.R * Eigen::Vector2d(0.5 * rho * l * l, st.cw);
      composite.I += rho * l * l * l / 3.0 + delta.dot(lm.beam_mass_matrix() * delta) + arm.hub(b).inertia;
    }

    // Joint column θ_b: a pure rotation about r_b, so at r_b P = S h, L = I.
    const Eigen::Vector2d P = perp(composite.h);
    const double L = composite.I;
    for_each_proximal([&](int a) {
      const double value = ws.velocity_at_joint.col(a).dot(P) + ws.omega[a] * L;
      M(a, b) = value;
      M(b, a) = value;
    });
  }
}

namespace {
// The recursive pass; frames_ready: ws.links[i].R already holds R(α_i) for
// this q (set by position_kinematics), so the trigonometry is not repeated.
void stiffened_inertial_forces(const Arm& arm, Workspace& ws, const VectorRef& q, const VectorRef& qd,
                               const VectorRef& qdd, bool with_gravity, bool frames_ready,
                               Eigen::Ref<Eigen::VectorXd> out);

void inertial_forces_impl(const Arm& arm, Workspace& ws, const VectorRef& q, const VectorRef& qd,
                          const VectorRef& qdd, bool with_gravity, bool frames_ready,
                          Eigen::Ref<Eigen::VectorXd> out) {
  if (arm.geometric_stiffening())
    return stiffened_inertial_forces(arm, ws, q, qd, qdd, with_gravity, frames_ready, out);
  const int n = arm.n_links();
  // Forward pass: frames, joint velocities and accelerations (docs/theory.md §3).
  double alpha = 0.0, ad = 0.0, add = 0.0;
  Eigen::Vector2d r = Eigen::Vector2d::Zero(), v = Eigen::Vector2d::Zero();
  // A uniform gravity field is the same as accelerating the base by −g.
  Eigen::Vector2d A = with_gravity ? Eigen::Vector2d(-arm.gravity()) : Eigen::Vector2d::Zero();
  for (int i = 0; i < n; ++i) {
    const LinkModes& lm = arm.modes(i);
    const int m = lm.count(), k0 = arm.mode_index(i);
    auto& st = ws.links[i];
    alpha += q[i];
    ad += qd[i];
    add += qdd[i];
    st.alpha = alpha;
    st.alpha_dot = ad;
    st.alpha_ddot = add;
    if (!frames_ready) st.R = rotation(alpha);
    st.r = r;
    st.vel = v;
    st.acc = A;
    const auto delta = q.segment(k0, m), delta_d = qd.segment(k0, m), delta_dd = qdd.segment(k0, m);
    st.cw = lm.mass_integral().dot(delta);
    st.cwd = lm.mass_integral().dot(delta_d);
    st.cwdd = lm.mass_integral().dot(delta_dd);
    st.wl = lm.tip_value().dot(delta);
    st.wld = lm.tip_value().dot(delta_d);
    st.wldd = lm.tip_value().dot(delta_dd);
    const double l = lm.length();
    // p̈ = r̈_i + R_i(α̈[−w, x] − α̇²[x, w] − 2α̇[ẇ, 0] + [0, ẅ]) at x = l.
    r += st.R * Eigen::Vector2d(l, st.wl);
    v += st.R * Eigen::Vector2d(-ad * st.wl, ad * l + st.wld);
    A += st.R * Eigen::Vector2d(-add * st.wl - ad * ad * l - 2.0 * ad * st.wld,
                                add * l - ad * ad * st.wl + st.wldd);
    alpha += lm.tip_slope().dot(delta);
    ad += lm.tip_slope().dot(delta_d);
    add += lm.tip_slope().dot(delta_dd);
  }
  ws.tip = r;
  ws.tip_vel = v;
  ws.tip_acc = A;
  ws.tip_alpha = alpha;
  ws.tip_alpha_dot = ad;
  ws.tip_alpha_ddot = add;

  // Backward pass: resultant inertial force F of everything beyond each
  // joint and its moment N about that joint; generalised forces by Kane's
  // form Q_k = Σ ∫ρ (∂p/∂q_k)·p̈ + Σ J α̈ ∂α/∂q_k. Moments are taken about
  // the joints (not the world origin) so that nothing large cancels.
  const Payload& payload = arm.payload();
  Eigen::Vector2d F = payload.mass * ws.tip_acc;
  double N = payload.inertia * ws.tip_alpha_ddot;  // about the tip
  for (int i = n - 1; i >= 0; --i) {
    const LinkModes& lm = arm.modes(i);
    auto& st = ws.links[i];
    const int m = lm.count(), k0 = arm.mode_index(i);
    const double rho = lm.mass_per_length(), l = lm.length();
    const double mass = rho * l, S1 = 0.5 * rho * l * l, I0 = rho * l * l * l / 3.0;
    const double a1 = st.alpha_dot, a2 = st.alpha_ddot;
    const auto delta = q.segment(k0, m), delta_d = qd.segment(k0, m), delta_dd = qdd.segment(k0, m);

    if (m > 0) {
      const Eigen::Vector2d normal = st.R.col(1);
      const double n_acc = normal.dot(st.acc);  // (R_iᵀ r̈_i)_y
      const double n_force = normal.dot(F);     // n_i·F beyond joint i+1
      auto Md = ws.modal_tmp.head(m);
      Md.noalias() = lm.beam_mass_matrix() * (delta_dd - a1 * a1 * delta);
      // N is the moment about joint i+1 here.
      for (int j = 0; j < m; ++j)
        out[k0 + j] = lm.mass_integral()[j] * n_acc + a2 * lm.first_moment_integral()[j] + Md[j] +
                      lm.tip_value()[j] * n_force + lm.tip_slope()[j] * N;
    }

    // Link i itself, its force and its moment about r_i.
    const Eigen::Vector2d first = st.R * Eigen::Vector2d(S1, st.cw);  // ∫ρ R_i u
    const Eigen::Vector2d F_link =
        mass * st.acc + st.R * Eigen::Vector2d(-a2 * st.cw - a1 * a1 * S1 - 2.0 * a1 * st.cwd,
                                               a2 * S1 - a1 * a1 * st.cw + st.cwdd);
    double modal_inertia = 0.0, modal_coupling = 0.0;
    if (m > 0) {
      auto Md = ws.modal_tmp.head(m);
      Md.noalias() = lm.beam_mass_matrix() * delta;
      modal_inertia = delta.dot(Md);     // ∫ρw²
      modal_coupling = delta_d.dot(Md);  // ∫ρwẇ
    }
    const double N_link = cross(first, st.acc) + a2 * (I0 + modal_inertia) + 2.0 * a1 * modal_coupling +
                          lm.first_moment_integral().dot(delta_dd);
    // Move the moment of the distal part from r_{i+1} to r_i, add link i.
    N += cross(st.R * Eigen::Vector2d(l, st.wl), F) + N_link;
    F += F_link;
    st.force = F;  // beyond joint i, hub i's mass excluded
    const Hub& hub = arm.hub(i);
    F += hub.mass * st.acc;  // at r_i: no moment about r_i
    N += hub.inertia * a2;
    st.moment = N;
    out[i] = N;
  }
}

// The stiffened model through the generic pass (recursive_pass.hpp); the
// frames and forces are copied into ws.links for the callers that read them.
void stiffened_inertial_forces(const Arm& arm, Workspace& ws, const VectorRef& q, const VectorRef& qd,
                               const VectorRef& qdd, bool with_gravity, bool frames_ready,
                               Eigen::Ref<Eigen::VectorXd> out) {
  // VectorRef has unit inner stride, so the inputs are contiguous. The output
  // goes through ws.pass_out, since callers may pass workspace vectors as
  // inputs and outputs of one call.
  auto& res = ws.stiff_pass;
  if (frames_ready)  // the frames of position_kinematics at this q: no trigonometry again
    for (int i = 0; i < arm.n_links(); ++i) {
      res.links[i].c = ws.links[i].R(0, 0);
      res.links[i].s = ws.links[i].R(1, 0);
    }
  detail::recursive_pass(arm, res, q.data(), qd.data(), qdd.data(), with_gravity, ws.pass_out.data(), frames_ready);
  out = ws.pass_out;
  // forward_dynamics (the only caller with frames_ready) reads nothing else.
  if (frames_ready) return;
  for (int i = 0; i < arm.n_links(); ++i) {
    const auto& f = res.links[i];
    auto& st = ws.links[i];
    st.alpha = f.alpha;
    st.alpha_dot = f.alpha_dot;
    st.alpha_ddot = f.alpha_ddot;
    st.R << f.c, -f.s, f.s, f.c;
    st.r = {f.r.x, f.r.y};
    st.vel = {f.v.x, f.v.y};
    st.acc = {f.a.x, f.a.y};
    st.force = {f.force.x, f.force.y};
    st.moment = f.moment;
    st.cw = f.cw;
    st.cwd = f.cwd;
    st.cwdd = f.cwdd;
    st.wl = f.wl;
    st.wld = f.wld;
    st.wldd = f.wldd;
    st.sl = f.sl;
    st.sld = f.sld;
    st.sldd = f.sldd;
    st.sx = f.sx;
    st.sxd = f.sxd;
    st.sxdd = f.sxdd;
  }
  ws.tip = {res.tip.r.x, res.tip.r.y};
  ws.tip_vel = {res.tip.v.x, res.tip.v.y};
  ws.tip_acc = {res.tip.a.x, res.tip.a.y};
  ws.tip_alpha = res.tip.alpha;
  ws.tip_alpha_dot = res.tip.alpha_dot;
  ws.tip_alpha_ddot = res.tip.alpha_ddot;
}

}  // namespace

void inertial_forces(const Arm& arm, Workspace& ws, const VectorRef& q, const VectorRef& qd,
                     const VectorRef& qdd, bool with_gravity, Eigen::Ref<Eigen::VectorXd> out) {
  inertial_forces_impl(arm, ws, q, qd, qdd, with_gravity, false, out);
}

void forward_dynamics(const Arm& arm, Workspace& ws, const VectorRef& q, const VectorRef& qd,
                      const VectorRef& tau, Eigen::Ref<Eigen::VectorXd> qdd) {
  const int n = arm.n_links();
  unchecked::mass_matrix(arm, ws, q, ws.mass);
  ws.tmp.setZero();
  inertial_forces_impl(arm, ws, q, qd, ws.tmp, true, true, ws.bias);
  ws.rhs = -ws.bias - arm.stiffness_diagonal().cwiseProduct(q) - arm.damping_diagonal().cwiseProduct(qd);
  if (arm.exact_geometry()) {
    add_curvature_forces(arm, q, ws.curvature_force);
    ws.rhs -= ws.curvature_force;
  }
  ws.rhs.head(n) += tau;
  cholesky_solve_in_place(ws.mass, ws.rhs);
  qdd = ws.rhs;
}

Energy energy(const Arm& arm, Workspace& ws, const VectorRef& q, const VectorRef& qd) {
  unchecked::mass_matrix(arm, ws, q, ws.mass);
  Energy e;
  ws.tmp.noalias() = ws.mass * qd;
  e.kinetic = 0.5 * qd.dot(ws.tmp);
  double elastic = 0.5 * q.dot(arm.stiffness_diagonal().cwiseProduct(q));
  if (arm.exact_geometry()) elastic += curvature_energy(arm, q);
  // Gravity: U_g = −gᵀ(Σ ∫ρ p + Σ_{i≥1} m_h r_i + m_p p_n(l_n)); frames from mass_matrix's pass.
  Eigen::Vector2d first = arm.payload().mass * ws.tip;
  for (int i = 0; i < arm.n_links(); ++i) {
    const LinkModes& lm = arm.modes(i);
    const auto& st = ws.links[i];
    const double rho = lm.mass_per_length(), l = lm.length();
    first += rho * l * st.r + st.R * Eigen::Vector2d(0.5 * rho * l * l - st.sx, st.cw) + arm.hub(i).mass * st.r;
  }
  e.potential = elastic - arm.gravity().dot(first);
  return e;
}

}  // namespace unchecked

namespace {
void check_state(const Arm& arm, const Workspace& ws, const VectorRef& q) {
  if (!ws.fits(arm))
    invalid("workspace", "a workspace for another arm (" + std::to_string(ws.dof()) + " coordinates)",
            "Workspace(arm) of this arm (" + std::to_string(arm.dof()) + " coordinates, the same modes per link)");
  require_vector("q", q, arm.dof());
}
}  // namespace

void mass_matrix(const Arm& arm, Workspace& ws, const VectorRef& q, Eigen::Ref<Eigen::MatrixXd> M) {
  check_state(arm, ws, q);
  if (M.rows() != arm.dof() || M.cols() != arm.dof())
    invalid("M", std::to_string(M.rows()) + "x" + std::to_string(M.cols()), "an N x N output, N = dof");
  unchecked::mass_matrix(arm, ws, q, M);
}

void coriolis_centrifugal(const Arm& arm, Workspace& ws, const VectorRef& q, const VectorRef& qd,
                          Eigen::Ref<Eigen::VectorXd> h) {
  check_state(arm, ws, q);
  require_vector("qd", qd, arm.dof());
  ws.tmp.setZero();
  unchecked::inertial_forces(arm, ws, q, qd, ws.tmp, false, h);
}

void gravity_forces(const Arm& arm, Workspace& ws, const VectorRef& q, Eigen::Ref<Eigen::VectorXd> G) {
  check_state(arm, ws, q);
  ws.tmp.setZero();
  unchecked::inertial_forces(arm, ws, q, ws.tmp, ws.tmp, true, G);
}

void inverse_dynamics(const Arm& arm, Workspace& ws, const VectorRef& q, const VectorRef& qd,
                      const VectorRef& qdd, Eigen::Ref<Eigen::VectorXd> force) {
  check_state(arm, ws, q);
  require_vector("qd", qd, arm.dof());
  require_vector("qdd", qdd, arm.dof());
  unchecked::inertial_forces(arm, ws, q, qd, qdd, true, force);
  force += arm.damping_diagonal().cwiseProduct(qd);
  unchecked::add_stiffness_force(arm, ws, q, force);
}

Eigen::VectorXd stiffness_force(const Arm& arm, const VectorRef& q) {
  require_vector("q", q, arm.dof());
  Workspace ws(arm);
  Eigen::VectorXd f = Eigen::VectorXd::Zero(arm.dof());
  unchecked::add_stiffness_force(arm, ws, q, f);
  return f;
}

Eigen::MatrixXd tangent_stiffness(const Arm& arm, const VectorRef& q) {
  require_vector("q", q, arm.dof());
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(arm.dof(), arm.dof());
  unchecked::add_tangent_stiffness(arm, q, K);
  return K;
}

void forward_dynamics(const Arm& arm, Workspace& ws, const VectorRef& q, const VectorRef& qd,
                      const VectorRef& tau, Eigen::Ref<Eigen::VectorXd> qdd) {
  check_state(arm, ws, q);
  require_vector("qd", qd, arm.dof());
  require_vector("tau", tau, arm.n_links());
  unchecked::forward_dynamics(arm, ws, q, qd, tau, qdd);
}

Energy energy(const Arm& arm, Workspace& ws, const VectorRef& q, const VectorRef& qd) {
  check_state(arm, ws, q);
  require_vector("qd", qd, arm.dof());
  return unchecked::energy(arm, ws, q, qd);
}

void joint_reaction_forces(const Arm& arm, Workspace& ws, const VectorRef& q, const VectorRef& qd,
                           const VectorRef& qdd, Eigen::Ref<Eigen::Matrix2Xd> forces) {
  check_state(arm, ws, q);
  require_vector("qd", qd, arm.dof());
  require_vector("qdd", qdd, arm.dof());
  unchecked::inertial_forces(arm, ws, q, qd, qdd, true, ws.rhs);
  for (int i = 0; i < arm.n_links(); ++i) forces.col(i) = ws.links[i].force;
}

Eigen::MatrixXd mass_matrix(const Arm& arm, const VectorRef& q) {
  Workspace ws(arm);
  Eigen::MatrixXd M(arm.dof(), arm.dof());
  mass_matrix(arm, ws, q, M);
  return M;
}

Eigen::VectorXd forward_dynamics(const Arm& arm, const VectorRef& q, const VectorRef& qd, const VectorRef& tau) {
  Workspace ws(arm);
  Eigen::VectorXd qdd(arm.dof());
  forward_dynamics(arm, ws, q, qd, tau, qdd);
  return qdd;
}

Eigen::VectorXd inverse_dynamics(const Arm& arm, const VectorRef& q, const VectorRef& qd, const VectorRef& qdd) {
  Workspace ws(arm);
  Eigen::VectorXd f(arm.dof());
  inverse_dynamics(arm, ws, q, qd, qdd, f);
  return f;
}

}  // namespace flexarm
