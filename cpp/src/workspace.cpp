#include "flexarm/workspace.hpp"

namespace flexarm {

Workspace::Workspace(const Arm& arm)
    : mass(Eigen::MatrixXd::Zero(arm.dof(), arm.dof())),
      bias(Eigen::VectorXd::Zero(arm.dof())),
      rhs(Eigen::VectorXd::Zero(arm.dof())),
      tmp(Eigen::VectorXd::Zero(arm.dof())),
      pass_out(Eigen::VectorXd::Zero(arm.dof())) {
  for (int i = 0; i < arm.n_links(); ++i) mode_counts.push_back(arm.mode_count(i));
  pass.resize(arm);
}

bool Workspace::fits(const Arm& arm) const {
  if (dof() != arm.dof() || static_cast<int>(mode_counts.size()) != arm.n_links()) return false;
  for (int i = 0; i < arm.n_links(); ++i)
    if (mode_counts[i] != arm.mode_count(i)) return false;
  return true;
}

}  // namespace flexarm
