// Cost of elastic joints (docs/theory.md §21): forward dynamics of the reduced
// rotor model with both joints elastic against the same arm with rigid joints,
// timed in the same run. Each benchmark iteration is one round: `batch` calls
// on the rigid arm, then `batch` on the elastic one (the order alternating
// between rounds); the counters are the medians over the rounds of the CPU
// time per call of each and of their ratio elastic/rigid.
#include <benchmark/benchmark.h>

#include <time.h>

#include <algorithm>
#include <vector>

#include "bench_arms.hpp"
#include "flexarm/dynamics.hpp"

namespace {

// CPU time of the calling thread [s] (robust against other jobs on a shared machine).
double thread_seconds() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

flexarm::Arm elastic_variant(const flexarm::Arm& rigid) {
  std::vector<flexarm::Hub> hubs = rigid.hubs();
  for (flexarm::Hub& h : hubs) {
    flexarm::ElasticJoint j;
    j.stiffness = 4.0;
    j.rotor_inertia = 0.0125;
    j.gear_ratio = 2.0;
    h.joint = j;
  }
  return flexarm::Arm(rigid.links(), hubs, rigid.payload(), rigid.gravity(), rigid.geometry());
}

// Seconds per forward_dynamics call over `batch` calls.
double time_calls(const flexarm::Arm& arm, flexarm::Workspace& ws, const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                  const Eigen::VectorXd& tau, Eigen::VectorXd& qdd, int batch) {
  const double start = thread_seconds();
  for (int k = 0; k < batch; ++k) {
    flexarm::unchecked::forward_dynamics(arm, ws, q, qd, tau, qdd);
    benchmark::DoNotOptimize(qdd.data());
    benchmark::ClobberMemory();
  }
  return (thread_seconds() - start) / batch;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t h = v.size() / 2;
  return v.size() % 2 ? v[h] : 0.5 * (v[h - 1] + v[h]);
}

// Args: links, modes per link.
void forward_dynamics_elastic_vs_rigid(benchmark::State& st) {
  const flexarm::Arm rigid = flexarm_bench::make_arm(static_cast<int>(st.range(0)), static_cast<int>(st.range(1)));
  const flexarm::Arm elastic = elastic_variant(rigid);
  flexarm::Workspace ws_r(rigid), ws_e(elastic);
  // The same link state in both; the motors 0.01 rad ahead of their links.
  const Eigen::VectorXd qr = flexarm_bench::state(rigid.dof(), 0.3), qdr = flexarm_bench::state(rigid.dof(), 1.0);
  Eigen::VectorXd qe(elastic.dof()), qde(elastic.dof());
  qe.head(rigid.dof()) = qr;
  qde.head(rigid.dof()) = qdr;
  for (int i = 0; i < elastic.n_links(); ++i) {
    qe[elastic.motor_index(i)] = qr[i] + 0.01;
    qde[elastic.motor_index(i)] = qdr[i];
  }
  const Eigen::VectorXd tau = flexarm_bench::state(rigid.n_links(), 0.1);
  Eigen::VectorXd qdd_r(rigid.dof()), qdd_e(elastic.dof());
  constexpr int batch = 2000;
  std::vector<double> tr, te, ratio;
  bool rigid_first = true;
  for (auto _ : st) {
    double a, b;
    if (rigid_first) {
      a = time_calls(rigid, ws_r, qr, qdr, tau, qdd_r, batch);
      b = time_calls(elastic, ws_e, qe, qde, tau, qdd_e, batch);
    } else {
      b = time_calls(elastic, ws_e, qe, qde, tau, qdd_e, batch);
      a = time_calls(rigid, ws_r, qr, qdr, tau, qdd_r, batch);
    }
    rigid_first = !rigid_first;
    tr.push_back(a);
    te.push_back(b);
    ratio.push_back(b / a);
  }
  st.counters["rigid_ns"] = 1e9 * median(tr);
  st.counters["elastic_ns"] = 1e9 * median(te);
  st.counters["ratio"] = median(ratio);
  st.counters["dof_rigid"] = rigid.dof();
  st.counters["dof_elastic"] = elastic.dof();
}
// 2/2: the De Luca & Siciliano arm (N = 6 rigid, 8 elastic); 2/3: six modes in
// all; 2/6: six modes per link.
BENCHMARK(forward_dynamics_elastic_vs_rigid)
    ->Args({2, 2})
    ->Args({2, 3})
    ->Args({2, 6})
    ->ArgNames({"links", "modes"})
    ->Iterations(101);

}  // namespace
