// A C++ program using an installed flexarm through find_package(flexarm):
// builds the De Luca–Siciliano two-link flexible arm, prints its natural
// frequencies, simulates a bang-bang manoeuvre and checks two independent
// truths so that a broken install fails loudly: the clamped–free roots of
// the beam equation, and the return of the angular momentum about the base
// to zero after a symmetric torque pulse.
#include <cmath>
#include <cstdio>

#include <flexarm/flexarm.hpp>

int main() {
  const double expected[] = {1.87510407, 4.69409113, 7.85475744, 10.99554073};
  Eigen::VectorXd roots = flexarm::frequency_roots(4);
  for (int k = 0; k < 4; ++k) {
    std::printf("lambda_%d = %.10f\n", k + 1, roots[k]);
    if (std::fabs(roots[k] - expected[k]) > 1e-8) {
      std::fprintf(stderr, "unexpected root %d\n", k + 1);
      return 1;
    }
  }

  flexarm::Link link;
  link.length = 0.5;
  link.mass_per_length = 0.2;
  link.flexural_rigidity = 1.0;
  link.modes = 2;
  flexarm::Arm arm({link, link}, {{0.0, 0.1, 0.0}, {1.0, 0.1, 0.0}}, {0.1, 0.0005});
  Eigen::VectorXd free = flexarm::natural_frequencies(arm, Eigen::VectorXd::Zero(arm.dof()), flexarm::Joints::free);
  std::printf("free-joint frequencies [Hz]:");
  for (double f : free) std::printf(" %.4f", f);
  std::printf("\n");

  flexarm::JointTorques torques({flexarm::BangBang{0.1, 1.0, 2.0, 0.0}, flexarm::Constant{0.0}});
  flexarm::SimulationOptions options;
  options.t_end = 3.0;
  options.dt = 1e-3;
  options.record_every = 100;
  flexarm::Trajectory run = flexarm::simulate(arm, torques, options);
  const Eigen::Index last = run.t.size() - 1;
  // Angular momentum about the base = generalised momentum of θ_0 = (M q̇)_0.
  Eigen::VectorXd q = run.q.row(last).transpose(), qd = run.qd.row(last).transpose();
  const double momentum = (flexarm::mass_matrix(arm, q) * qd)[0];
  std::printf("t = %.1f s: hub angles %.4f %.4f rad, momentum about the base %.2e\n", run.t[last],
              run.q(last, 0), run.q(last, 1), momentum);
  if (std::fabs(momentum) > 1e-9) {
    std::fprintf(stderr, "angular momentum did not return to zero\n");
    return 1;
  }
  std::printf("flexarm consumer OK\n");
  return 0;
}
