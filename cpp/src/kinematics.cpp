#include "flexarm/kinematics.hpp"

#include "flexarm/dynamics.hpp"
#include "flexarm/validation.hpp"
#include "flexarm/workspace.hpp"
#include "kinematics_pass.hpp"

namespace flexarm {

void unchecked::position_kinematics(const Arm& arm, Workspace& ws, const VectorRef& q) {
  detail::position_kinematics(arm, arm.parameters(), ws.pass(), q.data());
}

namespace {

inline Eigen::Vector2d perp(const Eigen::Vector2d& v) { return {-v.y(), v.x()}; }
inline Eigen::Vector2d vec(const detail::V2<double>& v) { return {v.x, v.y}; }
inline Eigen::Matrix2d rotation(const detail::PassFrame<double>& f) {
  Eigen::Matrix2d R;
  R << f.c, -f.s, f.s, f.c;
  return R;
}

void check_link(const Arm& arm, int link) {
  if (link < 0 || link >= arm.n_links())
    invalid("link", std::to_string(link), "a link index from 0 to " + std::to_string(arm.n_links() - 1));
}

void check_x(const Arm& arm, int link, double x) {
  const double l = arm.link(link).length;
  if (!std::isfinite(x) || x < -1e-12 * l || x > l * (1.0 + 1e-12))
    invalid("x", detail::format_value(x),
            "a distance along link " + std::to_string(link) + " from 0 to its length " + detail::format_value(l));
}

// Axial coordinate of the point at x in its link's frame: x in the linear
// model, x − ½ δᵀH(x)δ with geometric stiffening (docs/theory.md §8).
double axial(const Arm& arm, int link, const VectorRef& delta, double x) {
  if (!arm.geometric_stiffening() || delta.size() == 0) return x;
  return x - 0.5 * delta.dot(arm.modes(link).shortening_matrix(x) * delta);
}

Workspace positions(const Arm& arm, const VectorRef& q) {
  require_vector("q", q, arm.dof());
  Workspace ws(arm);
  unchecked::position_kinematics(arm, ws, q);
  return ws;
}

}  // namespace

Eigen::VectorXd link_angles(const Arm& arm, const VectorRef& q) {
  Workspace ws = positions(arm, q);
  Eigen::VectorXd a(arm.n_links());
  for (int i = 0; i < arm.n_links(); ++i) a[i] = ws.pass().links[i].alpha;
  return a;
}

Eigen::Matrix2Xd joint_positions(const Arm& arm, const VectorRef& q) {
  Workspace ws = positions(arm, q);
  Eigen::Matrix2Xd p(2, arm.n_links() + 1);
  for (int i = 0; i < arm.n_links(); ++i) p.col(i) = vec(ws.pass().links[i].r);
  p.col(arm.n_links()) = vec(ws.pass().tip.r);
  return p;
}

Eigen::Matrix2Xd point_positions(const Arm& arm, const VectorRef& q, int link, const VectorRef& x) {
  check_link(arm, link);
  for (Eigen::Index k = 0; k < x.size(); ++k) check_x(arm, link, x[k]);
  Workspace ws = positions(arm, q);
  const LinkModes& lm = arm.modes(link);
  const auto delta = q.segment(arm.mode_index(link), lm.count());
  const Eigen::Vector2d r = vec(ws.pass().links[link].r);
  const Eigen::Matrix2d R = rotation(ws.pass().links[link]);
  Eigen::Matrix2Xd p(2, x.size());
  Eigen::VectorXd phi(lm.count());
  for (Eigen::Index k = 0; k < x.size(); ++k) {
    lm.shapes_at(x[k], 0, phi);
    p.col(k) = r + R * Eigen::Vector2d(axial(arm, link, delta, x[k]), phi.dot(delta));
  }
  return p;
}

Eigen::Vector2d end_effector(const Arm& arm, const VectorRef& q) { return vec(positions(arm, q).pass().tip.r); }

double tip_deflection(const Arm& arm, const VectorRef& q, int link) {
  check_link(arm, link);
  require_vector("q", q, arm.dof());
  const LinkModes& lm = arm.modes(link);
  return lm.tip_value().dot(q.segment(arm.mode_index(link), lm.count()));
}

Eigen::Matrix2Xd point_jacobian(const Arm& arm, const VectorRef& q, int link, double x) {
  check_link(arm, link);
  check_x(arm, link, x);
  Workspace ws = positions(arm, q);
  const LinkModes& lm = arm.modes(link);
  const Eigen::Matrix2d R = rotation(ws.pass().links[link]);
  Eigen::VectorXd phi(lm.count());
  lm.shapes_at(x, 0, phi);
  const auto delta = q.segment(arm.mode_index(link), lm.count());
  const Eigen::Vector2d p = vec(ws.pass().links[link].r) + R * Eigen::Vector2d(axial(arm, link, delta, x), phi.dot(delta));
  auto twist = [&](int a) -> Eigen::Vector2d {
    return vec(ws.pass().translation[a]) + ws.pass().omega[a] * perp(p - vec(ws.pass().center[a]));
  };
  Eigen::Matrix2Xd J = Eigen::Matrix2Xd::Zero(2, arm.dof());
  // Every coordinate before link `link`'s own modes moves p rigidly.
  for (int a = 0; a <= link; ++a) J.col(a) = twist(a);
  for (int c = 0; c < link; ++c)
    for (int j = 0; j < arm.mode_count(c); ++j) {
      const int a = arm.mode_index(c) + j;
      J.col(a) = twist(a);
    }
  // Own modes: ∂p/∂δ_j = R[−(H(x)δ)_j, φ_j(x)] (the first entry only with stiffening).
  Eigen::VectorXd g = Eigen::VectorXd::Zero(lm.count());
  if (arm.geometric_stiffening() && lm.count() > 0) g = lm.shortening_matrix(x) * delta;
  for (int j = 0; j < lm.count(); ++j) J.col(arm.mode_index(link) + j) = phi[j] * R.col(1) - g[j] * R.col(0);
  return J;
}

namespace {

// Frames, velocities and accelerations of every link for (q, q̇, q̈).
Workspace motion_state(const Arm& arm, const VectorRef& q, const VectorRef& qd, const VectorRef& qdd, int link) {
  check_link(arm, link);
  require_vector("q", q, arm.dof());
  require_vector("qd", qd, arm.dof());
  require_vector("qdd", qdd, arm.dof());
  Workspace ws(arm);
  Eigen::VectorXd scratch(arm.dof());
  unchecked::inertial_forces(arm, ws, q, qd, qdd, false, scratch);
  return ws;
}

// Motion of the point u = [x, y] of a link frame moving in it with u̇, ü:
// p = r + R u, ṗ = ṙ + R(α̇ S u + u̇), p̈ = r̈ + R(α̈ S u − α̇² u + 2α̇ S u̇ + ü),
// S u = [−y, x]. In the linear model only y moves (x fixed).
PointMotion motion_in_frame(const detail::PassFrame<double>& st, const Eigen::Vector2d& u, const Eigen::Vector2d& ud,
                            const Eigen::Vector2d& udd) {
  const double a1 = st.alpha_dot, a2 = st.alpha_ddot;
  const Eigen::Matrix2d R = rotation(st);
  PointMotion out;
  out.position = vec(st.r) + R * u;
  out.velocity = vec(st.v) + R * Eigen::Vector2d(-a1 * u.y() + ud.x(), a1 * u.x() + ud.y());
  out.acceleration = vec(st.a) + R * Eigen::Vector2d(-a2 * u.y() - a1 * a1 * u.x() - 2.0 * a1 * ud.y() + udd.x(),
                                                     a2 * u.x() - a1 * a1 * u.y() + 2.0 * a1 * ud.x() + udd.y());
  return out;
}

}  // namespace

PointMotion point_motion(const Arm& arm, const VectorRef& q, const VectorRef& qd, const VectorRef& qdd,
                         int link, double x) {
  check_link(arm, link);
  check_x(arm, link, x);
  Workspace ws = motion_state(arm, q, qd, qdd, link);
  const LinkModes& lm = arm.modes(link);
  const int k0 = arm.mode_index(link), m = lm.count();
  Eigen::VectorXd phi(m);
  lm.shapes_at(x, 0, phi);
  const auto d = q.segment(k0, m), dd = qd.segment(k0, m), ddd = qdd.segment(k0, m);
  Eigen::Vector2d u(x, phi.dot(d)), ud(0.0, phi.dot(dd)), udd(0.0, phi.dot(ddd));
  if (arm.geometric_stiffening() && m > 0) {
    // s = ½δᵀHδ, ṡ = δᵀHδ̇, s̈ = δ̇ᵀHδ̇ + δᵀHδ̈ (docs/theory.md §8)
    const Eigen::MatrixXd H = lm.shortening_matrix(x);
    const Eigen::VectorXd g = H * d;
    u.x() -= 0.5 * g.dot(d);
    ud.x() = -g.dot(dd);
    udd.x() = -(dd.dot(H * dd) + g.dot(ddd));
  }
  return motion_in_frame(ws.pass().links[link], u, ud, udd);
}

PointMotion link_center_of_mass_motion(const Arm& arm, const VectorRef& q, const VectorRef& qd,
                                       const VectorRef& qdd, int link) {
  Workspace ws = motion_state(arm, q, qd, qdd, link);
  const LinkModes& lm = arm.modes(link);
  const auto& st = ws.pass().links[link];
  // Centre of mass [l/2 − ∫ρs/m, cᵀδ/m] of the deformed link in its frame
  // (∫ρs and its rates are zero in the linear model).
  const double mass = arm.parameters().density_scale(link) * (lm.mass_per_length() * lm.length());
  return motion_in_frame(st, Eigen::Vector2d(0.5 * lm.length() - st.sx / mass, st.cw / mass),
                         Eigen::Vector2d(-st.sxd / mass, st.cwd / mass), Eigen::Vector2d(-st.sxdd / mass, st.cwdd / mass));
}

}  // namespace flexarm
