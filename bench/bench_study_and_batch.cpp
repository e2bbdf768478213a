// Costs that grow with the number of coordinates, for the three arm sizes of
// bench_dynamics.cpp (two links × 2 modes, N = 6; two links × 5 modes,
// N = 12; five links × 3 modes, N = 20): one RK4 step, a 2 s bang-bang
// simulation at dt = 1e-5 (and, in bench_tracking.cpp, the flexible inverse
// dynamics of the study trajectory); then a batch of simulations on 1 and 2
// threads.
//
// The run also records the CPU model and the compiler in the JSON context
// (--benchmark_format=json or --benchmark_out=file.json).
#include <benchmark/benchmark.h>

#include "bench_arms.hpp"
#include "geometry_states.hpp"

#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include "flexarm/batch.hpp"
#include "flexarm/dynamics.hpp"
#include "flexarm/integrators.hpp"
#include "flexarm/simulate.hpp"

namespace {

using flexarm_bench::arm_args;
using flexarm_bench::arm_of;

// Bang-bang pulse on every joint: +a on [0, 0.5), −a on [0.5, 1) s.
flexarm::JointTorques bang_bang(int n) {
  std::vector<flexarm::TorqueInput> inputs;
  for (int i = 0; i < n; ++i) inputs.push_back(flexarm::BangBang{1.0 / (1 + i), 0.5, 1.0});
  return flexarm::JointTorques(inputs);
}

void rk4_step(benchmark::State& st) {
  const flexarm::Arm arm = arm_of(st);
  // q̈ under constant torques: what one RK4 step costs without the recording and
  // breakpoint logic of simulate().
  flexarm_bench::ConstantTorqueArm system(arm, 0.5);
  flexarm::Rk4 rk4(arm.dof());
  Eigen::VectorXd x0(2 * arm.dof());
  for (int k = 0; k < x0.size(); ++k) x0[k] = 0.01 * std::sin(1.0 + k);
  Eigen::VectorXd x = x0;
  long steps = 0;
  for (auto _ : st) {
    rk4.step(system, 0.0, 1e-5, x);
    benchmark::DoNotOptimize(x.data());
    if (++steps % 100000 == 0) x = x0;  // stay near the same state
  }
  st.counters["dof"] = arm.dof();
}
BENCHMARK(rk4_step)->Apply(arm_args);

// 2 s of motion at dt = 1e-5 with RK4: 200,000 steps, recorded every 100th.
void simulate_2s_bang_bang(benchmark::State& st) {
  const flexarm::Arm arm = arm_of(st);
  flexarm::SimulationOptions o;
  o.t_end = 2.0;
  o.dt = 1e-5;
  o.record_every = 100;
  flexarm_bench::time_simulations(st, arm, bang_bang(arm.n_links()), o);
  st.counters["dof"] = arm.dof();
}
BENCHMARK(simulate_2s_bang_bang)->Apply(arm_args)->Unit(benchmark::kMillisecond);

// 8 independent 0.25 s simulations of the two-link, two-mode arm (payloads
// 0.05 … 0.4 kg) on `threads` workers; wall-clock time (UseRealTime), since
// the work runs on the pool's threads.
void simulate_batch_8(benchmark::State& st) {
  std::vector<flexarm::Arm> arms;
  for (int k = 0; k < 8; ++k) {
    std::vector<flexarm::Link> links(2);
    for (auto& l : links) {
      l.length = 0.5;
      l.mass_per_length = 0.2;
      l.flexural_rigidity = 1.0;
      l.modes = 2;
    }
    arms.emplace_back(links, std::vector<flexarm::Hub>{{0.0, 0.1, 0.0}, {1.0, 0.1, 0.0}},
                      flexarm::Payload{0.05 * (k + 1), 0.0005});
  }
  flexarm::SimulationOptions o;
  o.t_end = 0.25;
  o.dt = 1e-5;
  o.record_every = 100;
  std::vector<flexarm::BatchCase> cases;
  for (const auto& arm : arms) cases.push_back({&arm, bang_bang(2), o});
  flexarm::BatchOptions bo;
  bo.threads = static_cast<int>(st.range(0));
  long steps = 0;
  for (auto _ : st) {
    auto results = flexarm::simulate_batch(cases, bo);
    for (const auto& r : results) steps += r.trajectory.steps;
    benchmark::DoNotOptimize(results.data());
  }
  st.counters["steps/s"] = benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
}
BENCHMARK(simulate_batch_8)->ArgName("threads")->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);

// CPU model and compiler in the benchmark context (console header and JSON).
std::string cpu_model() {
  std::ifstream f("/proc/cpuinfo");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      if (colon != std::string::npos) return line.substr(line.find_first_not_of(' ', colon + 1));
    }
  return "unknown";
}

std::string compiler() {
#if defined(__clang__)
  return std::string("clang ") + __clang_version__;
#elif defined(__GNUC__)
  return std::string("gcc ") + __VERSION__;
#else
  return "unknown";
#endif
}

[[maybe_unused]] const bool context_added = [] {
  benchmark::AddCustomContext("cpu_model", cpu_model());
  benchmark::AddCustomContext("compiler", compiler());
#ifdef NDEBUG
  benchmark::AddCustomContext("flexarm_build", "release (NDEBUG)");
#else
  benchmark::AddCustomContext("flexarm_build", "debug (assertions on)");
#endif
  return true;
}();

}  // namespace
