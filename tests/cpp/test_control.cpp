// Input shapers, shaped profiles, reference tracking and state feedback
// (docs/theory.md §9, §15) against closed forms and the damped oscillator.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <stdexcept>
#include <vector>

#include "flexarm/arm.hpp"
#include "rigid_link.hpp"
#include "flexarm/input_shaper.hpp"
#include "flexarm/joint_trajectory.hpp"
#include "flexarm/simulate.hpp"
#include "flexarm/state_feedback.hpp"
#include "flexarm/torque_inputs.hpp"

using namespace flexarm;

namespace {

using RigidRod = flexarm_test::RigidLink;

SimulationOptions options(double t_end, double dt) {
  SimulationOptions o;
  o.t_end = t_end;
  o.dt = dt;
  return o;
}

}  // namespace

TEST(InputShaper, PublishedClosedForms) {
  // docs/theory.md §9 example: ZV at 1 Hz, ζ = 0.05.
  const InputShaper zv(ShaperKind::zv, 1.0, 0.05);
  ASSERT_EQ(zv.size(), 2);
  EXPECT_NEAR(zv.amplitudes()[0], 0.53924, 5e-6);
  EXPECT_NEAR(zv.amplitudes()[1], 0.46076, 5e-6);
  EXPECT_EQ(zv.times()[0], 0.0);
  EXPECT_NEAR(zv.times()[1], 0.50063, 5e-6);
  // Undamped ZVD and ZVDD: binomial amplitudes at half periods.
  const InputShaper zvd(ShaperKind::zvd, 2.0);
  const std::vector<double> a3{0.25, 0.5, 0.25}, t3{0.0, 0.25, 0.5};
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(zvd.amplitudes()[i], a3[i], 1e-15);
    EXPECT_NEAR(zvd.times()[i], t3[i], 1e-15);
  }
  const InputShaper zvdd(ShaperKind::zvdd, 1.0);
  const std::vector<double> a4{0.125, 0.375, 0.375, 0.125};
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(zvdd.amplitudes()[i], a4[i], 1e-15);
    EXPECT_NEAR(zvdd.times()[i], 0.5 * i, 1e-15);
  }
  const InputShaper ei(ShaperKind::ei, 1.0, 0.0, 0.05);
  EXPECT_NEAR(ei.amplitudes()[0], 0.2625, 1e-15);
  EXPECT_NEAR(ei.amplitudes()[1], 0.475, 1e-15);
  EXPECT_NEAR(ei.amplitudes()[2], 0.2625, 1e-15);
}

TEST(InputShaper, SensitivityIsZeroAtTheDesignAndOneForAnImpulse) {
  for (ShaperKind kind : {ShaperKind::zv, ShaperKind::zvd, ShaperKind::zvdd}) {
    const InputShaper s(kind, 1.7, 0.08);
    EXPECT_LT(s.sensitivity(Eigen::VectorXd::Constant(1, 1.7), 0.08)[0], 1e-14) << shaper_kind_name(kind);
  }
  const InputShaper one = InputShaper::from_impulses({0.0}, {1.0});
  EXPECT_NEAR(one.sensitivity(Eigen::VectorXd::LinSpaced(5, 0.2, 3.0), 0.1).maxCoeff(), 1.0, 1e-15);
  // EI (ζ = 0) leaves exactly V at the design frequency.
  const InputShaper ei(ShaperKind::ei, 1.0, 0.0, 0.05);
  EXPECT_NEAR(ei.sensitivity(Eigen::VectorXd::Constant(1, 1.0), 0.0)[0], 0.05, 1e-14);
}

