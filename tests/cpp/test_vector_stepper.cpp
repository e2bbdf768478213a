// VectorStepper and EnvBatch (the engine of flexarm.envs) against simulate()
// with the same torques as a zero-order-hold Table, and their bookkeeping:
// clipping, action delay, divergence, thread independence.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include "flexarm/env_batch.hpp"
#include "flexarm/simulate.hpp"
#include "flexarm/vector_stepper.hpp"

using namespace flexarm;

namespace {

Arm two_link(double ei = 1.0) {
  Link a{0.5, 0.2, ei, 2};
  return Arm({a, a}, {Hub{0.0, 0.1, 0.0, 0.5}, Hub{1.0, 0.1, 0.0, 0.5}}, Payload{0.1, 0.0005});
}

double torque_at(int step, int joint) { return 0.3 * std::sin(0.7 * step + joint) ; }

}  // namespace

namespace {

// The stepper's copy 0 against simulate() with the applied torques as a hold table, same method and step.
void expect_equals_simulate(Method method) {
  const Arm arm = two_link();
  VectorStepperOptions o;
  o.control_dt = 0.01;
  o.method = method;
  VectorStepper v(arm, 2, o);
  Eigen::VectorXd q0 = Eigen::VectorXd::Zero(arm.dof()), qd0 = q0;
  q0[0] = 0.3;
  v.reset(0, std::make_shared<const Arm>(arm), q0, qd0);
  v.reset(1, std::make_shared<const Arm>(two_link(2.0)), q0, qd0);
  const int K = 25, m = v.substeps(0);
  EXPECT_GT(v.substeps(1), m);  // the stiffer copy chose its own, smaller substep
  std::vector<double> times;
  std::vector<std::vector<double>> values(2);
  RowMatrix tau(2, 2);
  std::vector<Eigen::VectorXd> states;
  for (int k = 0; k < K; ++k) {
    for (int j = 0; j < 2; ++j) tau(0, j) = tau(1, j) = torque_at(k, j);
    times.push_back(static_cast<double>(k * m) * v.substep(0));
    for (int j = 0; j < 2; ++j) values[j].push_back(tau(0, j));
    v.step(tau);
    states.push_back(v.state(0));
  }
  Table t0{times, values[0], true}, t1{times, values[1], true};
  SimulationOptions so;
  so.dt = v.substep(0);
  so.t_end = K * m * so.dt;
  so.record_every = m;
  so.q0 = q0;
  so.method = method;
  const Trajectory tr = simulate(arm, JointTorques({t0, t1}), so);
  ASSERT_EQ(tr.t.size(), K + 1);
  for (int k = 0; k < K; ++k)
    for (int i = 0; i < arm.dof(); ++i) {
      EXPECT_NEAR(tr.q(k + 1, i), states[k][i], 1e-12 * (1.0 + std::abs(states[k][i])));
      EXPECT_NEAR(tr.qd(k + 1, i), states[k][arm.dof() + i], 1e-11 * (1.0 + std::abs(states[k][arm.dof() + i])));
    }
}

}  // namespace

TEST(VectorStepper, EqualsSimulateWithAHoldTableToRoundOff) { expect_equals_simulate(Method::rk4); }

TEST(VectorStepper, GeneralizedAlphaEqualsSimulateWithAHoldTable) { expect_equals_simulate(Method::generalized_alpha); }

TEST(JointTorques, ClippedSourcesClampToTheLimitsAndDropSaturatedGradients) {
  const JointTorques pd({JointPD{10.0, 1.0, 0.0}, Constant{-3.0}});
  const JointTorques c = pd.clipped(Eigen::Vector2d(0.5, std::numeric_limits<double>::infinity()));
  Eigen::VectorXd q = Eigen::VectorXd::Zero(2), qd = q, tau(2);
  q[0] = -1.0;  // kp (0 - q) = 10 > 0.5: saturated
  c.evaluate(0.0, q, qd, tau);
  EXPECT_EQ(tau[0], 0.5);
  EXPECT_EQ(tau[1], -3.0);  // no limit on joint 1
  Eigen::MatrixXd dq(2, 2), dqd(2, 2);
  c.gradient(0.0, q, qd, dq, dqd);
  EXPECT_EQ(dq(0, 0), 0.0);
  q[0] = -0.01;  // 0.1 < 0.5: not saturated, the PD's own gradient
  c.evaluate(0.0, q, qd, tau);
  EXPECT_DOUBLE_EQ(tau[0], 0.1);
  c.gradient(0.0, q, qd, dq, dqd);
  EXPECT_EQ(dq(0, 0), -10.0);
  EXPECT_EQ(dqd(0, 0), -1.0);
  EXPECT_THROW(pd.clipped(Eigen::Vector2d(0.0, 1.0)), std::invalid_argument);
  EXPECT_THROW(pd.clipped(Eigen::Vector3d(1.0, 1.0, 1.0)), std::invalid_argument);
}

