// The highest natural frequency (highest_frequency.hpp), and the arm's cached
// copy of it (Arm::max_angular_frequency, arm.hpp).
#include "flexarm/highest_frequency.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "flexarm/dynamics.hpp"
#include "flexarm/workspace.hpp"

namespace flexarm {

double max_angular_frequency(const Arm& arm) {
  const int N = arm.dof();
  const Eigen::VectorXd q0 = Eigen::VectorXd::Zero(N);
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(N, N);
  unchecked::add_tangent_stiffness(arm, q0, S);
  if (S.isZero(0.0)) return 0.0;
  Workspace ws(arm);
  unchecked::mass_matrix(arm, ws, q0, ws.mass);
  const Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> eig(S, ws.mass, Eigen::EigenvaluesOnly);
  return std::sqrt(std::max(0.0, eig.eigenvalues().maxCoeff()));
}

// Two threads asking at once may both compute it; they store the same value.
double Arm::max_angular_frequency() const {
  double omega = max_omega_->load(std::memory_order_acquire);
  if (omega < 0.0) {
    omega = flexarm::max_angular_frequency(*this);
    max_omega_->store(omega, std::memory_order_release);
  }
  return omega;
}

}  // namespace flexarm
