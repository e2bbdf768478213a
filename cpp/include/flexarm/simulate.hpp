// Simulation of the arm under joint torques (docs/theory.md §4, §6): integrates
// M q̈ + h + K q + D q̇ + G = B τ(t, q, q̇) from t = 0 to t_end entirely in C++
// and records the trajectory.
//
// Time grid: fixed steps t_k = k dt, k = 0 … n_steps, where n_steps =
// t_end/dt rounded when within 1e-9 of a whole number (else rounded up, the
// last step then being shorter) and t_{n_steps} = t_end exactly. The state is
// recorded at every record_every-th grid time and at t_end (output_times()).
// The adaptive method uses the same output times, dt only setting their
// spacing: it lands exactly on each, and on every breakpoint of the torques.
// Fixed-step methods split a step at a breakpoint inside it, so a piecewise
// profile does not cost them their order.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

#include "flexarm/arm.hpp"
#include "flexarm/integrators.hpp"
#include "flexarm/torque_inputs.hpp"
#include "flexarm/workspace.hpp"

namespace flexarm {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct SimulationOptions {
  double t_end = 1.0;  // [s], > 0
  double dt = 1e-4;    // [s], > 0: the fixed step, or the output spacing of dopri5
  Method method = Method::rk4;
  int record_every = 1;  // record every record_every-th step (>= 1)
  double rtol = 1e-8;    // dopri5 tolerances
  double atol = 1e-10;
  // Refuse a fixed step above the stability limit of the highest mode
  // (stable_step_limit(method, arm.max_angular_frequency())).
  bool check_stability = true;
  Eigen::VectorXd q0;   // initial q (N entries); empty means zero
  Eigen::VectorXd qd0;  // initial q̇ (N entries); empty means zero
  // Called about every poll_interval steps (e.g. to let Python handle
  // Ctrl-C); may throw to abort the simulation.
  std::function<void()> poll;
  long poll_interval = 4096;
};

// Recorded trajectory: K samples; matrices are row-major, one row per sample.
struct Trajectory {
  Eigen::VectorXd t;             // (K) [s]
  RowMatrix q, qd;               // (K, N)
  RowMatrix tau;                 // (K, n) torques applied at the recorded states
  RowMatrix energy;              // (K, 2): kinetic T, potential U [J]
  RowMatrix end_effector;        // (K, 2): p_n(l_n) [m]
  RowMatrix tip_deflections;     // (K, n): w_i(l_i) [m]
  std::string method;            // canonical method name
  double dt = 0.0;               // as given
  int record_every = 1;
  double rtol = 0.0, atol = 0.0;
  long steps = 0;           // accepted steps (fixed: grid steps, splits not counted)
  long rejected_steps = 0;  // dopri5 only
  long evaluations = 0;     // right-hand-side evaluations (forward dynamics calls)
};

// Output times for (t_end, dt, record_every), as described above.
std::vector<double> output_times(double t_end, double dt, int record_every);
// Number of fixed steps from 0 to t_end.
long step_count(double t_end, double dt);

// Checks the options against the arm and the torques (std::invalid_argument
// naming the argument and the fix); simulate() calls it first.
void validate(const Arm& arm, const JointTorques& torques, const SimulationOptions& options);

// Runs the simulation. Throws std::invalid_argument for bad input and
// std::domain_error, giving the time, when the state becomes non-finite
// (usually a step too large for a stiff input such as a high-gain JointPD).
Trajectory simulate(const Arm& arm, Workspace& ws, const JointTorques& torques, const SimulationOptions& options);
Trajectory simulate(const Arm& arm, const JointTorques& torques, const SimulationOptions& options);

}  // namespace flexarm
