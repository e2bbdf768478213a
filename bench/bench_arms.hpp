// The arms every benchmark uses: n links of De Luca & Siciliano (1991)
// parameters (l = 0.5 m, ρ = 0.2 kg/m, EI = 1 N m²), hubs of 1 kg and
// 0.1 kg m² (the first one's mass on the base), payload 0.1 kg with
// 5e-4 kg m², m modes per link; and the three sizes that show how the cost
// grows with the number of coordinates N, each in the linear model (third
// argument 0) and with geometric stiffening (1, docs/theory.md §8).
#pragma once

#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "flexarm/arm.hpp"
#include "flexarm/simulate.hpp"

namespace flexarm_bench {

inline flexarm::Arm make_arm(int n, int m, bool stiffening = false) {
  std::vector<flexarm::Link> links;
  std::vector<flexarm::Hub> hubs;
  for (int i = 0; i < n; ++i) {
    flexarm::Link l;
    l.length = 0.5;
    l.mass_per_length = 0.2;
    l.flexural_rigidity = 1.0;
    l.modes = m;
    links.push_back(l);
    hubs.push_back({i == 0 ? 0.0 : 1.0, 0.1, 0.0});
  }
  return flexarm::Arm(links, hubs, {0.1, 0.0005}, Eigen::Vector2d::Zero(), stiffening);
}

// (links, modes, stiffening): 2/2 (N = 6), 2/5 (N = 12), 5/3 (N = 20), linear then stiffened.
inline void arm_args(benchmark::internal::Benchmark* b) {
  for (int stiff : {0, 1}) b->Args({2, 2, stiff})->Args({2, 5, stiff})->Args({5, 3, stiff});
  b->ArgNames({"links", "modes", "stiff"});
}

// A fixed, non-trivial state vector of N entries of size s.
inline Eigen::VectorXd state(int N, double s) {
  Eigen::VectorXd v(N);
  for (int k = 0; k < N; ++k) v[k] = s * std::sin(1.0 + k);
  return v;
}

inline flexarm::Arm arm_of(const benchmark::State& st) {
  return make_arm(static_cast<int>(st.range(0)), static_cast<int>(st.range(1)), st.range(2) != 0);
}

// Times whole simulations of `arm` under `torques` with options `o`; reports
// the integration steps per second (counter "steps/s").
inline void time_simulations(benchmark::State& st, const flexarm::Arm& arm, const flexarm::JointTorques& torques,
                             const flexarm::SimulationOptions& o) {
  flexarm::Workspace ws(arm);
  long steps = 0;
  for (auto _ : st) {
    flexarm::Trajectory tr = flexarm::simulate(arm, ws, torques, o);
    steps += tr.steps;
    benchmark::DoNotOptimize(tr.q.data());
  }
  st.counters["steps/s"] = benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
}

}  // namespace flexarm_bench
