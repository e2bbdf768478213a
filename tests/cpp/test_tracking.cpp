// Flexible inverse dynamics, joint trajectories and inverse kinematics.
// References: the textbook rigid 2R inverse dynamics (uniform rods, tip
// payload, gravity) written out here independently of the library;
// convergence of the flexible torques to the rigid ones as EI grows;
// forward dynamics driven by the computed torques; IK/FK round trips.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "flexarm/dynamics.hpp"
#include "flexarm/inverse_kinematics.hpp"
#include "flexarm/joint_trajectory.hpp"
#include "flexarm/kinematics.hpp"
#include "flexarm/tracking.hpp"
#include "flexarm/validation.hpp"

using namespace flexarm;

namespace {

Arm two_link(double EI_scale, int modes0, int modes1, double payload, double g) {
  Link a = Link::rectangular(0.3, 0.04, 0.02, 200e9, 7800.0, modes0);
  Link b = Link::rectangular(0.4, 0.04, 0.02, 200e9, 7800.0, modes1);
  a.flexural_rigidity *= EI_scale;
  b.flexural_rigidity *= EI_scale;
  return Arm({a, b}, {Hub{}, Hub{}}, Payload{payload, 0.0}, Eigen::Vector2d(0.0, -g));
}

// Textbook 2R arm of uniform rods (masses m1, m2, lengths l1, l2) with a point
// payload mp at the tip, gravity g along −y: τ = M(θ)θ̈ + h(θ, θ̇) + G(θ).
Eigen::Vector2d textbook_2r(double m1, double m2, double mp, double l1, double l2, double g,
                            const Eigen::Vector2d& th, const Eigen::Vector2d& thd, const Eigen::Vector2d& thdd) {
  const double c2 = std::cos(th[1]), s2 = std::sin(th[1]);
  const double c1 = std::cos(th[0]), c12 = std::cos(th[0] + th[1]);
  const double M11 = m1 * l1 * l1 / 3 + m2 * (l1 * l1 + l2 * l2 / 3 + l1 * l2 * c2) + mp * (l1 * l1 + l2 * l2 + 2 * l1 * l2 * c2);
  const double M12 = m2 * (l2 * l2 / 3 + l1 * l2 * c2 / 2) + mp * (l2 * l2 + l1 * l2 * c2);
  const double M22 = m2 * l2 * l2 / 3 + mp * l2 * l2;
  const double k = (m2 / 2 + mp) * l1 * l2 * s2;
  const double h1 = -k * (2 * thd[0] * thd[1] + thd[1] * thd[1]);
  const double h2 = k * thd[0] * thd[0];
  const double G1 = g * ((m1 / 2 + m2 + mp) * l1 * c1 + (m2 / 2 + mp) * l2 * c12);
  const double G2 = g * (m2 / 2 + mp) * l2 * c12;
  return {M11 * thdd[0] + M12 * thdd[1] + h1 + G1, M12 * thdd[0] + M22 * thdd[1] + h2 + G2};
}

JointTrajectory swing() {
  return JointTrajectory::rest_to_rest(Eigen::Vector2d(-0.3, 1.2), Eigen::Vector2d(0.9, 0.2), 0.5);
}

}  // namespace

TEST(TrajectoryHermite, QuinticRestToRestMatchesClosedForm) {
  JointTrajectory tr = JointTrajectory::rest_to_rest(Eigen::Vector2d(0.0, 1.0), Eigen::Vector2d(2.0, -1.0), 2.0);
  Eigen::VectorXd th(2), thd(2), thdd(2);
  for (double t : {0.0, 0.3, 1.0, 1.7, 2.0}) {
    tr.evaluate(t, th, thd, thdd);
    const double s = t / 2.0;
    const double p = 10 * std::pow(s, 3) - 15 * std::pow(s, 4) + 6 * std::pow(s, 5);
    const double v = (30 * s * s - 60 * std::pow(s, 3) + 30 * std::pow(s, 4)) / 2.0;
    const double a = (60 * s - 180 * s * s + 120 * std::pow(s, 3)) / 4.0;
    EXPECT_NEAR(th[0], 2.0 * p, 1e-14);
    EXPECT_NEAR(th[1], 1.0 - 2.0 * p, 1e-14);
    EXPECT_NEAR(thd[0], 2.0 * v, 1e-13);
    EXPECT_NEAR(thdd[1], -2.0 * a, 1e-12);
  }
}

