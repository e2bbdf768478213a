#include "flexarm/stability_monitor.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "flexarm/derivatives.hpp"

namespace flexarm {

StabilityMonitor::StabilityMonitor(const Arm& arm, const JointTorques& torques, Method method)
    : arm_(arm), torques_(torques), method_(method), dws_(std::make_unique<DerivativeWorkspace>(arm)),
      tau_(arm.n_links()), qdd_(arm.dof()), aq_(arm.dof(), arm.dof()), aqd_(arm.dof(), arm.dof()),
      atau_(arm.dof(), arm.n_links()), dtq_(arm.n_links(), arm.dof()), dtqd_(arm.n_links(), arm.dof()),
      A_(Eigen::MatrixXd::Zero(2 * arm.dof(), 2 * arm.dof())), limit_(std::numeric_limits<double>::infinity()) {}

StabilityMonitor::~StabilityMonitor() = default;

void StabilityMonitor::check(double t, const Eigen::VectorXd& x, double h) {
  const int N = arm_.dof();
  const auto q = x.head(N), qd = x.tail(N);
  if (!x.allFinite()) return;  // the divergence check reports it
  ++checks_;
  torques_.evaluate(t, q, qd, tau_);
  forward_dynamics_derivatives(arm_, *dws_, q, qd, tau_, qdd_, aq_, aqd_, atau_);
  if (torques_.gradient(t, q, qd, dtq_, dtqd_)) {
    aq_.noalias() += atau_ * dtq_;
    aqd_.noalias() += atau_ * dtqd_;
  }
  A_.topRightCorner(N, N).setIdentity();
  A_.bottomLeftCorner(N, N) = aq_;
  A_.bottomRightCorner(N, N) = aqd_;
  const Eigen::VectorXcd ev = Eigen::EigenSolver<Eigen::MatrixXd>(A_, false).eigenvalues();
  double limit = std::numeric_limits<double>::infinity();
  Eigen::Index worst = -1;
  for (Eigen::Index i = 0; i < ev.size(); ++i) {
    const std::complex<double> lambda = ev[i];
    const double r = std::abs(lambda);
    if (!(r > 0.0)) continue;
    double hmax;
    bool unstable;
    const std::complex<double> z = h * lambda;
    if (method_ == Method::rk4 || method_ == Method::rk8) {
      // The limit as stable_step takes it: an eigenvalue in the right half-plane by its
      // imaginary part (no step makes a growing solution decay; stability.hpp).
      const std::complex<double> left(std::min(lambda.real(), 0.0), lambda.imag());
      const double rl = std::abs(left);
      hmax = rl > 1e-9 * r ? region_radius(method_, left / rl) / rl : std::numeric_limits<double>::infinity();
      const double amp = std::abs(amplification_factor(method_, z));
      unstable = lambda.real() <= 0.0 ? amp > 1.0 + 1e-6 : amp > std::max(1.0, std::abs(std::exp(z))) * (1.0 + 1e-3);
    } else {
      hmax = 2.0 / r;
      unstable = lambda.real() <= 0.0 && h * r > 2.0 * (1.0 + 1e-9);
    }
    if (lambda.real() > 0.0 && !unstable) continue;  // physical growth, resolved
    if (hmax < limit) limit = hmax;
    if (unstable && (worst < 0 || std::abs(ev[i]) > std::abs(ev[worst]))) worst = i;
  }
  limit_ = limit;
  if (worst < 0) return;
  std::ostringstream s;
  s.precision(4);
  s << "the step dt = " << h << " s of " << method_name(method_) << " became unstable at t = " << t
    << " s: the equations linearised there have the eigenvalue " << ev[worst].real() << (ev[worst].imag() < 0 ? " - " : " + ")
    << std::abs(ev[worst].imag()) << "i rad/s (|λ| = " << std::abs(ev[worst]) << " rad/s), which needs dt <= " << limit
    << " s (the frequencies along the motion: configuration, geometric stiffening under centrifugal load, feedback "
       "gains). Use a smaller dt, a tolerance instead of dt, or method='generalized_alpha' (implicit)";
  throw std::domain_error(s.str());
}

}  // namespace flexarm