TEST(VectorStepper, ThreadsDoNotChangeABit) {
  RowMatrix out[2];
  for (int threads : {1, 2}) {
    VectorStepperOptions o;
    o.threads = threads;
    VectorStepper v(two_link(), 4, o);
    for (int k = 0; k < 4; ++k) {
      Eigen::VectorXd q = Eigen::VectorXd::Zero(6);
      q[0] = 0.1 * k;
      v.reset(k, std::make_shared<const Arm>(two_link(1.0 + k)), q, Eigen::VectorXd::Zero(6));
    }
    RowMatrix tau = RowMatrix::Constant(4, 2, 0.2);
    for (int s = 0; s < 10; ++s) v.step(tau);
    out[threads - 1] = v.outputs();
  }
  EXPECT_TRUE(out[0] == out[1]);
}

TEST(VectorStepper, AfterRunsOncePerAdvancedCopyOnItsFilledRow) {
  for (int threads : {1, 2}) {
    VectorStepperOptions o;
    o.threads = threads;
    const int C = 9;
    VectorStepper v(two_link(), C, o);
    const auto arm = std::make_shared<const Arm>(two_link());
    for (int k = 0; k < C; ++k) v.reset(k, arm, Eigen::VectorXd::Constant(6, 0.01 * k), Eigen::VectorXd::Zero(6));
    std::vector<char> active(C, 1);
    active[3] = active[7] = 0;
    std::vector<int> calls(C, 0);
    RowMatrix seen = RowMatrix::Zero(C, v.width());
    const RowMatrix tau = RowMatrix::Constant(C, 2, 0.2);
    v.step(tau, active, [&](int k) {
      ++calls[k];
      seen.row(k) = v.outputs().row(k);
    });
    for (int k = 0; k < C; ++k) {
      EXPECT_EQ(calls[k], active[k] ? 1 : 0) << "copy " << k;
      if (active[k]) EXPECT_TRUE(seen.row(k) == v.outputs().row(k));
      EXPECT_EQ(v.control_steps(k), active[k] ? 1 : 0);
    }
  }
}

TEST(VectorStepper, ResetWithTheSameArmKeepsTheChosenSubstepsAndTheResults) {
  const auto arm = std::make_shared<const Arm>(two_link());
  const Eigen::VectorXd q = Eigen::VectorXd::Constant(6, 0.02), z = Eigen::VectorXd::Zero(6);
  const RowMatrix tau = RowMatrix::Constant(1, 2, 0.3);
  VectorStepper fresh(two_link(), 1, VectorStepperOptions{});
  fresh.reset(0, std::make_shared<const Arm>(two_link()), q, z);
  for (int s = 0; s < 5; ++s) fresh.step(tau);
  VectorStepper again(two_link(), 1, VectorStepperOptions{});
  again.reset(0, arm, z, z);
  again.step(tau);
  again.reset(0, arm, q, z);  // the same arm: the choice is reused
  for (int s = 0; s < 5; ++s) again.step(tau);
  EXPECT_EQ(again.substeps(0), fresh.substeps(0));
  EXPECT_TRUE(again.outputs() == fresh.outputs());
  again.reset(0, arm, q, z, 1);  // given, then chosen again
  EXPECT_EQ(again.substeps(0), 1);
  again.reset(0, arm, q, z);
  EXPECT_EQ(again.substeps(0), fresh.substeps(0));
  again.reset(0, std::make_shared<const Arm>(two_link(100.0)), q, z);  // stiffer: more substeps
  EXPECT_GT(again.substeps(0), fresh.substeps(0));
}

