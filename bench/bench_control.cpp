// Feedback in the C++ loop (docs/theory.md §15): RK4 steps/s of the two-link,
// two-mode De Luca & Siciliano arm, 2 s at dt = 1e-4 recording every 100th
// step, under
//   open_loop        a bang-bang pulse per joint (the baseline);
//   joint_pd_step    joint PD with a constant target;
//   joint_pd_shaped  joint PD tracking a step shaped by ZVD * ZVD * ZVD
//                    (27 impulses: the designed shaper of the `shape` example);
//   joint_pd_trajectory  joint PD tracking a quintic rest-to-rest JointTrajectory;
//   state_feedback   τ = −K (x − x_ref) with a dense K (2 × 12), constant x_ref;
//   state_feedback_table  the same with a 200-state reference table.
// Target (issue 17): within 20 % of open_loop. Same machine, same run only.
#include <benchmark/benchmark.h>

#include <memory>

#include "bench_arms.hpp"

#include "flexarm/input_shaper.hpp"
#include "flexarm/joint_trajectory.hpp"
#include "flexarm/simulate.hpp"
#include "flexarm/state_feedback.hpp"

namespace {

void run(benchmark::State& state, const flexarm::JointTorques& torques) {
  flexarm::SimulationOptions o;
  o.t_end = 2.0;
  o.dt = 1e-4;
  o.record_every = 100;
  flexarm_bench::time_simulations(state, flexarm_bench::make_arm(2, 2), torques, o);
}

flexarm::InputShaper three_mode_zvd() {
  using flexarm::InputShaper;
  using flexarm::ShaperKind;
  return InputShaper(ShaperKind::zvd, 0.2138, 0.159)
      .convolve(InputShaper(ShaperKind::zvd, 2.635, 0.0013))
      .convolve(InputShaper(ShaperKind::zvd, 16.10, 0.0));
}

void open_loop(benchmark::State& state) {
  run(state, flexarm::JointTorques({flexarm::BangBang{0.1, 1.0, 2.0}, flexarm::BangBang{0.02, 1.0, 2.0}}));
}

void joint_pd_step(benchmark::State& state) {
  run(state, flexarm::JointTorques({flexarm::JointPD{2.0, 0.8, 0.5}, flexarm::JointPD{0.5, 0.1, -0.3}}));
}

void joint_pd_shaped(benchmark::State& state) {
  const flexarm::InputShaper s = three_mode_zvd();
  flexarm::JointPD a{2.0, 0.8}, b{0.5, 0.1};
  a.reference = flexarm::TorqueProfile(flexarm::shape(s, flexarm::Step{0.5}));
  b.reference = flexarm::TorqueProfile(flexarm::shape(s, flexarm::Step{-0.3}));
  run(state, flexarm::JointTorques({a, b}));
}

void joint_pd_trajectory(benchmark::State& state) {
  auto tr = std::make_shared<const flexarm::JointTrajectory>(
      flexarm::JointTrajectory::rest_to_rest(Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(0.5, -0.3), 1.5));
  flexarm::JointPD a{2.0, 0.8}, b{0.5, 0.1};
  a.trajectory = tr;
  b.trajectory = tr;
  run(state, flexarm::JointTorques({a, b}));
}

Eigen::MatrixXd dense_gain() {
  Eigen::MatrixXd K = Eigen::MatrixXd::Constant(2, 12, 0.01);
  K(0, 0) = 2.0;
  K(1, 1) = 0.5;
  K(0, 6) = 0.8;
  K(1, 7) = 0.1;
  return K;
}

void state_feedback(benchmark::State& state) {
  Eigen::VectorXd ref = Eigen::VectorXd::Zero(12);
  ref[0] = 0.5;
  ref[1] = -0.3;
  run(state, flexarm::JointTorques(std::make_shared<const flexarm::StateFeedback>(dense_gain(), ref)));
}

void state_feedback_table(benchmark::State& state) {
  std::vector<double> times(200);
  flexarm::StateFeedback::RowMatrix states = flexarm::StateFeedback::RowMatrix::Zero(200, 12);
  for (int k = 0; k < 200; ++k) {
    times[k] = 0.01 * k;
    states(k, 0) = 0.5 * k / 199.0;
    states(k, 1) = -0.3 * k / 199.0;
  }
  run(state, flexarm::JointTorques(std::make_shared<const flexarm::StateFeedback>(dense_gain(), times, states)));
}

}  // namespace

BENCHMARK(open_loop)->Unit(benchmark::kMillisecond);
BENCHMARK(joint_pd_step)->Unit(benchmark::kMillisecond);
BENCHMARK(joint_pd_shaped)->Unit(benchmark::kMillisecond);
BENCHMARK(joint_pd_trajectory)->Unit(benchmark::kMillisecond);
BENCHMARK(state_feedback)->Unit(benchmark::kMillisecond);
BENCHMARK(state_feedback_table)->Unit(benchmark::kMillisecond);
