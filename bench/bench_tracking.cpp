// Flexible inverse dynamics (tracking.hpp) of the study trajectory for the
// three arm sizes of bench_dynamics.cpp (two links × 2 modes, N = 6; two
// links × 5 modes, N = 12; five links × 3 modes, N = 20).
//
// The study trajectory (docs/study.md) in joint space, so that it applies to
// every arm size: out and back in 2 s with a quintic rest-to-rest scaling per
// leg (joint i from 0 to (−1)^i (1 − 0.1 i) rad at t = 1 s, back to 0 at
// t = 2 s), output every 10 ms (200 steps) as in the study; track() with RK4
// at dt = 1e-4 (20,000 steps) from the static start.
#include <benchmark/benchmark.h>

#include "bench_arms.hpp"

#include <vector>

#include "flexarm/arm.hpp"
#include "flexarm/joint_trajectory.hpp"
#include "flexarm/tracking.hpp"

namespace {

using flexarm_bench::arm_args;
using flexarm_bench::arm_of;

flexarm::JointTrajectory study_trajectory(int n) {
  Eigen::VectorXd times(3);
  times << 0.0, 1.0, 2.0;
  flexarm::JointTrajectory::Matrix points = flexarm::JointTrajectory::Matrix::Zero(3, n);
  for (int i = 0; i < n; ++i) points(1, i) = (i % 2 == 0 ? 1.0 : -1.0) * (1.0 - 0.1 * i);
  return flexarm::JointTrajectory::via_points(times, points, flexarm::Interpolation::quintic);
}

void track_study(benchmark::State& st) {
  const flexarm::Arm arm = arm_of(st);
  flexarm::Workspace ws(arm);
  const flexarm::JointTrajectory path = study_trajectory(arm.n_links());
  flexarm::TrackingOptions o;
  o.dt = 1e-4;
  o.record_every = 100;
  long steps = 0;
  for (auto _ : st) {
    flexarm::TrackingResult r = flexarm::track(arm, ws, path, o);
    steps += r.steps;
    benchmark::DoNotOptimize(r.tau.data());
  }
  st.counters["dof"] = arm.dof();
  st.counters["steps/s"] = benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
}
BENCHMARK(track_study)->Apply(arm_args)->Unit(benchmark::kMillisecond);

}  // namespace
