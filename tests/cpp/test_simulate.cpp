// Torque inputs, integrators and simulate() against closed forms, measured
// convergence orders and the conservation laws of docs/theory.md §6–§7.
#include <gtest/gtest.h>

#include <cmath>
#include <atomic>
#include <complex>
#include <mutex>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "flexarm/arm.hpp"
#include "rigid_link.hpp"
#include "flexarm/dynamics.hpp"
#include "flexarm/integrators.hpp"
#include "flexarm/kinematics.hpp"
#include "flexarm/simulate.hpp"
#include "flexarm/stability.hpp"
#include "flexarm/torque_inputs.hpp"
#include "flexarm/validation.hpp"

using namespace flexarm;

namespace {

// De Luca & Siciliano (1991) two-link flexible arm, two modes per link.
Arm two_link_arm(double damping_ratio = 0.0, double friction = 0.0) {
  Link link;
  link.length = 0.5;
  link.mass_per_length = 0.2;
  link.flexural_rigidity = 1.0;
  link.modes = 2;
  if (damping_ratio > 0.0) link.damping_ratio = {damping_ratio};
  Hub h0{0.0, 0.1, friction}, h1{1.0, 0.1, friction};
  return Arm({link, link}, {h0, h1}, Payload{0.1, 0.0005});
}

using RigidLink = flexarm_test::RigidLink;

SimulationOptions options(double t_end, double dt, Method method = Method::rk4) {
  SimulationOptions o;
  o.t_end = t_end;
  o.dt = dt;
  o.method = method;
  return o;
}

// Least-squares slope of log(y) against log(x).
double log_slope(const std::vector<double>& x, const std::vector<double>& y) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double n = static_cast<double>(x.size());
  for (std::size_t k = 0; k < x.size(); ++k) {
    const double lx = std::log(x[k]), ly = std::log(y[k]);
    sx += lx;
    sy += ly;
    sxx += lx * lx;
    sxy += lx * ly;
  }
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

Eigen::VectorXd final_state(const Trajectory& tr) {
  const Eigen::Index K = tr.t.size(), N = tr.q.cols();
  Eigen::VectorXd x(2 * N);
  x << tr.q.row(K - 1).transpose(), tr.qd.row(K - 1).transpose();
  return x;
}

// Angular momentum about the base from the motion of the material points
// (docs/theory.md §4 kinetic energy terms): Σ∫ρ p×ṗ dx + hubs (m r×ṙ + J α̇) +
// payload, by composite Simpson over each link. Independent of M(q).
double angular_momentum(const Arm& arm, const Eigen::VectorXd& q, const Eigen::VectorXd& qd) {
  const int n = arm.n_links();
  const Eigen::VectorXd qdd = Eigen::VectorXd::Zero(arm.dof());
  auto cross = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); };
  double L = 0.0, alpha_dot = 0.0;
  for (int i = 0; i < n; ++i) {
    const LinkModes& lm = arm.modes(i);
    const int m = arm.mode_count(i), k0 = arm.mode_index(i);
    const double l = lm.length(), rho = lm.mass_per_length();
    alpha_dot += qd[i];
    const int intervals = 400;
    double integral = 0.0;
    for (int s = 0; s <= intervals; ++s) {
      const double x = l * s / intervals;
      const PointMotion pm = point_motion(arm, q, qd, qdd, i, x);
      const double w = (s == 0 || s == intervals) ? 1.0 : (s % 2 ? 4.0 : 2.0);
      integral += w * cross(pm.position, pm.velocity);
    }
    L += rho * integral * (l / intervals) / 3.0;
    const PointMotion joint = point_motion(arm, q, qd, qdd, i, 0.0);
    L += arm.hub(i).mass * cross(joint.position, joint.velocity) + arm.hub(i).inertia * alpha_dot;
    const double tip_slope_rate = m > 0 ? lm.tip_slope().dot(qd.segment(k0, m)) : 0.0;
    if (i == n - 1) {
      const PointMotion tip = point_motion(arm, q, qd, qdd, i, l);
      L += arm.payload().mass * cross(tip.position, tip.velocity) +
           arm.payload().inertia * (alpha_dot + tip_slope_rate);
    }
    alpha_dot += tip_slope_rate;
  }
  return L;
}

}  // namespace

// ---------------------------------------------------------------------------
// Torque inputs

TEST(TorqueInputs, ProfileValuesAreRightContinuous) {
  const BangBang bb{2.0, 0.5, 0.8, 0.1};
  EXPECT_EQ(profile_value(bb, 0.0), 0.0);
  EXPECT_EQ(profile_value(bb, 0.1), 2.0);
  EXPECT_EQ(profile_value(bb, std::nextafter(0.5, 0.0)), 2.0);
  EXPECT_EQ(profile_value(bb, 0.5), -2.0);
  EXPECT_EQ(profile_value(bb, std::nextafter(0.8, 0.0)), -2.0);
  EXPECT_EQ(profile_value(bb, 0.8), 0.0);
  EXPECT_EQ(profile_value(Step{1.5, 0.3}, 0.29), 0.0);
  EXPECT_EQ(profile_value(Step{1.5, 0.3}, 0.3), 1.5);
  EXPECT_EQ(profile_value(Constant{-0.7}, 12.0), -0.7);
  EXPECT_NEAR(profile_value(Sine{2.0, 0.25, 0.1, 0.5}, 1.0), 0.5 + 2.0 * std::sin(M_PI / 2 + 0.1), 1e-15);
  const Table table{{0.0, 1.0, 3.0}, {1.0, 3.0, -1.0}};
  EXPECT_EQ(profile_value(table, -1.0), 1.0);
  EXPECT_NEAR(profile_value(table, 0.25), 1.5, 1e-15);
  EXPECT_NEAR(profile_value(table, 2.0), 1.0, 1e-15);
  EXPECT_EQ(profile_value(table, 5.0), -1.0);
}

