// Cost of one evaluation of the model for arms of growing size.
#include <benchmark/benchmark.h>

#include "bench_arms.hpp"
#include "flexarm/dynamics.hpp"

namespace {

using flexarm_bench::arm_args;

using flexarm_bench::state;

void build_arm(benchmark::State& st) {
  for (auto _ : st) benchmark::DoNotOptimize(flexarm_bench::arm_of(st));
}
BENCHMARK(build_arm)->Apply(arm_args);

void mass_matrix(benchmark::State& st) {
  flexarm::Arm arm = flexarm_bench::arm_of(st);
  flexarm::Workspace ws(arm);
  Eigen::VectorXd q = state(arm.dof(), 0.3);
  Eigen::MatrixXd M(arm.dof(), arm.dof());
  for (auto _ : st) {
    flexarm::unchecked::mass_matrix(arm, ws, q, M);
    benchmark::DoNotOptimize(M.data());
  }
  st.counters["dof"] = arm.dof();
}
BENCHMARK(mass_matrix)->Apply(arm_args);

void coriolis_centrifugal(benchmark::State& st) {
  flexarm::Arm arm = flexarm_bench::arm_of(st);
  flexarm::Workspace ws(arm);
  Eigen::VectorXd q = state(arm.dof(), 0.3), qd = state(arm.dof(), 1.0), zero = Eigen::VectorXd::Zero(arm.dof());
  Eigen::VectorXd h(arm.dof());
  for (auto _ : st) {
    flexarm::unchecked::inertial_forces(arm, ws, q, qd, zero, false, h);
    benchmark::DoNotOptimize(h.data());
  }
  st.counters["dof"] = arm.dof();
}
BENCHMARK(coriolis_centrifugal)->Apply(arm_args);

void forward_dynamics(benchmark::State& st) {
  flexarm::Arm arm = flexarm_bench::arm_of(st);
  flexarm::Workspace ws(arm);
  Eigen::VectorXd q = state(arm.dof(), 0.3), qd = state(arm.dof(), 1.0), tau = state(arm.n_links(), 0.1);
  Eigen::VectorXd qdd(arm.dof());
  for (auto _ : st) {
    flexarm::unchecked::forward_dynamics(arm, ws, q, qd, tau, qdd);
    benchmark::DoNotOptimize(qdd.data());
  }
  st.counters["dof"] = arm.dof();
}
BENCHMARK(forward_dynamics)->Apply(arm_args);

void inverse_dynamics(benchmark::State& st) {
  flexarm::Arm arm = flexarm_bench::arm_of(st);
  flexarm::Workspace ws(arm);
  Eigen::VectorXd q = state(arm.dof(), 0.3), qd = state(arm.dof(), 1.0), qdd = state(arm.dof(), 2.0);
  Eigen::VectorXd f(arm.dof());
  for (auto _ : st) {
    flexarm::inverse_dynamics(arm, ws, q, qd, qdd, f);
    benchmark::DoNotOptimize(f.data());
  }
  st.counters["dof"] = arm.dof();
}
BENCHMARK(inverse_dynamics)->Apply(arm_args);

}  // namespace