TEST(InputShaper, ConvolutionMergesEqualTimes) {
  // ZV * ZV of the same undamped mode is ZVD.
  const InputShaper zv(ShaperKind::zv, 1.0), zvd(ShaperKind::zvd, 1.0);
  const InputShaper c = zv.convolve(zv);
  ASSERT_EQ(c.size(), 3);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(c.times()[i], zvd.times()[i], 1e-15);
    EXPECT_NEAR(c.amplitudes()[i], zvd.amplitudes()[i], 1e-15);
  }
  // Two modes: cancels both.
  const InputShaper a(ShaperKind::zv, 1.0, 0.02), b(ShaperKind::zvd, 3.3, 0.01);
  const InputShaper ab = a.convolve(b);
  EXPECT_EQ(ab.size(), 6);
  double sum = 0.0;
  for (double x : ab.amplitudes()) sum += x;
  EXPECT_NEAR(sum, 1.0, 1e-15);
  EXPECT_LT(ab.sensitivity(Eigen::VectorXd::Constant(1, 1.0), 0.02)[0], 1e-14);
  EXPECT_LT(ab.sensitivity(Eigen::VectorXd::Constant(1, 3.3), 0.01)[0], 1e-14);
}

TEST(InputShaper, BadParametersNameTheArgument) {
  auto message = [](auto f) {
    try {
      f();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message([] { shaper_kind_from_name("zvx"); }).find("kind"), std::string::npos);
  EXPECT_NE(message([] { InputShaper(ShaperKind::zv, -1.0); }).find("frequency_hz"), std::string::npos);
  EXPECT_NE(message([] { InputShaper(ShaperKind::zv, 1.0, 1.0); }).find("damping_ratio"), std::string::npos);
  EXPECT_NE(message([] { InputShaper(ShaperKind::ei, 1.0, 0.0, 0.0); }).find("tolerance"), std::string::npos);
  EXPECT_NE(message([] { InputShaper::from_impulses({0.0, 0.5}, {0.5, 0.6}); }).find("amplitudes"),
            std::string::npos);
  EXPECT_NE(message([] { InputShaper::from_impulses({0.5, 0.5}, {0.5, 0.5}); }).find("times[1]"),
            std::string::npos);
}

TEST(ShapedProfile, ValuesRatesAndBreakpoints) {
  const InputShaper zvd(ShaperKind::zvd, 1.0);  // 1/4, 1/2, 1/4 at 0, 0.5, 1
  const Shaped s = shape(zvd, Step{2.0, 0.1});
  EXPECT_EQ(profile_value(s, 0.05), 0.0);
  EXPECT_DOUBLE_EQ(profile_value(s, 0.1), 0.5);
  EXPECT_DOUBLE_EQ(profile_value(s, 0.61), 1.5);
  EXPECT_DOUBLE_EQ(profile_value(s, 1.1), 2.0);
  const std::vector<double> b = breakpoints(TorqueInput(s));
  ASSERT_EQ(b.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(b[i], 0.1 + 0.5 * i, 1e-15);
    // Right-continuous at its own breakpoints despite the rounding of t − t_i;
    // the left limit (one ulp before) is the old value.
    EXPECT_DOUBLE_EQ(profile_value(s, b[i]), 0.5 * (i == 1 ? 3 : i == 2 ? 4 : 1));
    EXPECT_DOUBLE_EQ(profile_value(s, std::nextafter(b[i], 0.0)), 0.5 * (i == 1 ? 1 : i == 2 ? 3 : 0));
  }
  // Table ramp 0 → 1 over [0, 1]: the shaped rate is the weighted slopes.
  const Shaped r = shape(zvd, Table{{0.0, 1.0}, {0.0, 1.0}});
  EXPECT_DOUBLE_EQ(profile_rate(r, 0.25), 0.25);
  EXPECT_DOUBLE_EQ(profile_rate(r, 0.75), 0.75);
  EXPECT_DOUBLE_EQ(profile_rate(r, 1.25), 0.75);
  EXPECT_DOUBLE_EQ(profile_rate(r, 2.5), 0.0);
  // Sine: exact derivative.
  const Sine sine{1.5, 0.7, 0.3, 0.0};
  const double w = 2 * M_PI * 0.7;
  EXPECT_NEAR(profile_rate(sine, 0.4), 1.5 * w * std::cos(w * 0.4 + 0.3), 1e-14);
  // Shaping nests: the shaped of a shaped is the convolved shaper.
  const InputShaper zv(ShaperKind::zv, 1.0);
  const Shaped nested = shape(zv, shape(zv, Step{1.0}));
  const Shaped direct = shape(zv.convolve(zv), Step{1.0});
  for (double t : {0.0, 0.3, 0.5, 0.7, 1.0, 1.2}) EXPECT_DOUBLE_EQ(profile_value(nested, t), profile_value(direct, t));
  // A torque source: the copy shares the base.
  const TorqueInput copy = TorqueInput(s);
  EXPECT_EQ(std::get<Shaped>(copy).base.get(), s.base.get());
}

TEST(ShapedTrajectory, IsTheWeightedSumOfShiftedMotions) {
  const Eigen::Vector2d a(0.0, 1.0), b(0.5, -0.3);
  for (Interpolation kind : {Interpolation::quintic, Interpolation::cubic}) {
    JointTrajectory::Matrix pts(3, 2);
    pts << 0.0, 1.0, 0.4, 0.2, 0.5, -0.3;
    const JointTrajectory tr = JointTrajectory::via_points(Eigen::Vector3d(0.0, 0.7, 1.5), pts, kind);
    const InputShaper s = InputShaper(ShaperKind::zv, 1.3, 0.05).convolve(InputShaper(ShaperKind::zvd, 2.9));
    const JointTrajectory sh = shape(s, tr);
    EXPECT_NEAR(sh.end_time(), tr.end_time() + s.duration(), 1e-14);
    for (double t = 0.0; t <= sh.end_time(); t += 0.0137)
      for (int j = 0; j < 2; ++j) {
        double p = 0, v = 0, acc = 0;
        for (int i = 0; i < s.size(); ++i) {
          double pi, vi, ai;
          tr.evaluate_joint(t - s.times()[i], j, pi, vi, ai);
          p += s.amplitudes()[i] * pi;
          v += s.amplitudes()[i] * vi;
          acc += s.amplitudes()[i] * ai;
        }
        double ps, vs, as;
        sh.evaluate_joint(t, j, ps, vs, as);
        EXPECT_NEAR(ps, p, 1e-12);
        EXPECT_NEAR(vs, v, 1e-11);
        if (kind == Interpolation::quintic) EXPECT_NEAR(as, acc, 1e-9);
      }
  }
  JointTrajectory::Matrix p(2, 1), v(2, 1);
  p << 0.0, 1.0;
  v << 0.0, 1.0;
  const JointTrajectory moving(Eigen::Vector2d(0.0, 1.0), p, v, {}, Interpolation::cubic);
  EXPECT_THROW(shape(InputShaper(ShaperKind::zv, 1.0), moving), std::invalid_argument);
}

TEST(ReferenceTracking, ShapedStepOnTheDampedOscillatorLeavesNoResidual) {
  // J θ̈ = kp (r − θ) + kd (ṙ − θ̇): a damped oscillator driven by the
  // reference. A ZV shaper on (ω_n, ζ) puts θ at rest on the target after
  // its last impulse; the unshaped step rings.
  const RigidRod rod;
  const Arm arm = rod.arm();
  const double J = rod.inertia(), kp = 4.0, kd = 0.3;
  const double wn = std::sqrt(kp / J), zeta = kd / (2 * std::sqrt(kp * J));
  const InputShaper zv(ShaperKind::zv, wn / (2 * M_PI), zeta);
  JointPD shaped{kp, kd};
  shaped.reference = TorqueProfile(shape(zv, Step{0.5}));
  JointPD step{kp, kd};
  step.reference = TorqueProfile(Step{0.5});
  const Trajectory a = simulate(arm, JointTorques({shaped}), options(4.0, 1e-3));
  const Trajectory b = simulate(arm, JointTorques({step}), options(4.0, 1e-3));
  double residual_shaped = 0.0, residual_step = 0.0;
  for (Eigen::Index k = 0; k < a.t.size(); ++k)
    if (a.t[k] > zv.duration() + 1e-9) {
      residual_shaped = std::max(residual_shaped, std::abs(a.q(k, 0) - 0.5) + std::abs(a.qd(k, 0)));
      residual_step = std::max(residual_step, std::abs(b.q(k, 0) - 0.5));
    }
  EXPECT_LT(residual_shaped, 1e-10);
  EXPECT_GT(residual_step, 1e-2);
}

TEST(ReferenceTracking, TrajectoryTargetUsesTheReferenceRate) {
  // τ = kp (θ_ref − θ) + kd (θ̇_ref − θ̇) at a known state.
  const JointTrajectory tr =
      JointTrajectory::rest_to_rest(Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(1.0, -2.0), 2.0);
  JointPD pd{3.0, 0.5};
  pd.joint = 1;
  pd.trajectory = std::make_shared<const JointTrajectory>(tr);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(3), qd = Eigen::VectorXd::Zero(3);
  q[1] = 0.1;
  qd[1] = -0.2;
  Eigen::VectorXd th(2), thd(2), thdd(2);
  tr.evaluate(0.7, th, thd, thdd);
  EXPECT_NEAR(torque_value(pd, 0.7, q, qd), 3.0 * (th[1] - 0.1) + 0.5 * (thd[1] + 0.2), 1e-14);
  // Held after the end, at rest.
  EXPECT_NEAR(torque_value(pd, 5.0, q, qd), 3.0 * (-2.0 - 0.1) + 0.5 * 0.2, 1e-14);
  // Breakpoints: start and end of the motion.
  EXPECT_EQ(breakpoints(TorqueInput(pd)), (std::vector<double>{0.0, 2.0}));
  // A trajectory of the wrong number of joints is refused, naming the field.
  JointTorques torques({Constant{}, Constant{}, pd});
  try {
    torques.validate(3);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("torques[2].target"), std::string::npos);
  }
}

