// The batch thread pool (batch.hpp): every case runs exactly once, errors are
// kept per case, results are bit-identical to simulate() of each case alone
// whatever the number of threads, and cancellation stops the pool.
#include <gtest/gtest.h>

#include <atomic>
#include <algorithm>
#include <chrono>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "flexarm/batch.hpp"
#include "flexarm/simulate.hpp"

using namespace flexarm;

namespace {

Arm make_arm(int n, int modes, double payload = 0.1, double damping = 0.0) {
  std::vector<Link> links;
  std::vector<Hub> hubs;
  for (int i = 0; i < n; ++i) {
    Link l;
    l.length = 0.5;
    l.mass_per_length = 0.2;
    l.flexural_rigidity = 1.0;
    l.modes = modes;
    if (damping > 0.0) l.damping_ratio = {damping};
    links.push_back(l);
    hubs.push_back(Hub{i == 0 ? 0.0 : 1.0, 0.1, 0.01 * i});
  }
  return Arm(links, hubs, Payload{payload, 0.0005});
}

SimulationOptions options(double t_end, double dt, Method method = Method::rk4, int record_every = 1) {
  SimulationOptions o;
  o.t_end = t_end;
  o.dt = dt;
  o.method = method;
  o.record_every = record_every;
  return o;
}

void expect_identical(const Trajectory& a, const Trajectory& b, const std::string& what) {
  SCOPED_TRACE(what);
  ASSERT_EQ(a.t.size(), b.t.size());
  // Bit-identical, not close: the same operations in the same order.
  EXPECT_TRUE((a.t.array() == b.t.array()).all());
  EXPECT_TRUE((a.q.array() == b.q.array()).all());
  EXPECT_TRUE((a.qd.array() == b.qd.array()).all());
  EXPECT_TRUE((a.tau.array() == b.tau.array()).all());
  EXPECT_TRUE((a.energy.array() == b.energy.array()).all());
  EXPECT_TRUE((a.end_effector.array() == b.end_effector.array()).all());
  EXPECT_TRUE((a.tip_deflections.array() == b.tip_deflections.array()).all());
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_EQ(a.rejected_steps, b.rejected_steps);
  EXPECT_EQ(a.evaluations, b.evaluations);
  EXPECT_EQ(a.method, b.method);
}

}  // namespace

TEST(BatchThreads, ResolvesZeroAndCapsAtCases) {
  const int hw = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  EXPECT_EQ(batch_threads(0, 1000), hw);
  EXPECT_EQ(batch_threads(3, 1000), 3);
  EXPECT_EQ(batch_threads(8, 2), 2);
  EXPECT_EQ(batch_threads(4, 0), 1);
  try {
    batch_threads(-1, 10);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("threads"), std::string::npos);
  }
}

TEST(BatchRunCases, EveryCaseOnceAndErrorsPerCase) {
  for (int threads : {1, 2, 4}) {
    const std::size_t count = 101;
    std::vector<std::atomic<int>> visits(count);
    std::vector<int> worker_of(count, -1);
    BatchOptions o;
    o.threads = threads;
    const auto errors = run_cases(
        count,
        [&](std::size_t k, int worker, const std::atomic<bool>&) {
          ++visits[k];
          worker_of[k] = worker;
          if (k % 7 == 3) throw std::domain_error("case " + std::to_string(k) + " failed");
          if (k == 50) throw 42;  // not a std::exception
        },
        o);
    ASSERT_EQ(errors.size(), count);
    for (std::size_t k = 0; k < count; ++k) {
      EXPECT_EQ(visits[k].load(), 1) << "case " << k;
      EXPECT_GE(worker_of[k], 0);
      EXPECT_LT(worker_of[k], threads);
      if (k % 7 == 3)
        EXPECT_EQ(errors[k], "case " + std::to_string(k) + " failed");
      else if (k == 50)
        EXPECT_NE(errors[k].find("not a std::exception"), std::string::npos);
      else
        EXPECT_TRUE(errors[k].empty()) << errors[k];
    }
  }
  EXPECT_TRUE(run_cases(0, [](std::size_t, int, const std::atomic<bool>&) { FAIL(); }).empty());
}

TEST(BatchRunCases, PollExceptionCancelsAndIsRethrown) {
  std::atomic<int> started{0};
  BatchOptions o;
  o.threads = 2;
  o.poll_period = std::chrono::milliseconds(5);
  int polls = 0;
  o.poll = [&] {
    if (++polls == 3) throw std::runtime_error("interrupted by the user");
  };
  try {
    run_cases(
        1000,
        [&](std::size_t, int, const std::atomic<bool>& cancelled) {
          ++started;
          // A long case that checks the flag, as simulate() does through its poll.
          for (int i = 0; i < 2000 && !cancelled.load(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(1));
          if (cancelled.load()) throw BatchCancelled();
        },
        o);
    FAIL() << "expected the poll's exception";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "interrupted by the user");
  }
  EXPECT_LE(started.load(), 4);  // the remaining cases were skipped
}

