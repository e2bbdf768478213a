#include "flexarm/exponential_rosenbrock.hpp"

#include <Eigen/LU>
#include <cmath>
#include <limits>
#include <unsupported/Eigen/MatrixFunctions>

#include "flexarm/derivatives.hpp"

namespace flexarm {

ExponentialRosenbrock::ExponentialRosenbrock(const Arm& arm, const JointTorques& torques)
    : arm_(arm), torques_(torques), dws_(std::make_unique<DerivativeWorkspace>(arm)), N_(arm.dof()) {
  const int N = N_, n = arm.n_links();
  J_ = Eigen::MatrixXd::Zero(2 * N, 2 * N);
  J_.topRightCorner(N, N).setIdentity();
  aq_.resize(N, N);
  av_.resize(N, N);
  au_.resize(N, n);
  dtq_.resize(n, N);
  dtqd_.resize(n, N);
  B1_.resize(2 * N, 2);
  B3_ = Eigen::MatrixXd::Zero(2 * N, 3);
  qdd_.resize(N);
  f0_.resize(2 * N);
  g_ = Eigen::VectorXd::Zero(2 * N);
  U_.resize(2 * N);
  f1_.resize(2 * N);
  D_.resize(2 * N);
  ta_.resize(n);
  tb_.resize(n);
  tau_.resize(n);
  slope_.resize(n);
}

ExponentialRosenbrock::~ExponentialRosenbrock() = default;

namespace {

// Diagonal balancing by powers of 2 (Parlett & Reinsch 1969, as LAPACK's
// dgebal without permutations): T ← D⁻¹ T D with row and column norms of
// every index made comparable, so that the scaling and squaring of the
// exponential needs few squarings (hJ has blocks h and h ∂q̈/∂q ~ h ω²; the
// balanced matrix has a norm of about h ω_max). Exact in floating point.
void balance(Eigen::MatrixXd& T, Eigen::VectorXd& d) {
  const Eigen::Index m = T.rows();
  d.setOnes(m);
  for (int sweep = 0; sweep < 32; ++sweep) {
    bool done = true;
    for (Eigen::Index i = 0; i < m; ++i) {
      double c = T.col(i).cwiseAbs().sum() - std::abs(T(i, i));
      double r = T.row(i).cwiseAbs().sum() - std::abs(T(i, i));
      if (c == 0.0 || r == 0.0) continue;
      const double s = c + r;
      double f = 1.0;
      while (c < r / 2.0) f *= 2.0, c *= 4.0;
      while (c > r * 2.0) f /= 2.0, c /= 4.0;
      if ((c + r) / f < 0.95 * s) {
        done = false;
        d[i] *= f;
        T.row(i) /= f;
        T.col(i) *= f;
      }
    }
    if (done) break;
  }
}

}  // namespace

void ExponentialRosenbrock::phi_times(double h, const Eigen::MatrixXd& B, Eigen::Ref<Eigen::VectorXd> out) {
  // exp of [[hJ, b_p … b_1], [0, shift]]: its last column holds
  // Σ φ_k(hJ) b_k above (Al-Mohy & Higham 2011, eq. 2.11); balanced first:
  // exp(D⁻¹ T D) = D⁻¹ exp(T) D.
  const int n2 = 2 * N_, p = static_cast<int>(B.cols()), m = n2 + p;
  T_.setZero(m, m);
  T_.topLeftCorner(n2, n2) = h * J_;
  for (int k = 0; k < p; ++k) T_.col(n2 + p - 1 - k).head(n2) = B.col(k);
  for (int k = 0; k + 1 < p; ++k) T_(n2 + k, n2 + k + 1) = 1.0;
  balance(T_, scale_);
  E_ = T_.exp();
  out = E_.col(m - 1).head(n2).cwiseProduct(scale_.head(n2)) / scale_[m - 1];
}

void ExponentialRosenbrock::step(SecondOrderSystem& system, double t, double h, Eigen::Ref<Eigen::VectorXd> x,
                                 bool end_on_breakpoint) {
  const int N = N_;
  const auto q = x.head(N), v = x.tail(N);
  // The torques' explicit time dependence as its tangent at the step's start:
  // τ(t) and a one-sided slope of second order, (−3 τ(t) + 4 τ(t + h/2) − τ(t + h))/h,
  // from this step's side of any jump (the right limit at t, the left limit at
  // t + h on a breakpoint), so that the method keeps its order 3 (a secant
  // through interior points would leave an O(h²) torque error: order 2).
  // The fixed-step loop puts a step's ends on the breakpoints (march_fixed_grid):
  // a jump is only ever at t (right limit: evaluated at t) or at t + h.
  const double t1 = end_on_breakpoint ? std::nextafter(t + h, -std::numeric_limits<double>::infinity()) : t + h;
  torques_.evaluate(t, q, v, tau_);
  torques_.evaluate(t + 0.5 * h, q, v, ta_);
  torques_.evaluate(t1, q, v, tb_);
  slope_ = (4.0 * ta_ - 3.0 * tau_ - tb_) / h;
  forward_dynamics_derivatives(arm_, *dws_, q, v, tau_, qdd_, aq_, av_, au_);
  ++evaluations_;
  ++jacobians_;
  // Feedback: ∂q̈/∂τ ∂τ/∂(q, q̇).
  if (torques_.gradient(t, q, v, dtq_, dtqd_) && (dtq_.any() || dtqd_.any())) {
    aq_.noalias() += au_ * dtq_;
    av_.noalias() += au_ * dtqd_;
  }
  J_.bottomLeftCorner(N, N) = aq_;
  J_.bottomRightCorner(N, N) = av_;
  f0_.head(N) = v;
  f0_.tail(N) = qdd_;
  g_.tail(N).noalias() = au_ * slope_;
  // Stage 1 (exprb22): U = x + φ₁(hJ) h F + φ₂(hJ) h² g.
  B1_.col(0) = h * f0_;
  B1_.col(1) = (h * h) * g_;
  phi_times(h, B1_, U_);
  U_ += x;
  // Stage 2: the defect of the linearisation at U, with the torques at t + h.
  f1_.head(N) = U_.tail(N);
  system.acceleration(t1, U_.head(N), U_.tail(N), f1_.tail(N));
  ++evaluations_;
  D_ = f1_ - f0_ - h * g_;
  D_.noalias() -= J_ * (U_ - x);
  B3_.col(2) = (2.0 * h) * D_;
  phi_times(h, B3_, f1_);
  x = U_ + f1_;
}

}  // namespace flexarm
