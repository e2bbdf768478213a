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
  for (int a = 0; a <= link; ++a) J.col(a) = ws.v0.col(a) + ws.omega[a] * perp(p);
  for (int c = 0; c < link; ++c)
    for (int j = 0; j < arm.mode_count(c); ++j) {
      const int a = arm.mode_index(c) + j;
      J.col(a) = ws.v0.col(a) + ws.omega[a] * perp(p);
    }
  for (int j = 0; j < lm.count(); ++j) J.col(arm.mode_index(link) + j) = phi[j] * st.R.col(1);
  return J;
}

PointMotion point_motion(const Arm& arm, const VectorRef& q, const VectorRef& qd, const VectorRef& qdd,
                         int link, double x) {
  check_link(arm, link);
  check_x(arm, link, x);
  require_vector("q", q, arm.dof());
  require_vector("qd", qd, arm.dof());
  require_vector("qdd", qdd, arm.dof());
  Workspace ws(arm);
  Eigen::VectorXd scratch(arm.dof());
  unchecked::inertial_forces(arm, ws, q, qd, qdd, false, scratch);
  const LinkModes& lm = arm.modes(link);
  const int k0 = arm.mode_index(link), m = lm.count();
  Eigen::VectorXd phi(m);
  lm.shapes_at(x, 0, phi);
  const double w = phi.dot(q.segment(k0, m)), wd = phi.dot(qd.segment(k0, m)), wdd = phi.dot(qdd.segment(k0, m));
  const auto& st = ws.links[link];
  const double a1 = st.alpha_dot, a2 = st.alpha_ddot;
  PointMotion out;
  out.position = st.r + st.R * Eigen::Vector2d(x, w);
  out.velocity = st.vel + st.R * Eigen::Vector2d(-a1 * w, a1 * x + wd);
  out.acceleration = st.acc + st.R * Eigen::Vector2d(-a2 * w - a1 * a1 * x - 2.0 * a1 * wd,
                                                     a2 * x - a1 * a1 * w + wdd);
  return out;
}

PointMotion link_center_of_mass_motion(const Arm& arm, const VectorRef& q, const VectorRef& qd,
                                       const VectorRef& qdd, int link) {
  check_link(arm, link);
  require_vector("q", q, arm.dof());
  require_vector("qd", qd, arm.dof());
  require_vector("qdd", qdd, arm.dof());
  Workspace ws(arm);
  Eigen::VectorXd scratch(arm.dof());
  unchecked::inertial_forces(arm, ws, q, qd, qdd, false, scratch);
  const LinkModes& lm = arm.modes(link);
  const auto& st = ws.links[link];
  const double mass = lm.mass_per_length() * lm.length();
  // Centre of mass r + R[S1, cᵀδ]/m of the deformed link and its rates.
  const double cx = 0.5 * lm.length(), cy = st.cw / mass, cyd = st.cwd / mass, cydd = st.cwdd / mass;
  const double a1 = st.alpha_dot, a2 = st.alpha_ddot;
  PointMotion out;
  out.position = st.r + st.R * Eigen::Vector2d(cx, cy);
  out.velocity = st.vel + st.R * Eigen::Vector2d(-a1 * cy, a1 * cx + cyd);
  out.acceleration = st.acc + st.R * Eigen::Vector2d(-a2 * cy - a1 * a1 * cx - 2.0 * a1 * cyd,
                                                     a2 * cx - a1 * a1 * cy + cydd);
  return out;
}

}  // namespace flexarm
