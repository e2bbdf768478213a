// Cost of the three geometric levels (docs/theory.md §3, §8, §19) in one run:
// forward dynamics and one RK4 step of the 2-link arm of bench_arms.hpp with
// 2, 5 and 12 modes per link, linear (geometry 0), stiffened (1) and exact (2).
// The state bends every link to a largest slope of 0.2 (the exact level is
// defined for |w'| < 1 only), with rates of the same size.
#include <benchmark/benchmark.h>

#include "geometry_states.hpp"

namespace {

using flexarm_bench::bent_state;

flexarm::Arm arm_at(int modes, int level) { return flexarm_bench::geometry_arm(modes, level); }

void geometry_args(benchmark::internal::Benchmark* b) {
  for (int m : {2, 5, 12})
    for (int g : {0, 1, 2}) b->Args({m, g});
  b->ArgNames({"modes", "geometry"});
}

void geometry_forward_dynamics(benchmark::State& st) {
  const flexarm::Arm arm = arm_at(static_cast<int>(st.range(0)), static_cast<int>(st.range(1)));
  flexarm::Workspace ws(arm);
  const Eigen::VectorXd q = bent_state(arm, 1.0), qd = bent_state(arm, 3.0);
  const Eigen::VectorXd tau = flexarm_bench::state(arm.n_links(), 0.1);
  Eigen::VectorXd qdd(arm.dof());
  for (auto _ : st) {
    flexarm::unchecked::forward_dynamics(arm, ws, q, qd, tau, qdd);
    benchmark::DoNotOptimize(qdd.data());
  }
  st.counters["dof"] = arm.dof();
}
BENCHMARK(geometry_forward_dynamics)->Apply(geometry_args);

void geometry_rk4_step(benchmark::State& st) {
  const flexarm::Arm arm = arm_at(static_cast<int>(st.range(0)), static_cast<int>(st.range(1)));
  flexarm_bench::ConstantTorqueArm system(arm);
  flexarm::Rk4 rk4(arm.dof());
  const int N = arm.dof();
  Eigen::VectorXd x0(2 * N);
  x0 << bent_state(arm, 1.0), bent_state(arm, 3.0);
  Eigen::VectorXd x = x0;
  const double h = 1e-7;  // a step that keeps the state where it is
  for (auto _ : st) {
    rk4.step(system, 0.0, h, x);
    benchmark::DoNotOptimize(x.data());
  }
  st.counters["dof"] = N;
}
BENCHMARK(geometry_rk4_step)->Apply(geometry_args);

}  // namespace