TEST(VectorStepper, DivergenceStopsOnlyThatCopyWithTheReason) {
  VectorStepperOptions o;
  o.control_dt = 0.05;
  VectorStepper v(two_link(), 2, o);
  const Eigen::VectorXd z = Eigen::VectorXd::Zero(6);
  v.reset(0, std::make_shared<const Arm>(two_link()), z, z, 1);  // 1 substep: 3x the stable step
  v.reset(1, std::make_shared<const Arm>(two_link()), z, z);
  RowMatrix tau = RowMatrix::Constant(2, 2, 0.5);
  for (int s = 0; s < 100 && v.status(0) == VectorStepper::ok; ++s) v.step(tau);
  EXPECT_EQ(v.status(0), VectorStepper::diverged);
  EXPECT_NE(v.error(0).find("diverged"), std::string::npos);
  EXPECT_EQ(v.status(1), VectorStepper::ok);
  EXPECT_TRUE(v.state(1).allFinite());
  RowMatrix bad = tau;
  bad(1, 0) = std::nan("");
  EXPECT_THROW(v.step(bad), std::invalid_argument);
}

TEST(EnvBatch, ClipsAndDelaysTheActions) {
  const Arm arm = two_link();
  VectorStepperOptions o;
  EnvSpec spec;
  spec.torque_limits = Eigen::Vector2d(0.5, 0.5);
  spec.action_delay = 2;
  spec.obs_columns = {0, 1};
  EnvBatch e(arm, 1, o, spec);
  const Eigen::VectorXd z = Eigen::VectorXd::Zero(6);
  e.reset(0, std::make_shared<const Arm>(arm), z, z, Eigen::Vector2d(0.1, 0.2), 7);
  RowMatrix a(1, 2);
  const double cmds[3][2] = {{2.0, -3.0}, {0.1, 0.2}, {-0.3, 0.4}};
  const int tau_col = 2 * arm.dof();
  for (int s = 0; s < 3; ++s) {
    a << cmds[s][0], cmds[s][1];
    e.step(a);
    const auto row = e.stepper().outputs().row(0);
    if (s < 2) {  // the first two steps apply the zeros in the delay line
      EXPECT_EQ(row[tau_col], 0.0);
      EXPECT_EQ(row[tau_col + 1], 0.0);
    } else {  // then the first command, clipped to the limits
      EXPECT_EQ(row[tau_col], 0.5);
      EXPECT_EQ(row[tau_col + 1], -0.5);
    }
  }
  EXPECT_EQ(e.steps(0), 3);
  RowMatrix wrong(1, 3);
  wrong.setZero();
  EXPECT_THROW(e.step(wrong), std::invalid_argument);
}

TEST(TorqueInputs, HoldTableIsPiecewiseConstantAndSwitchesOnItsTimes) {
  const Table t{{0.0, 0.5, 1.0}, {1.0, -2.0, 3.0}, true};
  EXPECT_EQ(profile_value(t, -1.0), 1.0);
  EXPECT_EQ(profile_value(t, 0.0), 1.0);
  EXPECT_EQ(profile_value(t, std::nextafter(0.5, 0.0)), 1.0);  // left of a switch: the old value
  EXPECT_EQ(profile_value(t, 0.5), -2.0);                       // right-continuous
  EXPECT_EQ(profile_value(t, 0.99), -2.0);
  EXPECT_EQ(profile_value(t, 7.0), 3.0);
  EXPECT_EQ(profile_rate(t, 0.7), 0.0);
  EXPECT_EQ(profile_breakpoints(t), (std::vector<double>{0.0, 0.5, 1.0}));
  const Table linear{{0.0, 1.0}, {0.0, 2.0}};
  EXPECT_DOUBLE_EQ(profile_value(linear, 0.25), 0.5);  // the default still interpolates
}

TEST(Arm, TorqueLimitsAreValidatedAndReported) {
  const Arm arm = two_link();
  EXPECT_EQ(arm.torque_limits(), Eigen::Vector2d(0.5, 0.5));
  EXPECT_TRUE(std::isinf(Hub{}.torque_limit));
  for (double bad : {0.0, -1.0, std::nan("")}) {
    Hub h{0.0, 0.1, 0.0, bad};
    try {
      h.validate("hubs[0]");
      ADD_FAILURE() << "accepted torque_limit " << bad;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("hubs[0].torque_limit"), std::string::npos);
    }
  }
}
