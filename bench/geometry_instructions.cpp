// Instruction-count driver for the geometric levels (run by geometry_instructions.py
// under valgrind's callgrind, which counts instructions the same way under any load).
//   geometry_instructions KIND MODES LEVEL ITERATIONS
// KIND: fd (forward dynamics) or rk4 (one RK4 step); LEVEL 0 linear, 1 stiffened, 2 exact.
// The same arm, state and loop as bench_exact_geometry.cpp. Two runs with different
// ITERATIONS give the cost of one iteration as the difference of their totals.
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "geometry_states.hpp"

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: %s fd|rk4 MODES LEVEL ITERATIONS\n", argv[0]);
    return 2;
  }
  const bool rk4_step = std::strcmp(argv[1], "rk4") == 0;
  const int modes = std::atoi(argv[2]), level = std::atoi(argv[3]);
  const long iterations = std::atol(argv[4]);
  const flexarm::Arm arm = flexarm_bench::geometry_arm(modes, level);
  const int N = arm.dof();
  double checksum = 0.0;
  if (rk4_step) {
    flexarm_bench::ConstantTorqueArm system(arm);
    flexarm::Rk4 rk4(N);
    Eigen::VectorXd x(2 * N);
    x << flexarm_bench::bent_state(arm, 1.0), flexarm_bench::bent_state(arm, 3.0);
    for (long k = 0; k < iterations; ++k) rk4.step(system, 0.0, 1e-7, x);
    checksum = x.sum();
  } else {
    flexarm::Workspace ws(arm);
    const Eigen::VectorXd q = flexarm_bench::bent_state(arm, 1.0), qd = flexarm_bench::bent_state(arm, 3.0);
    const Eigen::VectorXd tau = flexarm_bench::state(arm.n_links(), 0.1);
    Eigen::VectorXd qdd(N);
    for (long k = 0; k < iterations; ++k) {
      flexarm::unchecked::forward_dynamics(arm, ws, q, qd, tau, qdd);
      checksum += qdd[k % N];
    }
  }
  std::printf("%s modes=%d level=%d N=%d iterations=%ld checksum=%.17g\n", argv[1], modes, level, N, iterations,
              checksum);
  return 0;
}