TEST(TrajectoryHermite, CubicRestToRestAndKnotConditions) {
  JointTrajectory tr = JointTrajectory::rest_to_rest(Eigen::VectorXd::Constant(1, 0.0), Eigen::VectorXd::Constant(1, 1.0), 1.0,
                                                     Interpolation::cubic);
  Eigen::VectorXd th(1), thd(1), thdd(1);
  tr.evaluate(0.25, th, thd, thdd);
  EXPECT_NEAR(th[0], 3 * 0.0625 - 2 * 0.015625, 1e-15);
  EXPECT_NEAR(thdd[0], 6 - 12 * 0.25, 1e-13);
  // Quintic Hermite through arbitrary knot data reproduces it at the knots.
  Eigen::Vector3d t(0.0, 0.4, 1.0);
  JointTrajectory::Matrix p(3, 1), v(3, 1), a(3, 1);
  p << 0.1, -0.5, 2.0;
  v << 1.0, 0.3, -2.0;
  a << -4.0, 7.0, 0.5;
  JointTrajectory q(t, p, v, a, Interpolation::quintic);
  for (int k = 0; k < 3; ++k)
    for (bool left : {false, true}) {
      if ((k == 0 && left) || (k == 2 && !left)) continue;
      q.evaluate(t[k], th, thd, thdd, left);
      EXPECT_NEAR(th[0], p(k, 0), 1e-13);
      EXPECT_NEAR(thd[0], v(k, 0), 1e-12);
      EXPECT_NEAR(thdd[0], a(k, 0), 1e-10);
    }
  // Derivatives are those of the position (central differences mid-piece).
  const double h = 1e-5;
  Eigen::VectorXd p1(1), p2(1), d(1);
  q.evaluate(0.7 - h, p1, d, d);
  q.evaluate(0.7 + h, p2, d, d);
  q.evaluate(0.7, th, thd, thdd);
  EXPECT_NEAR(thd[0], (p2[0] - p1[0]) / (2 * h), 1e-8);
}

TEST(TrajectoryHermite, RejectsBadKnots) {
  JointTrajectory::Matrix p = JointTrajectory::Matrix::Zero(2, 1);
  EXPECT_THROW(JointTrajectory(Eigen::Vector2d(1.0, 0.5), p, p, p, Interpolation::quintic), std::invalid_argument);
  EXPECT_THROW(JointTrajectory(Eigen::Vector2d(0.0, NAN), p, p, p, Interpolation::quintic), std::invalid_argument);
  EXPECT_THROW(JointTrajectory::rest_to_rest(Eigen::Vector2d::Zero(), Eigen::Vector2d::Ones(), 0.0), std::invalid_argument);
  JointTrajectory tr = swing();
  Eigen::VectorXd th(2), thd(2), thdd(2);
  EXPECT_THROW(tr.evaluate(0.6, th, thd, thdd), std::invalid_argument);
}

