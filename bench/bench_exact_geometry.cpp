// Cost of the three geometric levels (docs/theory.md §3, §8, §19) in one run:
// forward dynamics and one RK4 step of the 2-link arm of bench_arms.hpp with
// 2, 5 and 12 modes per link, linear (geometry 0), stiffened (1) and exact (2).
// The state bends every link to a largest slope of 0.2 (the exact level is
// defined for |w'| < 1 only), with rates of the same size.
#include <benchmark/benchmark.h>

#include <cmath>

#include "bench_arms.hpp"
#include "flexarm/dynamics.hpp"
#include "flexarm/integrators.hpp"

namespace {

flexarm::Arm arm_at(int modes, int level) {
  const flexarm::Arm base = flexarm_bench::make_arm(2, modes, false);
  const flexarm::Geometry g[] = {flexarm::Geometry::linear, flexarm::Geometry::stiffened, flexarm::Geometry::exact};
  return base.with_geometry(g[level]);
}

// θ = (0.4, −0.7), each link bent to max |w'| = 0.2 (slopes checked at 200 points).
Eigen::VectorXd bent_state(const flexarm::Arm& arm, double size) {
  Eigen::VectorXd q = flexarm_bench::state(arm.dof(), 1.0);
  q.head(arm.n_links()) = size * Eigen::Vector2d(0.4, -0.7);
  for (int i = 0; i < arm.n_links(); ++i) {
    const int m = arm.mode_count(i), k0 = arm.mode_index(i);
    for (int j = 0; j < m; ++j) q[k0 + j] /= std::pow(1.0 + j, 1.5);
    double smax = 0.0;
    Eigen::VectorXd slope(m);
    for (int k = 0; k <= 200; ++k) {
      arm.modes(i).shapes_at(arm.link(i).length * k / 200.0, 1, slope);
      smax = std::max(smax, std::abs(slope.dot(q.segment(k0, m))));
    }
    q.segment(k0, m) *= 0.2 * size / smax;
  }
  return q;
}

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

class Free final : public flexarm::SecondOrderSystem {
 public:
  explicit Free(const flexarm::Arm& arm) : arm_(arm), ws_(arm), tau_(Eigen::VectorXd::Zero(arm.n_links())) {}
  int dof() const override { return arm_.dof(); }
  void acceleration(double, const flexarm::VectorRef& q, const flexarm::VectorRef& qd,
                    Eigen::Ref<Eigen::VectorXd> qdd) override {
    flexarm::unchecked::forward_dynamics(arm_, ws_, q, qd, tau_, qdd);
  }

 private:
  const flexarm::Arm& arm_;
  flexarm::Workspace ws_;
  Eigen::VectorXd tau_;
};

void geometry_rk4_step(benchmark::State& st) {
  const flexarm::Arm arm = arm_at(static_cast<int>(st.range(0)), static_cast<int>(st.range(1)));
  Free system(arm);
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
