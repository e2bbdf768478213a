// Cost of the exact derivatives (docs/theory.md §14) against one forward
// dynamics call of the same arm, measured in the same run: the ratio
// forward_dynamics_derivatives / forward_dynamics (bench_dynamics.cpp, same
// arms) is the figure of bench/README.md. stiff: 0 linear model, 1 geometric
// stiffening.
#include <benchmark/benchmark.h>

#include <cmath>

#include "bench_arms.hpp"
#include "flexarm/derivatives.hpp"
#include "flexarm/dynamics.hpp"

namespace {

using flexarm_bench::arm_args;
using flexarm_bench::arm_of;
using flexarm_bench::state;

void forward_dynamics_derivatives(benchmark::State& st) {
  const flexarm::Arm arm = arm_of(st);
  const int N = arm.dof(), n = arm.n_links();
  flexarm::DerivativeWorkspace dws(arm);
  Eigen::VectorXd q = state(N, 0.3), qd = state(N, 1.0), tau = state(n, 0.1), qdd(N);
  Eigen::MatrixXd aq(N, N), av(N, N), au(N, n);
  for (auto _ : st) {
    flexarm::forward_dynamics_derivatives(arm, dws, q, qd, tau, qdd, aq, av, au);
    benchmark::DoNotOptimize(aq.data());
  }
  st.counters["dof"] = N;
  st.counters["directions_per_pass"] = flexarm::DerivativeWorkspace::directions_per_pass();
}
BENCHMARK(forward_dynamics_derivatives)->Apply(arm_args);

void inverse_dynamics_derivatives(benchmark::State& st) {
  const flexarm::Arm arm = arm_of(st);
  const int N = arm.dof();
  flexarm::DerivativeWorkspace dws(arm);
  Eigen::VectorXd q = state(N, 0.3), qd = state(N, 1.0), qdd = state(N, 2.0);
  Eigen::MatrixXd dq(N, N), dqd(N, N);
  for (auto _ : st) {
    flexarm::inverse_dynamics_derivatives(arm, dws, q, qd, qdd, dq, dqd);
    benchmark::DoNotOptimize(dq.data());
  }
  st.counters["dof"] = N;
}
BENCHMARK(inverse_dynamics_derivatives)->Apply(arm_args);

void rk4_step_derivatives(benchmark::State& st) {
  const flexarm::Arm arm = arm_of(st);
  const int N = arm.dof(), n = arm.n_links();
  flexarm::DerivativeWorkspace dws(arm);
  Eigen::VectorXd x(2 * N), u = state(n, 0.1), xn(2 * N);
  x << state(N, 0.3), state(N, 1.0);
  Eigen::MatrixXd A(2 * N, 2 * N), B(2 * N, n);
  for (auto _ : st) {
    flexarm::step_derivatives(arm, dws, x, u, 1e-4, flexarm::Method::rk4, xn, A, B, false);
    benchmark::DoNotOptimize(A.data());
  }
  st.counters["dof"] = N;
}
BENCHMARK(rk4_step_derivatives)->Apply(arm_args);

}  // namespace