TEST(Kinematics, TwoLinkIkRoundTripBothElbows) {
  const double l0 = 0.3, l1 = 0.4;
  for (Elbow e : {Elbow::up, Elbow::down})
    for (const Eigen::Vector2d target : {Eigen::Vector2d(0.5, 0.0), Eigen::Vector2d(-0.2, 0.45), Eigen::Vector2d(0.1, -0.15)}) {
      const Eigen::Vector2d th = two_link_ik(l0, l1, target, e);
      EXPECT_TRUE(e == Elbow::down ? th[1] >= 0 : th[1] <= 0);
      EXPECT_LT((rigid_end_effector(Eigen::Vector2d(l0, l1), th) - target).norm(), 1e-14);
    }
  EXPECT_THROW(two_link_ik(l0, l1, Eigen::Vector2d(0.71, 0.0), Elbow::up), std::invalid_argument);
  EXPECT_THROW(two_link_ik(l0, l1, Eigen::Vector2d(0.05, 0.0), Elbow::up), std::invalid_argument);
  try {
    two_link_ik(l0, l1, Eigen::Vector2d(0.8, 0.1), Elbow::down);
  } catch (const std::invalid_argument& err) {
    EXPECT_NE(std::string(err.what()).find("target = (0.8, 0.1)"), std::string::npos) << err.what();
  }
}

TEST(Kinematics, TwoLinkIkMotionMatchesDifferentiatedPath) {
  // p(t) on a circle arc; θ(t) by IK; compare θ̇, θ̈ with central differences.
  auto p = [](double t) { return Eigen::Vector2d(0.45 + 0.1 * std::cos(2 * t), 0.2 + 0.1 * std::sin(3 * t)); };
  auto v = [](double t) { return Eigen::Vector2d(-0.2 * std::sin(2 * t), 0.3 * std::cos(3 * t)); };
  auto a = [](double t) { return Eigen::Vector2d(-0.4 * std::cos(2 * t), -0.9 * std::sin(3 * t)); };
  const double t = 0.37, h = 1e-4;
  JointMotion jm = two_link_ik_motion(0.3, 0.4, p(t), v(t), a(t), Elbow::up);
  const Eigen::Vector2d tp = two_link_ik(0.3, 0.4, p(t + h), Elbow::up), tm = two_link_ik(0.3, 0.4, p(t - h), Elbow::up);
  EXPECT_LT((jm.velocity - (tp - tm) / (2 * h)).norm(), 1e-7);
  EXPECT_LT((jm.acceleration - (tp - 2 * jm.position + tm) / (h * h)).norm(), 1e-5);
  EXPECT_THROW(two_link_ik_motion(0.3, 0.4, Eigen::Vector2d(0.7, 0.0), Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero(), Elbow::up),
               std::invalid_argument);
}

TEST(Kinematics, DlsIkRoundTripThreeLinks) {
  const Eigen::Vector3d lengths(0.3, 0.25, 0.2);
  const Eigen::Vector2d target(0.2, 0.45);
  DlsResult r = dls_ik(lengths, target, Eigen::Vector3d(0.1, 0.1, 0.1));
  EXPECT_LT((rigid_end_effector(lengths, r.theta) - target).norm(), 1e-12);
  EXPECT_LE(r.residual, 1e-12);
  // converged, then polished to round-off (a tolerance stop leaves up to 1e-12 m)
  EXPECT_LT(r.residual, 1e-15);
  DlsOptions loose;
  loose.tolerance = 1e-6;
  EXPECT_LT(dls_ik(lengths, target, Eigen::Vector3d(0.1, 0.1, 0.1), loose).residual, 1e-15);
  EXPECT_THROW(dls_ik(lengths, Eigen::Vector2d(0.8, 0.0), Eigen::Vector3d::Zero()), std::invalid_argument);
  DlsOptions few;
  few.max_iterations = 2;
  EXPECT_THROW(dls_ik(lengths, target, Eigen::Vector3d(0.1, 0.1, 0.1), few), std::runtime_error);
  // Jacobian against finite differences.
  const Eigen::Vector3d th(0.3, -0.7, 1.1);
  const Eigen::Matrix2Xd J = rigid_jacobian(lengths, th);
  for (int k = 0; k < 3; ++k) {
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    d[k] = 1e-6;
    const Eigen::Vector2d fd = (rigid_end_effector(lengths, th + d) - rigid_end_effector(lengths, th - d)) / 2e-6;
    EXPECT_LT((J.col(k) - fd).norm(), 1e-9);
  }
}

