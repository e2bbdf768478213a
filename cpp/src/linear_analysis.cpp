#include "flexarm/linear_analysis.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <complex>
#include <stdexcept>
#include <vector>

#include "flexarm/derivatives.hpp"
#include "flexarm/dynamics.hpp"
#include "flexarm/validation.hpp"
#include "flexarm/workspace.hpp"

namespace flexarm {

namespace {

// The coordinates that stay free with the joints locked (docs/theory.md §5,
// §21): every modal coordinate and the link angle θ_i of each elastic joint
// (its motor held, the link restrained by the joint spring). The held ones are
// θ_i of the rigid joints and the motor coordinates. Σ m_i + n_e entries, in
// the order of q.
std::vector<int> locked_free_coordinates(const Arm& arm) {
  std::vector<int> out;
  for (int i : arm.elastic_joints()) out.push_back(i);
  for (int k = arm.n_links(); k < arm.link_dof(); ++k) out.push_back(k);
  return out;
}

Eigen::MatrixXd select(const Eigen::MatrixXd& A, const std::vector<int>& rows, const std::vector<int>& cols) {
  Eigen::MatrixXd out(rows.size(), cols.size());
  for (std::size_t r = 0; r < rows.size(); ++r)
    for (std::size_t c = 0; c < cols.size(); ++c) out(r, c) = A(rows[r], cols[c]);
  return out;
}

}  // namespace

std::pair<Eigen::VectorXd, Eigen::MatrixXd> natural_modes(const Arm& arm,
                                                          const Eigen::Ref<const Eigen::VectorXd>& q,
                                                          Joints joints) {
  require_vector("q", q, arm.dof());
  const int n = arm.n_links(), N = arm.dof(), nm = N - n;
  Eigen::MatrixXd M = mass_matrix(arm, q);
  // The tangent stiffness at q: K, or at the exact level its exact-curvature
  // Hessian (docs/theory.md §19), which is K at δ = 0; joint springs included.
  Eigen::MatrixXd K = tangent_stiffness(arm, q);
  Eigen::VectorXd freq(nm);
  Eigen::MatrixXd shapes = Eigen::MatrixXd::Zero(N, nm);
  if (nm == 0) return {freq, shapes};
  constexpr double two_pi = 6.283185307179586;
  if (joints == Joints::locked) {
    const std::vector<int> kept = locked_free_coordinates(arm);
    Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> eig(select(K, kept, kept), select(M, kept, kept));
    for (int k = 0; k < nm; ++k) freq[k] = std::sqrt(std::max(0.0, eig.eigenvalues()[k])) / two_pi;
    for (int r = 0; r < nm; ++r) shapes.row(kept[r]) = eig.eigenvectors().row(r);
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

std::pair<Eigen::MatrixXd, Eigen::MatrixXd> linearize(const Arm& arm, const Eigen::Ref<const Eigen::VectorXd>& q0,
                                                      const Eigen::Ref<const Eigen::VectorXd>& qd0,
                                                      const Eigen::Ref<const Eigen::VectorXd>& tau0) {
  require_vector("q", q0, arm.dof());
  require_vector("qd", qd0, arm.dof());
  require_vector("tau", tau0, arm.n_links());
  const int n = arm.n_links(), N = arm.dof();
  Workspace ws(arm);
  Eigen::VectorXd qdd0(N);
  unchecked::forward_dynamics(arm, ws, q0, qd0, tau0, qdd0);
  Eigen::MatrixXd M(N, N), dq(N, N), dqd(N, N);
  unchecked::mass_matrix(arm, ws, q0, M);
  Eigen::LLT<Eigen::MatrixXd> llt(M);
  inverse_dynamics_derivatives(arm, ws, q0, qd0, qdd0, dq, dqd);
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2 * N, 2 * N), B = Eigen::MatrixXd::Zero(2 * N, n);
  A.topRightCorner(N, N).setIdentity();
  A.bottomLeftCorner(N, N) = -llt.solve(dq);
  A.bottomRightCorner(N, N) = -llt.solve(dqd);
  Eigen::MatrixXd Bq = Eigen::MatrixXd::Zero(N, n);
  for (int i = 0; i < n; ++i) Bq(arm.input_index(i), i) = 1.0;
  B.bottomRows(N) = llt.solve(Bq);
  return {A, B};
}

std::pair<Eigen::MatrixXd, Eigen::MatrixXd> linearize(const Arm& arm,
                                                      const Eigen::Ref<const Eigen::VectorXd>& q0,
                                                      const Eigen::Ref<const Eigen::VectorXd>& tau0) {
  require_vector("q", q0, arm.dof());
  return linearize(arm, q0, Eigen::VectorXd::Zero(arm.dof()), tau0);
}

namespace {

void require_spin(double spin) { require_finite("spin", spin); }

// The spinning state's velocity: θ̇_0 = spin, everything else at rest.
Eigen::VectorXd spin_velocity(const Arm& arm, double spin) {
  Eigen::VectorXd qd = Eigen::VectorXd::Zero(arm.dof());
  qd[0] = spin;
  if (arm.is_elastic(0)) qd[arm.motor_index(0)] = spin;  // the motor turns with it
  return qd;
}

}  // namespace

Eigen::VectorXd spinning_equilibrium(const Arm& arm_in, const Eigen::Ref<const Eigen::VectorXd>& q, double spin) {
  require_vector("q", q, arm_in.dof());
  require_spin(spin);
  const int n = arm_in.n_links(), N = arm_in.dof(), nm = N - n;
  Eigen::VectorXd x = q;
  if (nm == 0) return x;
  const Arm arm = arm_in.has_gravity() ? arm_in.with_gravity(Eigen::Vector2d::Zero()) : arm_in;
  Workspace ws(arm);
  const Eigen::VectorXd qd = spin_velocity(arm, spin), zero = Eigen::VectorXd::Zero(N);
  Eigen::VectorXd f(N);
  Eigen::MatrixXd dq(N, N), dqd(N, N);
  // Size of the terms balanced in the modal rows: the elastic force of a
  // deflection of the order of each link's length.
  double scale = 0.0;
  for (int k = n; k < arm.link_dof(); ++k) scale = std::max(scale, arm.stiffness_diagonal()[k]);
  for (int i : arm.elastic_joints()) scale = std::max(scale, arm.parameters().joint_stiffness(i));
  // Unknowns: the coordinates free with the joints locked (the modes, and the
  // link angles of elastic joints against their springs), held: the others.
  const std::vector<int> free = locked_free_coordinates(arm);
  const int nf = static_cast<int>(free.size());
  Eigen::VectorXd rows(nf);
  double residual = 0.0;
  for (int it = 0; it < 50; ++it) {
    inverse_dynamics(arm, ws, x, qd, zero, f);
    double size = 0.0;
    for (int r = 0; r < nf; ++r) {
      rows[r] = f[free[r]];
      size = std::max(size, std::abs(x[free[r]]));
    }
    residual = rows.cwiseAbs().maxCoeff();
    if (residual <= 1e-13 * (scale * (1.0 + size) + 1e-300)) return x;
    inverse_dynamics_derivatives(arm, ws, x, qd, zero, dq, dqd);
    const Eigen::VectorXd step = select(dq, free, free).fullPivLu().solve(-rows);
    if (!step.allFinite()) break;
    for (int r = 0; r < nf; ++r) x[free[r]] += step[r];
  }
  throw std::domain_error("spinning_equilibrium: no steady deflection found at spin = " + detail::format_value(spin) +
                          " rad/s (modal residual " + detail::format_value(residual) +
                          "); the linear model has none past a bending frequency: use geometric_stiffening = true");
}

Eigen::VectorXd natural_frequencies(const Arm& arm_in, const Eigen::Ref<const Eigen::VectorXd>& q, Joints joints,
                                    double spin) {
  require_vector("q", q, arm_in.dof());
  require_spin(spin);
  if (spin == 0.0) return natural_frequencies(arm_in, q, joints);
  const int n = arm_in.n_links(), N = arm_in.dof(), nm = N - n;
  Eigen::VectorXd freq(nm);
  if (nm == 0) return freq;
  const Arm arm = arm_in.has_gravity() ? arm_in.with_gravity(Eigen::Vector2d::Zero()) : arm_in;
  const Eigen::VectorXd qs = spinning_equilibrium(arm, q, spin);
  const Eigen::VectorXd qd = spin_velocity(arm, spin), zero = Eigen::VectorXd::Zero(N);
  Workspace ws(arm);
  Eigen::MatrixXd M(N, N), dq(N, N), dqd(N, N);
  unchecked::mass_matrix(arm, ws, qs, M);
  inverse_dynamics_derivatives(arm, ws, qs, qd, zero, dq, dqd);
  dqd -= arm.damping_matrix();  // gyroscopic terms only: no damping
  std::vector<int> kept;
  if (joints == Joints::locked) {
    kept = locked_free_coordinates(arm);
  } else {
    for (int k = 0; k < N; ++k) kept.push_back(k);
  }
  const int size = static_cast<int>(kept.size());
  Eigen::LLT<Eigen::MatrixXd> llt(select(M, kept, kept));
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2 * size, 2 * size);
  A.topRightCorner(size, size).setIdentity();
  A.bottomLeftCorner(size, size) = -llt.solve(select(dq, kept, kept));
  A.bottomRightCorner(size, size) = -llt.solve(select(dqd, kept, kept));
  // Roots come in pairs ±λ (gyroscopic, undamped): μ = −λ² = ω² is real for
  // each pair, positive for an oscillation and negative for a divergence.
  const Eigen::VectorXcd lambda = Eigen::EigenSolver<Eigen::MatrixXd>(A, false).eigenvalues();
  // Free joints: the 2n roots of smallest magnitude are the joints' (the
  // cyclic θ_0 gives a double zero root; the other joints turn into slow
  // centrifugal pendulums).
  std::vector<std::complex<double>> sorted(lambda.data(), lambda.data() + lambda.size());
  std::sort(sorted.begin(), sorted.end(),
            [](const std::complex<double>& a, const std::complex<double>& b) { return std::abs(a) < std::abs(b); });
  const std::size_t drop = joints == Joints::free ? static_cast<std::size_t>(2 * n) : 0;
  constexpr double two_pi = 6.283185307179586;
  std::vector<double> out;
  for (std::size_t k = drop; k < sorted.size(); ++k) {
    const std::complex<double> l = sorted[k];
    if (l.imag() < 0.0 || (l.imag() == 0.0 && l.real() < 0.0)) continue;  // one root of each pair ±λ
    const std::complex<double> mu = -l * l;
    const double w = std::sqrt(std::abs(mu.real()));
    out.push_back((mu.real() >= 0.0 ? w : -w) / two_pi);
  }
  std::sort(out.begin(), out.end());
  for (int k = 0; k < nm; ++k) freq[k] = k < static_cast<int>(out.size()) ? out[k] : 0.0;
  return freq;
}

}  // namespace flexarm
