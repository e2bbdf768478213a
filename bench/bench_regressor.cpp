// The regressor Y(q, q̇, q̈) (regressor.hpp, docs/theory.md §17) against one
// inverse dynamics on the same arms and states (bench_arms.hpp): the ratio of
// the two times is the regressor's cost in inverse dynamics (one pass per
// inertial parameter, 3n + 2, plus the cheap K q + D q̇ columns).
#include <benchmark/benchmark.h>

#include "bench_arms.hpp"
#include "flexarm/dynamics.hpp"
#include "flexarm/regressor.hpp"
#include "flexarm/workspace.hpp"

namespace {

using flexarm_bench::arm_args;
using flexarm_bench::arm_of;
using flexarm_bench::state;

void BM_RegressorBaselineInverseDynamics(benchmark::State& st) {
  const flexarm::Arm arm = arm_of(st);
  flexarm::Workspace ws(arm);
  const int N = arm.dof();
  Eigen::VectorXd q = state(N, 0.1), qd = state(N, 0.5), qdd = state(N, 1.0), f(N);
  for (auto _ : st) {
    flexarm::inverse_dynamics(arm, ws, q, qd, qdd, f);
    benchmark::DoNotOptimize(f.data());
  }
}
BENCHMARK(BM_RegressorBaselineInverseDynamics)->Apply(arm_args);

void BM_Regressor(benchmark::State& st) {
  const flexarm::Arm arm = arm_of(st);
  flexarm::Workspace ws(arm);
  const int N = arm.dof();
  Eigen::VectorXd q = state(N, 0.1), qd = state(N, 0.5), qdd = state(N, 1.0);
  Eigen::MatrixXd Y(N, arm.parameters().size());
  for (auto _ : st) {
    flexarm::regressor(arm, ws, q, qd, qdd, Y);
    benchmark::DoNotOptimize(Y.data());
  }
  st.counters["P"] = static_cast<double>(arm.parameters().size());
}
BENCHMARK(BM_Regressor)->Apply(arm_args);

}  // namespace