TEST(Tracking, RigidLinksGiveTextbookInverseDynamics) {
  for (double payload : {0.0, 1.5})
    for (double g : {0.0, 9.81}) {
      Arm arm = two_link(1.0, 0, 0, payload, g);
      JointTrajectory tr = swing();
      TrackingOptions o;
      o.dt = 0.01;
      TrackingResult r = track(arm, tr, o);
      ASSERT_EQ(r.t.size(), 51);
      const double m1 = arm.link(0).mass(), m2 = arm.link(1).mass();
      double worst = 0.0, scale = 0.0;
      for (Eigen::Index k = 0; k < r.t.size(); ++k) {
        Eigen::VectorXd th(2), thd(2), thdd(2);
        tr.evaluate(r.t[k], th, thd, thdd);
        const Eigen::Vector2d ref = textbook_2r(m1, m2, payload, 0.3, 0.4, g, th, thd, thdd);
        worst = std::max(worst, (r.tau.row(k).transpose() - ref).cwiseAbs().maxCoeff());
        scale = std::max(scale, ref.cwiseAbs().maxCoeff());
        // End effector of the rigid arm equals the commanded path.
        EXPECT_LT((r.end_effector.row(k) - r.commanded_end_effector.row(k)).norm(), 1e-15);
      }
      EXPECT_LT(worst, 1e-10 * std::max(1.0, scale)) << "payload " << payload << " g " << g;
    }
}

TEST(Tracking, StiffLinksConvergeToRigidTorques) {
  // τ_flexible − τ_rigid vanishes as EI grows. The quasi-static part goes
  // like 1/EI; the residual vibration after the jerk steps of the quintic
  // profile (θ''' jumps at both ends) has amplitude ~ jerk/ω³ and its reaction
  // K δ ~ jerk/ω, so the difference shrinks like 1/ω ∝ EI^{-1/2}: a factor
  // 10 per factor 100 in EI.
  Arm rigid = two_link(1.0, 0, 0, 1.0, 9.81);
  TrackingOptions o;
  o.record_every = 1;
  double previous = 0.0;
  for (double scale : {1.0, 100.0, 10000.0}) {
    Arm flex = two_link(scale, 2, 2, 1.0, 9.81);
    JointTrajectory tr = swing();
    o.dt = 0.5 * tracking_step_limit(flex, tr);
    o.dt = 0.5 / std::ceil(0.5 / o.dt);
    o.record_every = static_cast<int>(std::max(1L, std::lround(0.005 / o.dt)));
    TrackingResult rf = track(flex, tr, o);
    TrackingResult rr = track(rigid, tr, o);
    const double diff = (rf.tau - rr.tau).cwiseAbs().maxCoeff();
    std::printf("EI x %g: max torque difference %.6g N m (dt %.3g s)\n", scale, diff, o.dt);
    if (previous > 0) {
      EXPECT_LT(diff, 0.12 * previous) << "EI scale " << scale;
      EXPECT_GT(diff, 0.08 * previous) << "EI scale " << scale;
    }
    previous = diff;
  }
  EXPECT_LT(previous, 0.02);
}

