#include "flexarm/workspace.hpp"

namespace flexarm {

Workspace::Workspace(const Arm& arm)
    : links(arm.n_links()),
      omega(arm.dof()),
      translation(2, arm.dof()),
      center(2, arm.dof()),
      velocity_at(2, arm.dof()),
      velocity_at_joint(2, arm.dof()),
      mass(arm.dof(), arm.dof()),
      bias(arm.dof()),
      rhs(arm.dof()),
      tmp(arm.dof()) {
  for (int i = 0; i < arm.n_links(); ++i) mode_counts.push_back(arm.mode_count(i));
  int max_modes = 0;
  for (int i = 0; i < arm.n_links(); ++i) max_modes = std::max(max_modes, arm.mode_count(i));
  modal_tmp.resize(max_modes);
  shortening_gradient = Eigen::VectorXd::Zero(arm.dof());
  const int pairs = max_modes * (max_modes + 1) / 2;
  for (Eigen::VectorXd* v : {&stiff_a, &stiff_b, &stiff_c, &stiff_d}) v->setZero(max_modes);
  stiff_pairs.setZero(pairs);
  stiff_gram.setZero(max_modes, max_modes);
  pass_out.setZero(arm.dof());
  curvature_force.setZero(arm.dof());
  stiff_pass.resize(arm);
  mass.setZero();
  omega.setZero();
  translation.setZero();
  center.setZero();
  velocity_at.setZero();
  velocity_at_joint.setZero();
}

bool Workspace::fits(const Arm& arm) const {
  if (dof() != arm.dof() || static_cast<int>(mode_counts.size()) != arm.n_links()) return false;
  for (int i = 0; i < arm.n_links(); ++i)
    if (mode_counts[i] != arm.mode_count(i)) return false;
  return true;
}

}  // namespace flexarm
