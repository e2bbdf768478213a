// Regressor and energy regressor (regressor.hpp, docs/theory.md §17): the
// templated passes evaluated with unit parameter vectors. Only the inertial
// parameters (density scales, hub masses and inertias, payload) enter the
// recursive pass and the mass matrix; the rigidity scales, modal damping
// coefficients, joint frictions and the elastic joints' springs, dampers and
// motor frictions enter K q + D q̇ alone (the rotors' reflected inertias enter
// M and the pass, docs/theory.md §21), whose columns are
// the same unit-vector evaluation of stiffness_damping_forces.
#include "flexarm/regressor.hpp"

#include <vector>

#include "flexarm/validation.hpp"
#include "mass_matrix_pass.hpp"
#include "recursive_pass.hpp"

namespace flexarm {

namespace {

// The indices of π that enter the inertial terms (M, h, G).
std::vector<int> inertial_indices(const ArmParameters<double>& par, int n) {
  std::vector<int> k;
  for (int i = 0; i < n; ++i) {
    k.push_back(par.density_scale_index(i));
    k.push_back(par.hub_mass_index(i));
    k.push_back(par.hub_inertia_index(i));
  }
  k.push_back(par.payload_mass_index());
  k.push_back(par.payload_inertia_index());
  for (int i : par.elastic_joints()) k.push_back(par.reflected_inertia_index(i));  // the rotors (§21)
  return k;
}

std::vector<int> elastic_dissipative_indices(const ArmParameters<double>& par, int n) {
  std::vector<int> k;
  for (int i = 0; i < n; ++i) {
    k.push_back(par.rigidity_scale_index(i));
    for (int j = 0; j < par.mode_count(i); ++j) k.push_back(par.modal_damping_index(i, j));
    k.push_back(par.hub_friction_index(i));
  }
  for (int i : par.elastic_joints()) {  // the joint springs, dampers and motor friction (§21)
    k.push_back(par.joint_stiffness_index(i));
    k.push_back(par.joint_damping_index(i));
    k.push_back(par.motor_friction_index(i));
  }
  return k;
}

void check(const Arm& arm, const Workspace& ws, const Eigen::Ref<const Eigen::VectorXd>& q) {
  if (!ws.fits(arm))
    invalid("workspace", "a workspace for another arm", "Workspace(arm) of this arm");
  require_vector("q", q, arm.dof());
}

}  // namespace

void regressor(const Arm& arm, Workspace& ws, const Eigen::Ref<const Eigen::VectorXd>& q,
               const Eigen::Ref<const Eigen::VectorXd>& qd, const Eigen::Ref<const Eigen::VectorXd>& qdd,
               Eigen::Ref<Eigen::MatrixXd> Y) {
  check(arm, ws, q);
  require_vector("qd", qd, arm.dof());
  require_vector("qdd", qdd, arm.dof());
  const int N = arm.dof(), n = arm.n_links();
  ArmParameters<double> unit = arm.parameters();
  const int P = unit.size();
  if (Y.rows() != N || Y.cols() != P)
    invalid("Y", std::to_string(Y.rows()) + "x" + std::to_string(Y.cols()), "an N x P output");
  for (int k = 0; k < P; ++k) unit[k] = 0.0;
  Y.setZero();
  bool frames = false;
  for (int k : inertial_indices(unit, n)) {
    unit[k] = 1.0;
    // The frames (cos, sin of the link angles) do not depend on π: computed once.
    detail::recursive_pass(arm, unit, ws.pass(), q.data(), qd.data(), qdd.data(), true, ws.pass_out.data(), frames);
    frames = true;
    Y.col(k) = ws.pass_out;
    unit[k] = 0.0;
  }
  for (int k : elastic_dissipative_indices(unit, n)) {
    unit[k] = 1.0;
    detail::stiffness_damping_forces(arm, unit, q.data(), qd.data(), ws.pass_out.data());
    Y.col(k) = ws.pass_out;
    unit[k] = 0.0;
  }
}

Eigen::MatrixXd regressor(const Arm& arm, const Eigen::Ref<const Eigen::VectorXd>& q,
                          const Eigen::Ref<const Eigen::VectorXd>& qd, const Eigen::Ref<const Eigen::VectorXd>& qdd) {
  Workspace ws(arm);
  Eigen::MatrixXd Y(arm.dof(), arm.parameters().size());
  regressor(arm, ws, q, qd, qdd, Y);
  return Y;
}

void energy_regressor(const Arm& arm, Workspace& ws, const Eigen::Ref<const Eigen::VectorXd>& q,
                      const Eigen::Ref<const Eigen::VectorXd>& qd, Eigen::Ref<Eigen::VectorXd> kinetic,
                      Eigen::Ref<Eigen::VectorXd> potential) {
  check(arm, ws, q);
  require_vector("qd", qd, arm.dof());
  const int n = arm.n_links();
  ArmParameters<double> unit = arm.parameters();
  const int P = unit.size();
  if (kinetic.size() != P || potential.size() != P) invalid("kinetic/potential", "wrong size", "P entries each");
  for (int k = 0; k < P; ++k) unit[k] = 0.0;
  kinetic.setZero();
  potential.setZero();
  // T = ½ q̇ᵀ M(q; e_k) q̇ for the inertial parameters.
  for (int k : inertial_indices(unit, n)) {
    unit[k] = 1.0;
    detail::mass_matrix(arm, unit, ws.pass(), q.data(), ws.mass);
    kinetic[k] = 0.5 * qd.dot(ws.mass * qd);
    unit[k] = 0.0;
  }
  // Frames and the nominal ρ-weighted integrals at q (the arm's own π: scales 1).
  detail::position_kinematics(arm, arm.parameters(), ws.pass(), q.data());
  const Eigen::Vector2d g = arm.gravity();
  const ArmParameters<double>& par = arm.parameters();
  for (int i = 0; i < n; ++i) {
    const LinkModes& lm = arm.modes(i);
    const auto& st = ws.pass().links[i];
    const Eigen::Vector2d r(st.r.x, st.r.y);
    // Elastic: ½ Σ_j ω_ij² δ_ij² per unit rigidity scale.
    double elastic = 0.0;
    for (int j = 0, k = arm.mode_index(i); j < lm.count(); ++j, ++k) elastic += 0.5 * lm.omega()[j] * lm.omega()[j] * q[k] * q[k];
    // The exact level's bending energy beyond ½ qᵀ K q (docs/theory.md §19) scales with EI too.
    if (arm.exact_geometry() && lm.count() > 0)
      elastic += arm.curvature(i).correction_energy(q.segment(arm.mode_index(i), lm.count()), i);
    potential[par.rigidity_scale_index(i)] = elastic;
    // Gravity: −gᵀ ∫ρ p dx of the nominal link per unit density scale, −gᵀ r_i per unit hub mass.
    const double mass = lm.mass_per_length() * lm.length();
    const double S1 = 0.5 * lm.mass_per_length() * lm.length() * lm.length();
    const detail::V2<double> own = detail::rotate(st.c, st.s, detail::V2<double>{S1 - st.sx, st.cw});
    potential[par.density_scale_index(i)] = -g.dot(mass * r + Eigen::Vector2d(own.x, own.y));
    potential[par.hub_mass_index(i)] = -g.dot(r);
  }
  potential[par.payload_mass_index()] = -g.dot(Eigen::Vector2d(ws.pass().tip.r.x, ws.pass().tip.r.y));
  // Joint springs: ½ (q_m − θ)² per unit stiffness (docs/theory.md §21).
  for (int i : par.elastic_joints()) {
    const double t = q[arm.motor_index(i)] - q[i];
    potential[par.joint_stiffness_index(i)] = 0.5 * t * t;
  }
}

}  // namespace flexarm