TEST(TorqueInputs, JointPDAndBreakpoints) {
  JointPD pd{3.0, 0.5, 1.0, Step{0.25, 0.4}, -1};
  JointTorques torques({Constant{1.0}, pd});
  Eigen::VectorXd q(3), qd(3), tau(2);
  q << 0.1, 0.2, 0.0;
  qd << -1.0, 2.0, 0.0;
  torques.evaluate(0.5, q, qd, tau);
  EXPECT_DOUBLE_EQ(tau[0], 1.0);
  EXPECT_DOUBLE_EQ(tau[1], 3.0 * (1.0 - 0.2) - 0.5 * 2.0 + 0.25);  // joint resolved to 1
  JointTorques many({BangBang{1.0, 0.5, 1.0, 0.0}, Table{{0.2, 0.5, 2.0}, {0, 1, 0}}});
  EXPECT_EQ(many.breakpoints(0.0, 1.5), (std::vector<double>{0.2, 0.5, 1.0}));
  EXPECT_TRUE(many.breakpoints(0.5, 1.0).empty());
}

TEST(TorqueInputs, InvalidParametersNameTheField) {
  auto message = [](const TorqueInput& input) {
    try {
      validate(input, "torques[1]", 2);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message(Table{{0.0, 2.0, 1.0}, {0, 1, 2}}).find("torques[1].times[2]"), std::string::npos);
  EXPECT_NE(message(Table{{0.0, 1.0}, {0.0}}).find("torques[1].values"), std::string::npos);
  EXPECT_NE(message(BangBang{1.0, 0.2, 0.5, 0.3}).find("torques[1].switch_time"), std::string::npos);
  EXPECT_NE(message(Sine{1.0, -1.0}).find("frequency_hz"), std::string::npos);
  EXPECT_NE(message(JointPD{1.0, 1.0, 0.0, std::nullopt, 5}).find("torques[1].joint"), std::string::npos);
  EXPECT_NE(message(Constant{NAN}).find("torques[1].value"), std::string::npos);
  EXPECT_EQ(message(BangBang{1.0, 0.2, 0.5, 0.0}), "");
}

// ---------------------------------------------------------------------------
// Integrators on the harmonic oscillator q̈ = −ω² q (closed form cos ωt).

namespace {
struct Oscillator final : SecondOrderSystem {
  double omega = 3.0;
  int dof() const override { return 1; }
  void acceleration(double, const VectorRef& q, const VectorRef&, Eigen::Ref<Eigen::VectorXd> qdd) override {
    qdd[0] = -omega * omega * q[0];
  }
};

// The state (q, q̇) of a one-coordinate system after fixed steps h from x0 to t_end.
template <class Stepper>
Eigen::Vector2d integrate(SecondOrderSystem& system, const Eigen::Vector2d& x0, double h, double t_end) {
  Stepper stepper(1);
  Eigen::VectorXd x = x0;
  const long steps = std::lround(t_end / h);
  for (long k = 0; k < steps; ++k) stepper.step(system, k * h, h, x);
  return x;
}

template <class Stepper>
double oscillator_error(double h, double t_end) {
  Oscillator osc;
  const Eigen::Vector2d x = integrate<Stepper>(osc, Eigen::Vector2d(1.0, 0.0), h, t_end);
  return std::hypot(x[0] - std::cos(osc.omega * t_end), x[1] / osc.omega + std::sin(osc.omega * t_end));
}
}  // namespace

TEST(Integrators, FixedStepOrdersOnTheOscillator) {
  std::vector<double> hs{0.02, 0.01, 0.005, 0.0025}, rk4, euler;
  for (double h : hs) {
    rk4.push_back(oscillator_error<Rk4>(h, 2.0));
    euler.push_back(oscillator_error<SemiImplicitEuler>(h, 2.0));
  }
  EXPECT_NEAR(log_slope(hs, rk4), 4.0, 0.1);
  EXPECT_NEAR(log_slope(hs, euler), 1.0, 0.1);
}

namespace {
// q̈ = 2 q³ with q(0) = q̇(0) = 1: q(t) = 1/(1 − t) (q̇ = q², q̈ = 2 q q̇).
struct Blowup final : SecondOrderSystem {
  int dof() const override { return 1; }
  void acceleration(double, const VectorRef& q, const VectorRef&, Eigen::Ref<Eigen::VectorXd> qdd) override {
    qdd[0] = 2.0 * q[0] * q[0] * q[0];
  }
};

double blowup_error(double h, double t_end) {
  Blowup sys;
  const Eigen::Vector2d x = integrate<Rk8>(sys, Eigen::Vector2d(1.0, 1.0), h, t_end);
  const double q = 1.0 / (1.0 - t_end);
  return std::max(std::abs(x[0] - q), std::abs(x[1] - q * q));
}
}  // namespace

TEST(Integrators, Rk8HasOrderEightOnANonlinearClosedForm) {
  // Nonlinear: every order condition up to 8 enters, not only the linear ones.
  // To t = 0.8 (q = 5, q̇ = 25): errors 3.8e-10 and 1.9e-12 at h = 0.025, 0.0125,
  // well above round-off; the observed order tends to 8 from below (7.35, 7.65).
  const std::vector<double> hs{0.025, 0.0125};
  const double e1 = blowup_error(hs[0], 0.8), e2 = blowup_error(hs[1], 0.8);
  EXPECT_NEAR(std::log2(e1 / e2), 8.0, 0.5) << e1 << " " << e2;
  EXPECT_LT(e2, 5e-12);
  std::vector<double> osc_h{0.2, 0.1, 0.05}, osc;
  for (double h : osc_h) osc.push_back(oscillator_error<Rk8>(h, 2.0));
  EXPECT_NEAR(log_slope(osc_h, osc), 8.0, 0.3);
}

TEST(Integrators, Rk8AmplificationIsTheExponentialToOrderEight) {
  // R(z) − e^z = O(z⁹) for RK8, O(z⁵) for RK4: halving z divides the
  // difference by about 2⁹ and 2⁵ (|z| = 0.4 and 0.2, above round-off; the
  // next term moves the observed exponent by up to 0.2).
  for (const std::complex<double> dir : {std::complex<double>(1.0, 0.0), std::complex<double>(0.0, 1.0),
                                          std::complex<double>(-0.6, 0.8)}) {
    const auto gap = [&](Method m, double r) { return std::abs(amplification_factor(m, r * dir) - std::exp(r * dir)); };
    EXPECT_NEAR(std::log2(gap(Method::rk8, 0.4) / gap(Method::rk8, 0.2)), 9.0, 0.35) << dir;
    EXPECT_NEAR(std::log2(gap(Method::rk4, 0.4) / gap(Method::rk4, 0.2)), 5.0, 0.35) << dir;
  }
  // On the imaginary axis |R| <= 1 up to 5.96, then above 1; the limit factor keeps a margin.
  EXPECT_LE(std::abs(amplification_factor(Method::rk8, {0.0, 5.95})), 1.0);
  EXPECT_GT(std::abs(amplification_factor(Method::rk8, {0.0, 5.97})), 1.0);
  EXPECT_LE(std::abs(amplification_factor(Method::rk8, {0.0, rk8_stability_factor})), 1.0);
  EXPECT_NEAR(stable_step_limit(Method::rk8, 100.0), 0.0586, 1e-15);
  EXPECT_THROW(amplification_factor(Method::dopri5, {0.0, 1.0}), std::invalid_argument);
  EXPECT_TRUE(is_explicit_fixed_step(Method::rk8));
  EXPECT_FALSE(is_explicit_fixed_step(Method::exponential_rosenbrock));
}

TEST(Integrators, DormandPrinceMeetsItsToleranceAndLandsOnTargets) {
  std::vector<double> evals, errors;
  for (double tol : {1e-5, 1e-7, 1e-9, 1e-11}) {
    Oscillator osc;
    AdaptiveSettings s;
    s.rtol = tol;
    s.atol = tol;
    DormandPrince54 dp(1, s);
    Eigen::VectorXd x(2);
    x << 1.0, 0.0;
    double t = 0.0;
    for (double target : {0.37, 1.0, 1.0 + 1e-9, 2.5}) {
      dp.advance(osc, t, target, x);
      EXPECT_EQ(t, target);
    }
    const double err = std::hypot(x[0] - std::cos(7.5), x[1] / 3.0 + std::sin(7.5));
    EXPECT_LT(err, 200 * tol) << tol;
    evals.push_back(static_cast<double>(dp.evaluations()));
    errors.push_back(err);
  }
  // Fifth order: error ∝ (work)^−5.
  const double order = -log_slope(evals, errors);
  EXPECT_GT(order, 4.3);
  EXPECT_LT(order, 6.0);
}

TEST(Integrators, DormandPrinceTakesATargetWithinRoundingAsReached) {
  // A run can end a step a few ulps short of a breakpoint (t = 1 − 2.4e-15 at
  // rtol 1e-12); the remainder is t's rounding, not a step to take: the
  // target is reached with the state unchanged instead of a step-size
  // underflow. A remainder above rounding is still integrated.
  Oscillator osc;
  DormandPrince54 dp(1);
  Eigen::VectorXd x(2);
  x << 1.0, 0.0;
  double t = 1.0 - 2.4e-15;
  EXPECT_NO_THROW(dp.advance(osc, t, 1.0, x, true));
  EXPECT_EQ(t, 1.0);
  EXPECT_EQ(x[0], 1.0);
  EXPECT_EQ(x[1], 0.0);
  dp.advance(osc, t, 1.0 + 1e-9, x);
  EXPECT_EQ(t, 1.0 + 1e-9);
  EXPECT_NEAR(x[1], -3.0 * std::sin(3.0 * 1e-9), 1e-15);  // −9e-9: the step was taken
  EXPECT_LT(x[1], -8e-9);
}

// A jump exactly at the target that the inputs do not report: the last stages
// see the right limit, so every step onto the target fails its error test at
// rtol 1e-12. A span between one and two roundings (1e-14) was stretched back
// onto the target after each rejection and retried for ever; now the step
// shrinks, and a span that cannot be crossed is a step-size underflow.
struct JumpAtOne final : SecondOrderSystem {
  int dof() const override { return 1; }
  void acceleration(double t, const VectorRef&, const VectorRef&, Eigen::Ref<Eigen::VectorXd> qdd) override {
    qdd[0] = t < 1.0 ? 1e6 : -1e6;
  }
};

TEST(Integrators, DormandPrinceEndsARejectedStepOntoAnUnreportedJump) {
  AdaptiveSettings settings;
  settings.rtol = 1e-12;
  settings.atol = 1e-15;
  settings.max_steps = 10'000;  // the old loop ran into this limit (std::runtime_error)
  for (double span : {1.2e-14, 1.5e-14, 1.9e-14, 3e-14, 1e-13}) {
    JumpAtOne system;
    DormandPrince54 dp(1, settings);
    Eigen::VectorXd x = Eigen::VectorXd::Zero(2);
    double t = 1.0 - span;
    try {
      dp.advance(system, t, 1.0, x);
      EXPECT_EQ(t, 1.0) << span;
    } catch (const std::domain_error& e) {
      EXPECT_NE(std::string(e.what()).find("step size underflow"), std::string::npos) << e.what();
    }
    EXPECT_LT(dp.accepted_steps() + dp.rejected_steps(), 1000) << span;
  }
}

TEST(Integrators, MethodNames) {
  EXPECT_EQ(method_from_name("rk4"), Method::rk4);
  EXPECT_EQ(method_from_name("euler"), Method::semi_implicit_euler);
  EXPECT_EQ(method_from_name("dopri5"), Method::dopri5);
  EXPECT_EQ(method_from_name("rk8"), Method::rk8);
  EXPECT_EQ(method_name(Method::rk8), "rk8");
  EXPECT_THROW(method_from_name("rk5"), std::invalid_argument);
  EXPECT_NEAR(stable_step_limit(Method::rk4, 100.0), 0.0278, 1e-15);
  EXPECT_TRUE(std::isinf(stable_step_limit(Method::dopri5, 100.0)));
}

// ---------------------------------------------------------------------------
// Rigid single link: closed forms.

TEST(SimulateRigid, ConstantTorqueGivesTheParabola) {
  const RigidLink rl;
  const Arm arm = rl.arm();
  const double tau = 0.7, J = rl.inertia();
  for (Method method : {Method::rk4, Method::dopri5}) {
    const Trajectory tr = simulate(arm, JointTorques({Constant{tau}}), options(1.3, 0.01, method));
    ASSERT_EQ(tr.t.size(), 131);
    for (Eigen::Index k = 0; k < tr.t.size(); ++k) {
      const double t = tr.t[k];
      EXPECT_NEAR(tr.q(k, 0), tau * t * t / (2 * J), 1e-12) << method_name(method);
      EXPECT_NEAR(tr.qd(k, 0), tau * t / J, 1e-12);
      EXPECT_NEAR(tr.energy(k, 0), 0.5 * J * std::pow(tau * t / J, 2), 1e-12);
      EXPECT_NEAR(tr.end_effector(k, 0), rl.l * std::cos(tr.q(k, 0)), 1e-12);
    }
  }
  // Symplectic Euler's exact discrete solution: θ_k = a h² k(k+1)/2.
  const double h = 0.01, a = tau / J;
  const Trajectory tr = simulate(arm, JointTorques({Constant{tau}}), options(1.0, h, Method::semi_implicit_euler));
  for (Eigen::Index k = 0; k < tr.t.size(); ++k) EXPECT_NEAR(tr.q(k, 0), a * h * h * k * (k + 1) / 2, 1e-12);
}

TEST(SimulateRigid, BangBangOffTheGridIsExactForEveryMethodButEuler) {
  // +A on [0.0123, 0.4567), −A until 0.9011: the switch times are not on the
  // output grid; every step must stop on them for RK4 to stay exact.
  const RigidLink rl;
  const Arm arm = rl.arm();
  const BangBang bb{0.9, 0.4567, 0.9011, 0.0123};
  const double a = bb.amplitude / rl.inertia();
  auto exact = [&](double t) {
    auto ramp = [](double t, double t0) { return t > t0 ? 0.5 * (t - t0) * (t - t0) : 0.0; };
    return a * (ramp(t, bb.start_time) - 2 * ramp(t, bb.switch_time) + ramp(t, bb.end_time));
  };
  for (Method method : {Method::rk4, Method::dopri5}) {
    SimulationOptions o = options(1.2, 0.01, method);
    const Trajectory tr = simulate(arm, JointTorques({bb}), o);
    for (Eigen::Index k = 0; k < tr.t.size(); ++k) EXPECT_NEAR(tr.q(k, 0), exact(tr.t[k]), 1e-12) << k;
    EXPECT_NEAR(tr.qd(tr.t.size() - 1, 0), 0.0, 1e-12);
  }
}

TEST(SimulateRigid, JointPDGivesTheDampedOscillator) {
  const RigidLink rl;
  const Arm arm = rl.arm();
  const double J = rl.inertia(), kp = 4.0, kd = 0.3, target = 0.5;
  const double wn = std::sqrt(kp / J), zeta = kd / (2 * std::sqrt(kp * J)), wd = wn * std::sqrt(1 - zeta * zeta);
  const Trajectory tr = simulate(arm, JointTorques({JointPD{kp, kd, target}}), options(3.0, 1e-3));
  double worst = 0.0;
  for (Eigen::Index k = 0; k < tr.t.size(); ++k) {
    const double t = tr.t[k];
    const double exact = target - target * std::exp(-zeta * wn * t) * (std::cos(wd * t) + zeta * wn / wd * std::sin(wd * t));
    worst = std::max(worst, std::abs(tr.q(k, 0) - exact));
    EXPECT_NEAR(tr.tau(k, 0), kp * (target - tr.q(k, 0)) - kd * tr.qd(k, 0), 1e-12);
  }
  EXPECT_LT(worst, 1e-11);
}

// ---------------------------------------------------------------------------
// Flexible two-link arm.

TEST(SimulateFlexible, ConvergenceOrdersOfTheFixedStepMethods) {
  // Error: the largest state error over the output times (every 0.01 s)
  // against a tight dopri5 reference. (The error at one final time can
  // cancel between oscillating components and mislead the fit.)
  const Arm arm = two_link_arm();
  const JointTorques torques({Sine{0.3, 2.0}, Sine{0.1, 3.0, 0.5}});
  SimulationOptions ref_opt = options(0.5, 0.01, Method::dopri5);
  ref_opt.rtol = 1e-13;
  ref_opt.atol = 1e-15;
  const Trajectory ref = simulate(arm, torques, ref_opt);
  auto error = [&](double dt, Method method) {
    SimulationOptions o = options(0.5, dt, method);
    o.record_every = static_cast<int>(std::lround(0.01 / dt));
    const Trajectory tr = simulate(arm, torques, o);
    EXPECT_EQ(tr.t.size(), ref.t.size());
    return std::max((tr.q - ref.q).cwiseAbs().maxCoeff(), (tr.qd - ref.qd).cwiseAbs().maxCoeff());
  };
  // Semi-implicit Euler's O(h) term only dominates its O(h²) phase error
  // (it is symplectic) below about 1e-4 s on this arm.
  std::vector<double> rk4_dts{2e-3, 1e-3, 5e-4, 2.5e-4}, euler_dts{1e-4, 5e-5, 2.5e-5, 1.25e-5}, rk4_err, euler_err;
  for (double dt : rk4_dts) rk4_err.push_back(error(dt, Method::rk4));
  for (double dt : euler_dts) euler_err.push_back(error(dt, Method::semi_implicit_euler));
  const double rk4_order = log_slope(rk4_dts, rk4_err), euler_order = log_slope(euler_dts, euler_err);
  std::printf("measured orders on the flexible arm: rk4 %.3f, semi-implicit Euler %.3f\n", rk4_order, euler_order);
  EXPECT_NEAR(rk4_order, 4.0, 0.15);
  EXPECT_NEAR(euler_order, 1.0, 0.1);
  EXPECT_LT(rk4_err.back(), 1e-5);
}

TEST(SimulateFlexible, AdaptiveAgreesWithSmallStepRk4AndConverges) {
  const Arm arm = two_link_arm(0.01);
  const JointTorques torques({BangBang{0.2, 0.1037, 0.2074}, Step{-0.05, 0.05}});
  const Trajectory rk4 = simulate(arm, torques, options(0.4, 1e-4));
  std::vector<double> evals, errors;
  for (double tol : {1e-6, 1e-8, 1e-10}) {
    SimulationOptions o = options(0.4, 1e-2, Method::dopri5);
    o.rtol = tol;
    o.atol = tol * 1e-2;
    const Trajectory dp = simulate(arm, torques, o);
    ASSERT_EQ(dp.t.size(), 41);
    double worst = 0.0;
    for (Eigen::Index k = 0; k < dp.t.size(); ++k) {
      EXPECT_NEAR(dp.t[k], rk4.t[100 * k], 1e-15);
      worst = std::max(worst, (dp.q.row(k) - rk4.q.row(100 * k)).cwiseAbs().maxCoeff());
    }
    evals.push_back(static_cast<double>(dp.evaluations));
    errors.push_back(worst);
    if (tol == 1e-10) EXPECT_LT(worst, 1e-9);
  }
  const double order = -log_slope(evals, errors);
  std::printf("dopri5 on the flexible arm: error ∝ evaluations^-%.2f\n", order);
  EXPECT_GT(order, 3.5);
}

TEST(SimulateFlexible, EnergyIsConservedToFourthOrderWithoutInputs) {
  const Arm arm = two_link_arm();
  SimulationOptions o = options(1.0, 1e-3);
  o.q0 = Eigen::VectorXd::Zero(arm.dof());
  o.q0 << 0.0, 0.4, 0.002, -0.0003, 0.003, 0.0002;
  o.qd0 = Eigen::VectorXd::Zero(arm.dof());
  o.qd0[0] = 1.0;
  const JointTorques none({Constant{0.0}, Constant{0.0}});
  auto drift = [&](double dt) {
    o.dt = dt;
    const Trajectory tr = simulate(arm, none, o);
    const double e0 = tr.energy.row(0).sum();
    return (tr.energy.rowwise().sum().array() - e0).abs().maxCoeff() / e0;
  };
  const double d1 = drift(1e-3), d2 = drift(5e-4);
  std::printf("relative energy drift over 1 s: %.3g (dt = 1e-3), %.3g (dt = 5e-4): order %.2f\n", d1, d2,
              std::log2(d1 / d2));
  EXPECT_LT(d1, 1e-6);
  // At least RK4's order (for oscillations RK4's energy error is O(h⁵) per unit time).
  EXPECT_GT(std::log2(d1 / d2), 3.7);
}

TEST(SimulateFlexible, PowerBalanceWithTorquesAndDamping) {
  // d(T+U)/dt = θ̇ᵀτ − q̇ᵀDq̇ (docs/theory.md §6): the change of T + U against
  // the Simpson quadrature of the power along the recorded trajectory.
  const Arm arm = two_link_arm(0.05, 0.02);
  const JointTorques torques({JointPD{2.0, 0.1, 0.5, Sine{0.2, 1.5}}, Sine{0.1, 4.0, 0.3, 0.02}});
  const Trajectory tr = simulate(arm, torques, options(1.0, 1e-4));
  const Eigen::Index K = tr.t.size();
  ASSERT_EQ(K % 2, 1);
  const int n = arm.n_links();
  Eigen::VectorXd power(K);
  for (Eigen::Index k = 0; k < K; ++k) {
    const Eigen::VectorXd qd = tr.qd.row(k).transpose();
    power[k] = qd.head(n).dot(tr.tau.row(k).transpose()) - qd.dot(arm.damping_diagonal().cwiseProduct(qd));
  }
  const double h = tr.t[1] - tr.t[0];
  double work = 0.0, scale = 0.0;
  for (Eigen::Index k = 0; k + 2 < K; k += 2) {
    work += h / 3.0 * (power[k] + 4 * power[k + 1] + power[k + 2]);
    const double change = tr.energy.row(k + 2).sum() - tr.energy.row(0).sum();
    scale = std::max(scale, std::abs(change));
    EXPECT_NEAR(change, work, 1e-8) << tr.t[k + 2];
  }
  EXPECT_GT(scale, 1e-2);  // the test is not vacuous
}

TEST(SimulateFlexible, SymmetricBangBangReturnsTheAngularMomentumToZero) {
  const Arm arm = two_link_arm(0.02);
  const JointTorques torques({BangBang{0.5, 0.25, 0.5}, BangBang{-0.1, 0.25, 0.5}});
  SimulationOptions o = options(1.0, 1e-4);
  o.record_every = 100;
  const Trajectory tr = simulate(arm, torques, o);
  double peak = 0.0;
  for (Eigen::Index k = 0; k < tr.t.size(); ++k) {
    const Eigen::VectorXd q = tr.q.row(k).transpose(), qd = tr.qd.row(k).transpose();
    const double L = angular_momentum(arm, q, qd);
    const double t = tr.t[k];
    // dL/dt = τ_0: the only external torque about the base (docs/theory.md §4, no gravity or joint friction).
    const double expected = 0.5 * (std::min(t, 0.25) - std::clamp(t - 0.25, 0.0, 0.25));
    EXPECT_NEAR(L, expected, 1e-9) << t;
    EXPECT_NEAR((mass_matrix(arm, q) * qd)[0], L, 1e-9);
    peak = std::max(peak, std::abs(L));
  }
  EXPECT_NEAR(peak, 0.125, 1e-9);
  // The arm still moves (it vibrates and drifts) although L = 0.
  EXPECT_GT(tr.qd.row(tr.t.size() - 1).norm(), 1e-3);
}

TEST(SimulateFlexible, ARunEndingOnASwitchTakesTheLeftLimitThere) {
  // The torques switch off exactly at t_end. The last step must see the left
  // limit there, as a longer run does at the same (then interior) breakpoint:
  // the state at t_end is the longer run's, and the angular momentum about the
  // base, dL/dt = τ_0, is back at zero. Before, the last stages took the right
  // limit (L off by h τ/6 for RK4), and DOPRI5 at rtol 1e-12 could retry its
  // step onto t_end for ever.
  const Arm arm = two_link_arm(0.02);
  const JointTorques torques({BangBang{0.5, 0.25, 0.5}, BangBang{-0.1, 0.25, 0.5}});
  for (Method method : {Method::rk4, Method::rk8, Method::dopri5}) {
    SimulationOptions o = options(0.5, 1e-4, method), longer = options(0.6, 1e-4, method);
    if (method == Method::dopri5) {
      o.dt = longer.dt = 1e-3;
      o.rtol = longer.rtol = 1e-12;
      o.atol = longer.atol = 1e-15;
    }
    const Trajectory tr = simulate(arm, torques, o), tl = simulate(arm, torques, longer);
    const Eigen::Index last = tr.t.size() - 1, k = static_cast<Eigen::Index>(std::lround(0.5 / o.dt));
    ASSERT_EQ(tl.t[k], 0.5);
    EXPECT_EQ(tr.q.row(last), tl.q.row(k)) << method_name(method);
    EXPECT_EQ(tr.qd.row(last), tl.qd.row(k)) << method_name(method);
    const Eigen::VectorXd q = tr.q.row(last).transpose(), qd = tr.qd.row(last).transpose();
    EXPECT_NEAR(angular_momentum(arm, q, qd), 0.0, 1e-9) << method_name(method);
  }
}

TEST(SimulateFlexible, RecordedDerivedQuantitiesMatchTheModel) {
  const Arm arm = two_link_arm();
  SimulationOptions o = options(0.2, 1e-3);
  o.record_every = 7;
  const Trajectory tr = simulate(arm, JointTorques({Step{0.3, 0.05}, Constant{0.1}}), o);
  ASSERT_EQ(tr.t.size(), 30);  // 0, 7, …, 196 steps and t_end
  EXPECT_EQ(tr.t[29], 0.2);
  EXPECT_NEAR(tr.t[28], 0.196, 1e-15);
  Workspace ws(arm);
  for (Eigen::Index k = 0; k < tr.t.size(); ++k) {
    const Eigen::VectorXd q = tr.q.row(k).transpose(), qd = tr.qd.row(k).transpose();
    const Energy e = energy(arm, ws, q, qd);
    EXPECT_NEAR(tr.energy(k, 0), e.kinetic, 1e-15);
    EXPECT_NEAR(tr.energy(k, 1), e.potential, 1e-15);
    EXPECT_NEAR((tr.end_effector.row(k).transpose() - end_effector(arm, q)).norm(), 0.0, 1e-15);
    for (int i = 0; i < 2; ++i) EXPECT_NEAR(tr.tip_deflections(k, i), tip_deflection(arm, q, i), 1e-15);
  }
}

// ---------------------------------------------------------------------------
// Other input paths, hooks and errors.

// simulate refuses the options with std::invalid_argument whose message contains `needle`.
static void expect_refused(const Arm& arm, const JointTorques& torques, const SimulationOptions& o,
                           const std::string& needle) {
  try {
    simulate(arm, torques, o);
    ADD_FAILURE() << "accepted; expected a refusal naming " << needle;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

// The tolerance mode's first three runs (k0, 2k0, 4k0) on two threads: the
// same runs, taken in the climb's order, so the result is the one-thread
// result to the bit. The poll hook, called from every run, sees two threads.
TEST(SimulateTolerance, TheFirstRunsOnTwoThreadsGiveTheSameResult) {
  const Arm arm = two_link_arm();
  const JointTorques torques({BangBang{0.5, 0.25, 0.5}, BangBang{-0.1, 0.25, 0.5}});
  const auto function = JointTorques(2, [](double t, const VectorRef&, const VectorRef&, Eigen::Ref<Eigen::VectorXd> tau) {
    tau[0] = profile_value(BangBang{0.5, 0.25, 0.5}, t);
    tau[1] = profile_value(BangBang{-0.1, 0.25, 0.5}, t);
  });
  for (Method method : {Method::rk4, Method::rk8, Method::exponential_rosenbrock}) {
    for (const JointTorques* source : {&torques, &function}) {
      std::mutex mutex;
      std::set<std::thread::id> seen;
      const auto run = [&](int threads) {
        SimulationOptions o;
        o.t_end = 0.3;
        o.tolerance = 1e-3;
        o.auto_method = false;
        o.method = method;
        o.threads = threads;
        o.poll_interval = 16;
        o.poll = [&] {
          std::lock_guard<std::mutex> lock(mutex);
          seen.insert(std::this_thread::get_id());
        };
        seen.clear();
        return simulate(arm, *source, o);
      };
      const Trajectory one = run(1);
      EXPECT_EQ(seen.size(), 1u);
      const Trajectory two = run(2);
      const std::string what = method_name(method) + (source == &function ? ", function" : "");
      // A function source runs on this thread only (a Python callable needs the GIL).
      EXPECT_EQ(seen.size(), source == &function ? 1u : 2u) << what;
      ASSERT_GE(one.run_steps.size(), 3u) << what;
      EXPECT_EQ(one.run_steps, two.run_steps) << what;
      EXPECT_EQ(one.q, two.q) << what;
      EXPECT_EQ(one.qd, two.qd) << what;
      EXPECT_EQ(one.error_estimate, two.error_estimate) << what;
      EXPECT_EQ(one.total_evaluations, two.total_evaluations) << what;
    }
  }
}

TEST(SimulateTolerance, AnAbortDuringTheFirstRunsStopsBothThreads) {
  // The poll hook throws (Ctrl-C in Python) while the finest run is on the
  // second thread: the error reaches the caller, and the second thread is
  // stopped and joined first (no std::terminate, no run left behind).
  const Arm arm = two_link_arm();
  const JointTorques torques({BangBang{0.5, 0.25, 0.5}, BangBang{-0.1, 0.25, 0.5}});
  SimulationOptions o;
  o.t_end = 0.3;
  o.tolerance = 1e-3;
  o.auto_method = false;
  o.method = Method::rk8;
  o.threads = 2;
  o.poll_interval = 16;
  const std::thread::id here = std::this_thread::get_id();
  std::atomic<int> calls{0};
  o.poll = [&] {
    if (std::this_thread::get_id() == here && ++calls == 3) throw std::runtime_error("interrupted");
  };
  EXPECT_THROW(simulate(arm, torques, o), std::runtime_error);
  o.threads = -1;
  expect_refused(arm, torques, o, "threads = -1");
}

TEST(SimulateTolerance, ChecksTheTorquesBeforeLinearisingThem) {
  // A JointPD naming joint 1000: the tolerance mode's choice of method linearised the
  // torques before validate() checked the index, writing out of bounds (a crash in
  // about a third of the runs; ASan catches it every time).
  const Arm arm = two_link_arm();
  JointPD pd{1.0, 0.1, 0.0};
  pd.joint = 1000;
  const JointTorques torques({pd, Constant{0.0}});
  SimulationOptions o;
  o.t_end = 0.1;
  o.tolerance = 1e-3;
  expect_refused(arm, torques, o, "torques[0].joint = 1000");
}

// Bad tolerances of DOPRI5 and runs too long to record are refused before any work.
TEST(SimulateInputs, RefusesUnreachableTolerancesAndEndlessRuns) {
  const Arm arm = two_link_arm();
  const JointTorques torques({Constant{0.1}, Constant{0.0}});
  auto refused = [&](const SimulationOptions& o, const std::string& field) {
    expect_refused(arm, torques, o, field + " = ");
  };
  SimulationOptions o = options(0.01, 1e-3);
  o.method = Method::dopri5;
  o.rtol = 1e-20;  // ran 10 million steps for 0.01 s
  refused(o, "rtol");
  o.rtol = 1e-6;
  o.atol = 0.0;  // 0/0 in the error norm at rest: a NaN step
  refused(o, "atol");
  o = options(0.1, 1e-13);  // 1e12 samples (168 TB): refused before the output times are made
  refused(o, "record_every");
  EXPECT_THROW(output_times(0.1, 1e-13, 1), std::invalid_argument);
  o = options(1e300, 1.0);  // beyond a long
  refused(o, "dt");
}

TEST(SimulateInputs, FunctionAndSampledPathsAgreeWithProfiles) {
  const Arm arm = two_link_arm();
  const Sine s0{0.3, 2.0}, s1{0.1, 3.0, 0.5};
  const JointTorques profiles({s0, s1});
  const SimulationOptions o = options(0.3, 1e-3);
  const Trajectory a = simulate(arm, profiles, o);
  const Trajectory b = simulate(arm,
                                JointTorques(2,
                                             [&](double t, const VectorRef&, const VectorRef&,
                                                 Eigen::Ref<Eigen::VectorXd> tau) {
                                               tau[0] = profile_value(s0, t);
                                               tau[1] = profile_value(s1, t);
                                             }),
                                o);
  EXPECT_EQ((a.q - b.q).cwiseAbs().maxCoeff(), 0.0);
  // Sampled at the output times, linear in between: second-order accurate in dt.
  const std::vector<double> times = output_times(o.t_end, o.dt, o.record_every);
  Eigen::MatrixXd values(times.size(), 2);
  for (std::size_t k = 0; k < times.size(); ++k) values.row(k) << profile_value(s0, times[k]), profile_value(s1, times[k]);
  const Trajectory c = simulate(arm, JointTorques::sampled(times, values), o);
  EXPECT_LT((a.q - c.q).cwiseAbs().maxCoeff(), 2e-6);
  EXPECT_GT((a.q - c.q).cwiseAbs().maxCoeff(), 0.0);
}

TEST(SimulateInputs, PollHookRunsAndCanAbort) {
  const Arm arm = two_link_arm();
  for (Method method : {Method::rk4, Method::dopri5}) {
    SimulationOptions o = options(0.5, 1e-4, method);
    o.rtol = 1e-12;
    o.poll_interval = 100;
    int calls = 0;
    o.poll = [&] {
      if (++calls == 3) throw std::runtime_error("interrupted");
    };
    EXPECT_THROW(simulate(arm, JointTorques({Sine{0.3, 2.0}, Constant{0.0}}), o), std::runtime_error);
    EXPECT_EQ(calls, 3);
  }
}

TEST(SimulateInputs, BadInputNamesTheArgument) {
  const Arm arm = two_link_arm();
  const JointTorques two({Constant{0.1}, Constant{0.0}});
  auto message = [&](const JointTorques& torques, const SimulationOptions& o) {
    try {
      simulate(arm, torques, o);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(JointTorques({Constant{0.1}}), options(0.1, 1e-4)).find("torques"), std::string::npos);
  EXPECT_NE(message(two, options(0.1, 0.0)).find("dt"), std::string::npos);
  EXPECT_NE(message(two, options(-1.0, 1e-4)).find("t_end"), std::string::npos);
  SimulationOptions o = options(0.1, 1e-4);
  o.q0 = Eigen::VectorXd::Zero(arm.dof());
  o.q0[3] = NAN;
  EXPECT_NE(message(two, o).find("q0[3]"), std::string::npos);
  o = options(0.1, 1e-4);
  o.qd0 = Eigen::VectorXd::Zero(3);
  EXPECT_NE(message(two, o).find("qd0"), std::string::npos);
  o = options(0.1, 1e-4);
  o.record_every = 0;
  EXPECT_NE(message(two, o).find("record_every"), std::string::npos);
  EXPECT_NE(message(JointTorques({Table{{0.0, 0.2, 0.1}, {0, 0, 0}}, Constant{0.0}}), options(0.1, 1e-4))
                .find("torques[0].times[2]"),
            std::string::npos);
}

TEST(SimulateInputs, Rk8RunsTheArmToOrderEightAcrossTheSwitches) {
  // The two-link arm under bang-bang torques (jumps at 0.3 s and 0.6 s, on the
  // grid): against DOPRI5 at rtol 1e-13, RK8 halving dt cuts the error ~256x
  // (each step sees one smooth piece of the input), and its stable limit is
  // rk8_stability_factor / ω_max, 2.1x RK4's.
  const Arm arm = two_link_arm();
  const JointTorques bang({BangBang{0.2, 0.3, 0.6}, BangBang{-0.1, 0.3, 0.6}});
  SimulationOptions ref = options(1.0, 0.01, Method::dopri5);
  ref.rtol = 1e-13;
  ref.atol = 1e-15;
  const Trajectory exact = simulate(arm, bang, ref);
  std::vector<double> hs{0.01 / 4, 0.01 / 8}, errors;
  for (double h : hs) {
    SimulationOptions o = options(1.0, h, Method::rk8);
    o.record_every = std::lround(0.01 / h);
    const Trajectory tr = simulate(arm, bang, o);
    ASSERT_EQ(tr.t.size(), exact.t.size());
    EXPECT_EQ(tr.method, "rk8");
    EXPECT_EQ(tr.evaluations, 12 * tr.steps);
    errors.push_back((tr.q - exact.q).cwiseAbs().maxCoeff());
  }
  EXPECT_GT(errors[0] / errors[1], 100.0) << errors[0] << " " << errors[1];
  EXPECT_LT(errors[1], 1e-10);
  const double w = arm.max_angular_frequency();
  EXPECT_NEAR(stable_step(arm, bang, Method::rk8), rk8_stability_factor / w, 1e-12 / w);
  try {
    simulate(arm, bang, options(0.1, 1.05 * rk8_stability_factor / w, Method::rk8));
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(detail::format_value(rk8_stability_factor / w)), std::string::npos)
        << e.what();
  }
  EXPECT_NO_THROW(simulate(arm, bang, options(0.05, 0.98 * rk8_stability_factor / w, Method::rk8)));
}

TEST(SimulateInputs, UnstableStepIsRefusedWithTheLargestStableStep) {
  const Arm arm = two_link_arm();
  const JointTorques two({Constant{0.1}, Constant{0.0}});
  const double limit = rk4_stability_factor / arm.max_angular_frequency();
  try {
    simulate(arm, two, options(1.0, 1.05 * limit));
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("dt"), std::string::npos);
    EXPECT_NE(m.find(detail::format_value(limit)), std::string::npos) << m;
    EXPECT_NE(m.find("check_stability"), std::string::npos);
  }
  EXPECT_NO_THROW(simulate(arm, two, options(0.05, 0.98 * limit)));
  // Opting out: the integration then diverges and says when.
  SimulationOptions o = options(20.0, 1.5 * limit);
  o.check_stability = false;
  try {
    simulate(arm, two, o);
    FAIL() << "no divergence";
  } catch (const std::domain_error& e) {
    EXPECT_NE(std::string(e.what()).find("at t = "), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("smaller dt"), std::string::npos);
  }
}
