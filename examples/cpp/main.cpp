// Links an installed flexarm and prints the first clamped-free roots, checking
// them against the textbook values so that a broken install fails loudly.
#include <cmath>
#include <cstdio>

#include <flexarm/modes.hpp>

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
  std::printf("flexarm consumer OK\n");
  return 0;
}
