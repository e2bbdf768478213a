// Simulation speed: the two-link, two-mode arm of De Luca & Siciliano (1991)
// under a bang-bang pulse, 2 s of motion at dt = 1e-5 with RK4 (200,000 steps,
// 800,000 forward-dynamics calls). Target (issue 4): >= 400,000 steps/s on
// one core. Same machine only; run with --benchmark_repetitions for spread.
#include <benchmark/benchmark.h>

#include "bench_arms.hpp"

#include "flexarm/arm.hpp"
#include "flexarm/dynamics.hpp"
#include "flexarm/simulate.hpp"

namespace {

void simulate_bang_bang(benchmark::State& state, flexarm::Method method, int record_every) {
  const flexarm::JointTorques torques({flexarm::BangBang{1.0, 0.5, 1.0}, flexarm::BangBang{0.2, 0.5, 1.0}});
  flexarm::SimulationOptions o;
  o.t_end = 2.0;
  o.dt = 1e-5;
  o.method = method;
  o.record_every = record_every;
  flexarm_bench::time_simulations(state, flexarm_bench::make_arm(2, 2), torques, o);
}

void forward_dynamics_call(benchmark::State& state) {
  const flexarm::Arm arm = flexarm_bench::make_arm(2, 2);
  flexarm::Workspace ws(arm);
  Eigen::VectorXd q = Eigen::VectorXd::Constant(arm.dof(), 0.01), qd = Eigen::VectorXd::Constant(arm.dof(), 0.1),
                  tau = Eigen::VectorXd::Constant(arm.n_links(), 0.5), qdd(arm.dof());
  for (auto _ : state) {
    flexarm::unchecked::forward_dynamics(arm, ws, q, qd, tau, qdd);
    benchmark::DoNotOptimize(qdd.data());
  }
}

}  // namespace

BENCHMARK_CAPTURE(simulate_bang_bang, rk4_record_every_step, flexarm::Method::rk4, 1)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(simulate_bang_bang, rk4_record_every_100, flexarm::Method::rk4, 100)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(simulate_bang_bang, semi_implicit_euler, flexarm::Method::semi_implicit_euler, 100)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(forward_dynamics_call);
