#include "flexarm/workspace.hpp"

#include "recursive_state.hpp"

namespace flexarm {

Workspace::Workspace(const Arm& arm)
    : mass(Eigen::MatrixXd::Zero(arm.dof(), arm.dof())),
      bias(Eigen::VectorXd::Zero(arm.dof())),
      rhs(Eigen::VectorXd::Zero(arm.dof())),
      tmp(Eigen::VectorXd::Zero(arm.dof())),
      pass_out(Eigen::VectorXd::Zero(arm.dof())),
      pass_(std::make_unique<Frames>()) {
  for (int i = 0; i < arm.n_links(); ++i) mode_counts.push_back(arm.mode_count(i));
  pass_->resize(arm);
  curvature_force.setZero(arm.dof());
}

Workspace::Workspace(const Workspace& other)
    : mode_counts(other.mode_counts),
      mass(other.mass),
      bias(other.bias),
      rhs(other.rhs),
      tmp(other.tmp),
      pass_out(other.pass_out),
      curvature_force(other.curvature_force),
      pass_(std::make_unique<Frames>(*other.pass_)) {}

Workspace& Workspace::operator=(const Workspace& other) {
  if (this != &other) *this = Workspace(other);
  return *this;
}

Workspace::Workspace(Workspace&&) noexcept = default;
Workspace& Workspace::operator=(Workspace&&) noexcept = default;
Workspace::~Workspace() = default;

bool Workspace::fits(const Arm& arm) const {
  if (dof() != arm.dof() || static_cast<int>(mode_counts.size()) != arm.n_links()) return false;
  for (int i = 0; i < arm.n_links(); ++i)
    if (mode_counts[i] != arm.mode_count(i)) return false;
  return true;
}

}  // namespace flexarm
