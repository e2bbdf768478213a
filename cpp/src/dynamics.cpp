// Equations of motion of docs/theory.md §4; the method is described in
// dynamics.hpp. One implementation for both models and every scalar type: the
// templated position kinematics (kinematics_pass.hpp), mass matrix
// (mass_matrix_pass.hpp) and recursive pass (recursive_pass.hpp), here
// evaluated in double with the arm's own parameters π.
#include "flexarm/dynamics.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "cholesky.hpp"
#include "flexarm/validation.hpp"
#include "mass_matrix_pass.hpp"

namespace flexarm {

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

namespace {
// The joint springs' force ∂U_j/∂q and stiffness ∂²U_j/∂q² (docs/theory.md §21).
void add_joint_spring_force(const Arm& arm, const VectorRef& q, Eigen::Ref<Eigen::VectorXd> out) {
  for (int i : arm.elastic_joints()) {
    const int m = arm.motor_index(i);
    const double t = arm.parameters().joint_stiffness(i) * (q[m] - q[i]);
    out[i] -= t;
    out[m] += t;
  }
}
void add_joint_spring_stiffness(const Arm& arm, Eigen::Ref<Eigen::MatrixXd> S) {
  for (int i : arm.elastic_joints())
    detail::add_joint_coupling(S, i, arm.motor_index(i), arm.parameters().joint_stiffness(i));
}
}  // namespace

void add_stiffness_force(const Arm& arm, Workspace& ws, const VectorRef& q, Eigen::Ref<Eigen::VectorXd> out) {
  out += arm.stiffness_diagonal().cwiseProduct(q);
  if (arm.n_elastic() > 0) add_joint_spring_force(arm, q, out);
  if (!arm.exact_geometry()) return;
  add_curvature_forces(arm, q, ws.curvature_force);
  out += ws.curvature_force;
}

void add_tangent_stiffness(const Arm& arm, const VectorRef& q, Eigen::Ref<Eigen::MatrixXd> S) {
  S.diagonal() += arm.stiffness_diagonal();
  if (arm.n_elastic() > 0) add_joint_spring_stiffness(arm, S);
  if (!arm.exact_geometry()) return;
  for (int i = 0; i < arm.n_links(); ++i) {
    const int m = arm.mode_count(i), k0 = arm.mode_index(i);
    if (m > 0) arm.curvature(i).add_correction_hessian(q.segment(k0, m), i, S.block(k0, k0, m, m));
  }
}

void mass_matrix(const Arm& arm, Workspace& ws, const VectorRef& q, Eigen::Ref<Eigen::MatrixXd> M) {
  detail::mass_matrix(arm, arm.parameters(), ws.pass(), q.data(), M);
}

void inertial_forces(const Arm& arm, Workspace& ws, const VectorRef& q, const VectorRef& qd,
                     const VectorRef& qdd, bool with_gravity, Eigen::Ref<Eigen::VectorXd> out) {
  // VectorRef has unit inner stride, so the inputs are contiguous. The output
  // goes through ws.pass_out, since callers may pass workspace vectors as
  // inputs and outputs of one call.
  detail::recursive_pass(arm, arm.parameters(), ws.pass(), q.data(), qd.data(), qdd.data(), with_gravity,
                         ws.pass_out.data());
  out = ws.pass_out;
}

void forward_dynamics(const Arm& arm, Workspace& ws, const VectorRef& q, const VectorRef& qd,
                      const VectorRef& tau, Eigen::Ref<Eigen::VectorXd> qdd) {
  const int n = arm.n_links();
  const ArmParameters<double>& par = arm.parameters();
  detail::mass_matrix(arm, par, ws.pass(), q.data(), ws.mass);
  ws.tmp.setZero();
  // h + G: the pass at q̈ = 0 (its q̈ terms left out at compile time, the same
  // result bit for bit), on the position pass of the mass matrix at this q: no
  // trigonometry, joint positions or first moments again.
  detail::bias_pass(arm, par, ws.pass(), q.data(), qd.data(), ws.tmp.data(), true, ws.bias.data(), true);
  if (arm.n_elastic() == 0 && !arm.exact_geometry()) {
    // K q + D q̇ with the arm's diagonals: the products of stiffness_damping_forces, made once;
    // τ on the joint rows. Plain loops over the entries (the same operations as the
    // vector expressions, without their per-call overhead at these small N).
    const double* K = arm.stiffness_diagonal().data();
    const double* D = arm.damping_diagonal().data();
    const double* b = ws.bias.data();
    double* r = ws.rhs.data();
    for (Eigen::Index k = 0; k < ws.rhs.size(); ++k) r[k] = -b[k] - (K[k] * q[k] + D[k] * qd[k]);
    for (int i = 0; i < n; ++i) r[i] += tau[i];
    detail::cholesky_solve_in_place(ws.mass, ws.rhs);
    qdd = ws.rhs;
    return;
  }
  detail::stiffness_damping_forces(arm, par, q.data(), qd.data(), ws.rhs.data());
  ws.rhs = -ws.bias - ws.rhs;
  if (arm.n_elastic() == 0) {
    ws.rhs.head(n) += tau;
    detail::cholesky_solve_in_place(ws.mass, ws.rhs);
    qdd = ws.rhs;
    return;
  }
  for (int i = 0; i < n; ++i) ws.rhs[arm.input_index(i)] += tau[i];
  if (arm.complete_rotors()) {
    detail::cholesky_solve_in_place(ws.mass, ws.rhs);
  } else {
    // Reduced rotors: M = blockdiag(M_links, diag(J_m r²)) (docs/theory.md §21.3), so the motor rows
    // decouple, q̈_m = rhs_m / (J_m r²), and the links' rows are the rigid-size Cholesky solve. ws.mass
    // still ends as the whole factor (its motor rows 0 … 0 √(J_m r²)), as the derivatives read it.
    const int links = arm.link_dof();
    detail::cholesky_factor_in_place(ws.mass, links);
    detail::cholesky_solve(ws.mass, ws.rhs, links);
    for (int i : arm.elastic_joints()) {
      const int m = arm.motor_index(i);
      const double R = ws.mass(m, m);
      if (!(R > 0.0))
        throw std::domain_error("the reflected rotor inertia of joint " + std::to_string(i) + " is not positive");
      ws.rhs[m] /= R;
      ws.mass(m, m) = std::sqrt(R);
    }
  }
  qdd = ws.rhs;
}

Energy energy(const Arm& arm, Workspace& ws, const VectorRef& q, const VectorRef& qd) {
  const ArmParameters<double>& par = arm.parameters();
  unchecked::mass_matrix(arm, ws, q, ws.mass);
  Energy e;
  ws.tmp.noalias() = ws.mass * qd;
  e.kinetic = 0.5 * qd.dot(ws.tmp);
  double elastic = 0.5 * q.dot(arm.stiffness_diagonal().cwiseProduct(q));
  if (arm.exact_geometry()) elastic += curvature_energy(arm, q);
  if (arm.n_elastic() > 0) elastic += detail::joint_spring_energy(arm, par, q.data());
  // Gravity: U_g = −gᵀ(Σ ∫ρ p + Σ_{i≥1} m_h r_i + m_p p_n(l_n)); frames from mass_matrix's pass.
  const auto& tip = ws.pass().tip.r;
  Eigen::Vector2d first = par.payload_mass() * Eigen::Vector2d(tip.x, tip.y);
  for (int i = 0; i < arm.n_links(); ++i) {
    const LinkModes& lm = arm.modes(i);
    const auto& st = ws.pass().links[i];
    const double mass = par.density_scale(i) * (lm.mass_per_length() * lm.length());
    const double S1 = par.density_scale(i) * (0.5 * lm.mass_per_length() * lm.length() * lm.length());
    const Eigen::Vector2d r(st.r.x, st.r.y);
    const detail::V2<double> own = detail::rotate(st.c, st.s, detail::V2<double>{S1 - st.sx, st.cw});
    first += mass * r + Eigen::Vector2d(own.x, own.y) + par.hub_mass(i) * r;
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
  require_output("h", h.rows(), h.cols(), arm.dof(), 1);
  ws.tmp.setZero();
  unchecked::inertial_forces(arm, ws, q, qd, ws.tmp, false, h);
}

void gravity_forces(const Arm& arm, Workspace& ws, const VectorRef& q, Eigen::Ref<Eigen::VectorXd> G) {
  check_state(arm, ws, q);
  require_output("G", G.rows(), G.cols(), arm.dof(), 1);
  ws.tmp.setZero();
  unchecked::inertial_forces(arm, ws, q, ws.tmp, ws.tmp, true, G);
}

void inverse_dynamics(const Arm& arm, Workspace& ws, const VectorRef& q, const VectorRef& qd,
                      const VectorRef& qdd, Eigen::Ref<Eigen::VectorXd> force) {
  check_state(arm, ws, q);
  require_vector("qd", qd, arm.dof());
  require_vector("qdd", qdd, arm.dof());
  require_output("force", force.rows(), force.cols(), arm.dof(), 1);
  unchecked::inertial_forces(arm, ws, q, qd, qdd, true, force);
  detail::stiffness_damping_forces(arm, arm.parameters(), q.data(), qd.data(), ws.rhs.data());
  force += ws.rhs;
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
  require_output("qdd", qdd.rows(), qdd.cols(), arm.dof(), 1);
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
  require_output("forces", forces.rows(), forces.cols(), 2, arm.n_links());
  unchecked::inertial_forces(arm, ws, q, qd, qdd, true, ws.rhs);
  for (int i = 0; i < arm.n_links(); ++i) forces.col(i) = Eigen::Vector2d(ws.pass().links[i].force.x, ws.pass().links[i].force.y);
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
