#include "flexarm/kinematics.hpp"

#include "flexarm/dynamics.hpp"
#include "flexarm/validation.hpp"
#include "flexarm/workspace.hpp"

namespace flexarm {
namespace {

inline Eigen::Vector2d perp(const Eigen::Vector2d& v) { return {-v.y(), v.x()}; }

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
  for (int i = 0; i < arm.n_links(); ++i) a[i] = ws.links[i].alpha;
  return a;
}

Eigen::Matrix2Xd joint_positions(const Arm& arm, const VectorRef& q) {
  Workspace ws = positions(arm, q);
  Eigen::Matrix2Xd p(2, arm.n_links() + 1);
  for (int i = 0; i < arm.n_links(); ++i) p.col(i) = ws.links[i].r;
  p.col(arm.n_links()) = ws.tip;
  return p;
}

Eigen::Matrix2Xd point_positions(const Arm& arm, const VectorRef& q, int link, const VectorRef& x) {
  check_link(arm, link);
  for (Eigen::Index k = 0; k < x.size(); ++k) check_x(arm, link, x[k]);
  Workspace ws = positions(arm, q);
  const LinkModes& lm = arm.modes(link);
  const auto delta = q.segment(arm.mode_index(link), lm.count());
  const auto& st = ws.links[link];
  Eigen::Matrix2Xd p(2, x.size());
  Eigen::VectorXd phi(lm.count());
  for (Eigen::Index k = 0; k < x.size(); ++k) {
    lm.shapes_at(x[k], 0, phi);
    p.col(k) = st.r + st.R * Eigen::Vector2d(x[k], phi.dot(delta));
  }
  return p;
}

Eigen::Vector2d end_effector(const Arm& arm, const VectorRef& q) { return positions(arm, q).tip; }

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
  const auto& st = ws.links[link];
  Eigen::VectorXd phi(lm.count());
  lm.shapes_at(x, 0, phi);
  const Eigen::Vector2d p = st.r + st.R * Eigen::Vector2d(x, phi.dot(q.segment(arm.mode_index(link), lm.count())));
  Eigen::Matrix2Xd J = Eigen::Matrix2Xd::Zero(2, arm.dof());
  // Every coordinate before link `link`'s own modes moves p rigidly.
  for (int a = 0; a <= link; ++a) J.col(a) = ws.translation.col(a) + ws.omega[a] * perp(p - ws.center.col(a));
  for (int c = 0; c < link; ++c)
    for (int j = 0; j < arm.mode_count(c); ++j) {
      const int a = arm.mode_index(c) + j;
      J.col(a) = ws.translation.col(a) + ws.omega[a] * perp(p - ws.center.col(a));
    }
  for (int j = 0; j < lm.count(); ++j) J.col(arm.mode_index(link) + j) = phi[j] * st.R.col(1);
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

// Motion of the point u = [x, y] of a link frame, y moving with ẏ, ÿ:
// p = r + R u, ṗ = ṙ + R(α̇[−y, x] + [0, ẏ]),
// p̈ = r̈ + R(α̈[−y, x] − α̇²[x, y] − 2α̇[ẏ, 0] + [0, ÿ]).
PointMotion motion_in_frame(const Workspace::LinkState& st, double x, double y, double yd, double ydd) {
  const double a1 = st.alpha_dot, a2 = st.alpha_ddot;
  PointMotion out;
  out.position = st.r + st.R * Eigen::Vector2d(x, y);
  out.velocity = st.vel + st.R * Eigen::Vector2d(-a1 * y, a1 * x + yd);
  out.acceleration = st.acc + st.R * Eigen::Vector2d(-a2 * y - a1 * a1 * x - 2.0 * a1 * yd,
                                                     a2 * x - a1 * a1 * y + ydd);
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
  return motion_in_frame(ws.links[link], x, phi.dot(q.segment(k0, m)), phi.dot(qd.segment(k0, m)),
                         phi.dot(qdd.segment(k0, m)));
}

PointMotion link_center_of_mass_motion(const Arm& arm, const VectorRef& q, const VectorRef& qd,
                                       const VectorRef& qdd, int link) {
  Workspace ws = motion_state(arm, q, qd, qdd, link);
  const LinkModes& lm = arm.modes(link);
  const auto& st = ws.links[link];
  // Centre of mass [l/2, cᵀδ/m] of the deformed link in its frame.
  const double mass = lm.mass_per_length() * lm.length();
  return motion_in_frame(st, 0.5 * lm.length(), st.cw / mass, st.cwd / mass, st.cwdd / mass);
}

}  // namespace flexarm