TEST(StateFeedback, EvaluatesTheLawAndChecksShapes) {
  Eigen::MatrixXd K(2, 4);
  K << 1, 2, 3, 4, 5, 6, 7, 8;
  StateFeedback::RowMatrix ref(2, 4);
  ref << 0, 0, 0, 0, 2, 4, 6, 8;
  const StateFeedback f(K, {1.0, 3.0}, ref, {Constant{0.5}, Step{1.0, 2.0}});
  Eigen::VectorXd q(2), qd(2), tau(2);
  q << 1, 1;
  qd << 1, 1;
  // t = 2: x_ref = half of the last row, τ_ff = (0.5, 1).
  f.evaluate(2.0, q, qd, tau);
  const Eigen::Vector4d e(1 - 1, 1 - 2, 1 - 3, 1 - 4);
  EXPECT_NEAR(tau[0], 0.5 - K.row(0).dot(e), 1e-14);
  EXPECT_NEAR(tau[1], 1.0 - K.row(1).dot(e), 1e-14);
  EXPECT_EQ(f.breakpoints(), (std::vector<double>{1.0, 2.0, 3.0}));
  EXPECT_NO_THROW(f.validate(2, 2));
  try {
    f.validate(2, 3);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("torques.K"), std::string::npos);
  }
  EXPECT_THROW(StateFeedback(K, Eigen::VectorXd::Zero(3)), std::invalid_argument);
  EXPECT_THROW(StateFeedback(K, {}, {Constant{}}), std::invalid_argument);
}

TEST(StateFeedback, PDAsStateFeedbackMatchesJointPD) {
  // K = [kp, kd] on the rigid rod reproduces JointPD to the last bit of the
  // integrator's arithmetic (same torques at every stage).
  const RigidRod rod;
  const Arm arm = rod.arm();
  Eigen::MatrixXd K(1, 2);
  K << 4.0, 0.3;
  const JointTorques feedback(std::make_shared<const StateFeedback>(K, Eigen::Vector2d(0.5, 0.0)));
  const Trajectory a = simulate(arm, feedback, options(2.0, 1e-3));
  const Trajectory b = simulate(arm, JointTorques({JointPD{4.0, 0.3, 0.5}}), options(2.0, 1e-3));
  EXPECT_LT((a.q - b.q).cwiseAbs().maxCoeff(), 1e-13);
  EXPECT_LT((a.tau - b.tau).cwiseAbs().maxCoeff(), 1e-12);
}
