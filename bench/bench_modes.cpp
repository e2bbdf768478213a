#include <benchmark/benchmark.h>

#include "flexarm/modes.hpp"

static void frequency_roots(benchmark::State& state) {
  const int count = static_cast<int>(state.range(0));
  for (auto _ : state) benchmark::DoNotOptimize(flexarm::frequency_roots(count, 0.3, 0.01));
}
BENCHMARK(frequency_roots)->Arg(2)->Arg(30);

static void link_modes(benchmark::State& state) {
  flexarm::Link link;
  link.modes = static_cast<int>(state.range(0));
  for (auto _ : state) benchmark::DoNotOptimize(flexarm::LinkModes(link, 0.3, 0.01));
}
BENCHMARK(link_modes)->Arg(2)->Arg(30);
