#include "flexarm/linear_analysis.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>

#include "flexarm/dynamics.hpp"
#include "flexarm/validation.hpp"
#include "flexarm/workspace.hpp"

namespace flexarm {

std::pair<Eigen::VectorXd, Eigen::MatrixXd> natural_modes(const Arm& arm,
                                                          const Eigen::Ref<const Eigen::VectorXd>& q,
                                                          Joints joints) {
  require_vector("q", q, arm.dof());
  const int n = arm.n_links(), N = arm.dof(), nm = N - n;
  Eigen::MatrixXd M = mass_matrix(arm, q);
  Eigen::MatrixXd K = arm.stiffness_matrix();
  Eigen::VectorXd freq(nm);
  Eigen::MatrixXd shapes = Eigen::MatrixXd::Zero(N, nm);
  if (nm == 0) return {freq, shapes};
  constexpr double two_pi = 6.283185307179586;
  if (joints == Joints::locked) {
    Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> eig(K.bottomRightCorner(nm, nm),
                                                                   M.bottomRightCorner(nm, nm));
    for (int k = 0; k < nm; ++k) freq[k] = std::sqrt(std::max(0.0, eig.eigenvalues()[k])) / two_pi;
    shapes.bottomRows(nm) = eig.eigenvectors();
  } else {
    // K is positive semi-definite with the n joint directions in its null
    // space: the n smallest eigenvalues are the zero roots of the free joints.
    Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> eig(K, M);
    for (int k = 0; k < nm; ++k) freq[k] = std::sqrt(std::max(0.0, eig.eigenvalues()[n + k])) / two_pi;
    shapes = eig.eigenvectors().rightCols(nm);
  }
  return {freq, shapes};
}

Eigen::VectorXd natural_frequencies(const Arm& arm, const Eigen::Ref<const Eigen::VectorXd>& q, Joints joints) {
  return natural_modes(arm, q, joints).first;
}

std::pair<Eigen::MatrixXd, Eigen::MatrixXd> linearize(const Arm& arm,
                                                      const Eigen::Ref<const Eigen::VectorXd>& q0,
                                                      const Eigen::Ref<const Eigen::VectorXd>& tau0) {
  require_vector("q", q0, arm.dof());
  require_vector("tau", tau0, arm.n_links());
  const int n = arm.n_links(), N = arm.dof();
  Workspace ws(arm);
  Eigen::VectorXd zero = Eigen::VectorXd::Zero(N), qdd0(N);
  unchecked::forward_dynamics(arm, ws, q0, zero, tau0, qdd0);
  Eigen::MatrixXd M(N, N);
  unchecked::mass_matrix(arm, ws, q0, M);
  Eigen::LLT<Eigen::MatrixXd> llt(M);

  // ∂/∂q [M(q) q̈0 + G(q) + K q] with q̈0 held fixed (h and its q-derivative
  // vanish at q̇ = 0). The q-dependence is through sines and cosines of the
  // frame angles and is smooth: a fourth-order central difference with a
  // step of 1e-3 of each coordinate's natural scale has truncation ~1e-13
  // and round-off ~1e-13 relative.
  Eigen::MatrixXd dF(N, N);
  Eigen::VectorXd qp = q0, f1(N), f2(N), f3(N), f4(N);
  for (int k = 0; k < N; ++k) {
    double scale = 1.0;
    if (k >= n) {
      int link = 0;
      while (link + 1 < n && arm.mode_index(link + 1) <= k) ++link;
      const double l = arm.link(link).length, rho = arm.link(link).mass_per_length;
      scale = l * std::sqrt(rho * l);  // δ giving a deflection of order l
    }
    const double h = 1e-3 * scale;
    auto at = [&](double offset, Eigen::VectorXd& out) {
      qp[k] = q0[k] + offset;
      unchecked::inertial_forces(arm, ws, qp, zero, qdd0, true, out);
    };
    at(2 * h, f1);
    at(h, f2);
    at(-h, f3);
    at(-2 * h, f4);
    qp[k] = q0[k];
    dF.col(k) = (-f1 + 8.0 * f2 - 8.0 * f3 + f4) / (12.0 * h);
  }
  dF += arm.stiffness_matrix();
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2 * N, 2 * N), B = Eigen::MatrixXd::Zero(2 * N, n);
  A.topRightCorner(N, N).setIdentity();
  A.bottomLeftCorner(N, N) = -llt.solve(dF);
  A.bottomRightCorner(N, N) = -llt.solve(arm.damping_matrix());
  Eigen::MatrixXd Bq = Eigen::MatrixXd::Zero(N, n);
  Bq.topRows(n).setIdentity();
  B.bottomRows(N) = llt.solve(Bq);
  return {A, B};
}

}  // namespace flexarm