TEST(BatchSimulate, BitIdenticalToOneByOneForAnyThreadCount) {
  const std::vector<Arm> arms = {make_arm(2, 2), make_arm(2, 3, 0.3, 0.02), make_arm(3, 1), make_arm(1, 0)};
  std::vector<BatchCase> cases;
  for (const Arm& arm : arms) {
    const int n = arm.n_links();
    std::vector<std::vector<TorqueInput>> sets(3);
    for (int i = 0; i < n; ++i) {
      sets[0].push_back(BangBang{1.0 / (i + 1), 0.05, 0.1});
      sets[1].push_back(Sine{0.3, 2.0 + i, 0.1 * i, 0.05});
      sets[2].push_back(JointPD{5.0, 0.5, 0.2 * (i + 1), TorqueProfile(Step{0.1, 0.02}), -1});
    }
    for (int s = 0; s < 3; ++s) {
      SimulationOptions o = options(0.15, 1e-4, s == 1 ? Method::dopri5 : Method::rk4, 1 + s);
      if (s == 2) {
        o.method = Method::semi_implicit_euler;
        o.dt = 5e-5;
        o.q0 = Eigen::VectorXd::Constant(arm.dof(), 0.01);
        o.qd0 = Eigen::VectorXd::Constant(arm.dof(), -0.02);
      }
      cases.push_back(BatchCase{&arm, JointTorques(sets[s]), o});
    }
  }
  std::vector<Trajectory> alone;
  for (const BatchCase& c : cases) alone.push_back(simulate(*c.arm, c.torques, c.options));

  for (int threads : {1, 2, 3, 0}) {
    BatchOptions o;
    o.threads = threads;
    const auto results = simulate_batch(cases, o);
    ASSERT_EQ(results.size(), cases.size());
    for (std::size_t k = 0; k < cases.size(); ++k) {
      ASSERT_TRUE(results[k].ok()) << results[k].error;
      expect_identical(results[k].trajectory, alone[k],
                       "case " + std::to_string(k) + ", threads " + std::to_string(threads));
    }
  }
}

TEST(BatchSimulate, FailedCasesKeepTheirMessageAndOthersRun) {
  const Arm arm = make_arm(2, 2);
  const JointTorques torques({BangBang{1.0, 0.05, 0.1}, Constant{0.1}});
  std::vector<BatchCase> cases;
  cases.push_back({&arm, torques, options(0.1, 1e-4)});
  cases.push_back({&arm, torques, options(0.1, 1.0)});  // above the stability limit
  // A joint PD far too stiff for the step: the state blows up.
  SimulationOptions unchecked_step = options(0.1, 1e-4);
  unchecked_step.check_stability = false;  // the check sees the gain and would refuse the step
  cases.push_back({&arm, JointTorques({JointPD{1e9, 0.0, 0.1, std::nullopt, -1}, Constant{0.0}}), unchecked_step});
  SimulationOptions bad_q0 = options(0.1, 1e-4);
  bad_q0.q0 = Eigen::VectorXd::Zero(3);
  cases.push_back({&arm, torques, bad_q0});
  cases.push_back({&arm, JointTorques({Constant{1.0}}), options(0.1, 1e-4)});  // one torque for two joints
  cases.push_back({&arm, torques, options(0.1, 1e-4, Method::dopri5)});

  const auto results = simulate_batch(cases, BatchOptions{2});
  ASSERT_EQ(results.size(), 6u);
  EXPECT_TRUE(results[0].ok());
  EXPECT_TRUE(results[5].ok());
  EXPECT_NE(results[1].error.find("dt = 1 is invalid"), std::string::npos) << results[1].error;
  EXPECT_NE(results[2].error.find("non-finite"), std::string::npos) << "error: " << results[2].error;
  EXPECT_NE(results[3].error.find("q0"), std::string::npos) << results[3].error;
  EXPECT_NE(results[4].error.find("torques"), std::string::npos) << results[4].error;
  expect_identical(results[0].trajectory, simulate(arm, torques, cases[0].options), "good case");
  EXPECT_EQ(results[1].trajectory.t.size(), 0);
}

TEST(BatchSimulate, RefusesFunctionsAndNullArms) {
  const Arm arm = make_arm(1, 1);
  std::vector<BatchCase> cases(2);
  cases[0] = {&arm, JointTorques({Constant{0.1}}), options(0.01, 1e-4)};
  cases[1] = {&arm, JointTorques(1, [](double, const VectorRef&, const VectorRef&, Eigen::Ref<Eigen::VectorXd> tau) {
                tau.setZero();
              }),
              options(0.01, 1e-4)};
  try {
    simulate_batch(cases);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("cases[1].torques"), std::string::npos) << e.what();
  }
  cases[1] = {nullptr, JointTorques({Constant{0.1}}), options(0.01, 1e-4)};
  EXPECT_THROW(simulate_batch(cases), std::invalid_argument);
  EXPECT_TRUE(simulate_batch({}).empty());
}

TEST(BatchSimulate, CancellationStopsRunningSimulations) {
  const Arm arm = make_arm(2, 2);
  const JointTorques torques({BangBang{1.0, 0.5, 1.0}, BangBang{0.2, 0.5, 1.0}});
  // 8 cases of 5 million steps; each simulation polls every 1000 steps.
  std::atomic<long> case_polls{0};
  SimulationOptions so = options(50.0, 1e-5, Method::rk4, 1000);
  so.poll = [&] { ++case_polls; };
  so.poll_interval = 1000;
  std::vector<BatchCase> cases(8, BatchCase{&arm, torques, so});
  BatchOptions o;
  o.threads = 2;
  o.poll_period = std::chrono::milliseconds(10);
  o.poll = [] { throw std::runtime_error("stop"); };
  EXPECT_THROW(simulate_batch(cases, o), std::runtime_error);
  // Stopped at the first poll after the cancellation: far fewer than the
  // 8 × 5000 polls of the whole batch (the case's own poll still ran).
  EXPECT_LT(case_polls.load(), 5000);
}