TEST(Tracking, ForwardDynamicsWithComputedTorquesReproducesJointMotion) {
  // Inverse then forward dynamics: drive the full model with τ(t) from
  // track() (interpolated by the same RK4 stages) and compare the joints.
  Arm arm = two_link(1.0, 2, 1, 1.0, 9.81);
  JointTrajectory tr = swing();
  TrackingOptions o;
  // Forward dynamics has the joints free: its RK4 limit is 2.78/ω_max(free).
  o.dt = 0.5 * 2.78 / arm.max_angular_frequency();
  o.dt = 0.5 / std::ceil(0.5 / o.dt);
  o.initial_modes = InitialModes::static_equilibrium;
  // Record at every half step so that every RK4 stage time has its torque.
  const double h = o.dt;
  o.dt = h / 2;
  TrackingResult r = track(arm, tr, o);
  const int N = arm.dof();
  Workspace ws(arm);
  Eigen::VectorXd q = r.q.row(0).transpose(), qd = r.qd.row(0).transpose();
  auto acc = [&](Eigen::Index row, const Eigen::VectorXd& qq, const Eigen::VectorXd& vv) {
    Eigen::VectorXd tau = r.tau.row(row).transpose(), out(N);
    forward_dynamics(arm, ws, qq, vv, tau, out);
    return out;
  };
  double worst = 0.0;
  for (Eigen::Index k = 0; k + 2 < r.t.size(); k += 2) {
    const Eigen::VectorXd a1 = acc(k, q, qd);
    const Eigen::VectorXd q2 = q + 0.5 * h * qd, v2 = qd + 0.5 * h * a1;
    const Eigen::VectorXd a2 = acc(k + 1, q2, v2);
    const Eigen::VectorXd q3 = q + 0.5 * h * v2, v3 = qd + 0.5 * h * a2;
    const Eigen::VectorXd a3 = acc(k + 1, q3, v3);
    const Eigen::VectorXd q4 = q + h * v3, v4 = qd + h * a3;
    const Eigen::VectorXd a4 = acc(k + 2, q4, v4);
    q += h / 6 * (qd + 2 * v2 + 2 * v3 + v4);
    qd += h / 6 * (a1 + 2 * a2 + 2 * a3 + a4);
    worst = std::max(worst, (q.head(2) - r.q.row(k + 2).head(2).transpose()).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 1e-9);
  // And the modal coordinates agree with the tracker's.
  EXPECT_LT((q.tail(N - 2) - r.q.row(r.t.size() - 1).tail(N - 2).transpose()).cwiseAbs().maxCoeff(),
            1e-6 * r.q.rightCols(N - 2).cwiseAbs().maxCoeff() + 1e-12);
}

TEST(Tracking, StaticStartIsEquilibriumUnderGravity) {
  Arm arm = two_link(1.0, 2, 2, 5.0, 9.81);
  JointTrajectory tr = swing();
  TrackingOptions o;
  o.dt = 1e-4;
  o.t_end = 0.01;
  TrackingResult r = track(arm, tr, o);
  // At rest at t = 0: K δ + G_δ = 0 and δ̈ = 0.
  Eigen::VectorXd q = r.q.row(0).transpose();
  Eigen::VectorXd f = inverse_dynamics(arm, q, Eigen::VectorXd::Zero(arm.dof()), Eigen::VectorXd::Zero(arm.dof()));
  EXPECT_LT(f.tail(4).cwiseAbs().maxCoeff(), 1e-9 * f.head(2).cwiseAbs().maxCoeff());
  EXPECT_LT(r.qdd.row(0).tail(4).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_GT(r.q.row(0).tail(4).cwiseAbs().maxCoeff(), 1e-6);
  // Zero start: δ(0) = 0.
  o.initial_modes = InitialModes::zero;
  TrackingResult z = track(arm, tr, o);
  EXPECT_EQ(z.q.row(0).tail(4).cwiseAbs().maxCoeff(), 0.0);
}

TEST(Tracking, RejectsUnstableStepAndBadOptions) {
  Arm arm = two_link(1.0, 2, 2, 1.0, 0.0);
  JointTrajectory tr = swing();
  TrackingOptions o;
  const double limit = tracking_step_limit(arm, tr);
  o.dt = 1.01 * limit;
  try {
    track(arm, tr, o);
    FAIL() << "expected invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("dt ="), std::string::npos);
    EXPECT_NE(std::string(e.what()).find(detail::format_value(limit)), std::string::npos) << e.what();
  }
  o.dt = -1;
  EXPECT_THROW(track(arm, tr, o), std::invalid_argument);
  o.dt = 1e-4;
  o.t_end = 2.0;
  EXPECT_THROW(track(arm, tr, o), std::invalid_argument);
  JointTrajectory three = JointTrajectory::rest_to_rest(Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones(), 1.0);
  o.t_end = NAN;
  EXPECT_THROW(track(arm, three, o), std::invalid_argument);
}
