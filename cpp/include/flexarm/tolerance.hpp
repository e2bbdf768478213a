// Tolerance-driven simulation (docs/theory.md §11.1): simulate() called with
// SimulationOptions::tolerance > 0 chooses the method and the step itself
// and returns a trajectory whose every recorded signal (hub angles, tip
// deflections, end-effector coordinates, torques) has an estimated global
// error of at most `tolerance` relative to max(range of the signal, floor).
//
// Method: fixed-step runs of a base method (rk4, order 4, or rk8, order 8,
// chosen as below; exponential_rosenbrock, order 3, generalized_alpha,
// order 2, or semi_implicit_euler, order 1, when asked for) on steps h = H/k that divide the output spacing H, compared on the
// output times. The last three runs k_cc < k_c < k_f give, signal by signal,
// the observed order p_obs (clamped to [0.5, p]) and Richardson's estimate of
// the finest run's global error D_2 / ((k_f/k_c)^p_e − 1), D_2 = max|y_f − y_c|:
// conservative outside the asymptotic range; a pair more than 5 % apart is not
// trusted. Starting from the stability limit (rk4, rk8) or one step per output
// interval, k doubles until the triple is trusted and its observed order is
// at least 3/4 of p, then jumps to the k predicted to meet half the
// tolerance (at most 4× per refinement) until the estimate meets it; a triple
// that meets it at an observed order below p − 1 (the estimate conservative)
// with an estimate above sharp_estimate_fraction of the tolerance gets one
// more run between its two finest, k_m = √(k_c k_f), for the triple
// (k_c, k_m, k_f). The finest run is returned with the estimate (the cost of every run in
// Trajectory::total_steps, their steps in run_steps).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "flexarm/simulate.hpp"

namespace flexarm {

// Smallest tolerance accepted: below it the round-off of a long run is of
// the same size as the target and the estimate is no longer meaningful.
constexpr double minimum_tolerance = 1e-8;
// The tolerance of a run that names neither a fixed dt nor a tolerance (the
// Python entry points, the model file and the CLI): 0.1 % of each signal's range.
constexpr double default_tolerance = 1e-3;

// Output spacing of the tolerance mode when none is given: 1 ms, or t_end/100
// when t_end < 0.1 s.
double default_output_spacing(double t_end);
// The spacing used: output_dt (0: the default) made slightly smaller, when
// needed, so that t_end is a whole number of spacings.
double output_spacing(double t_end, double output_dt);

// Names of the signals whose error is estimated, in the order of
// Trajectory::error_estimate: theta[i], tip_deflection[i], end_effector_x,
// end_effector_y, tau[i].
std::vector<std::string> error_signal_names(int n_links);
// Those signals of a trajectory, (K, 3n + 2).
RowMatrix error_signals(const Trajectory& traj);
// Floor of each signal's scale (angle_floor, length_floor, torque_floor).
Eigen::VectorXd error_signal_floors(int n_links, const SimulationOptions& options);
// The same for an arm, with q_m[i] (the motor angle, an angle) and torsion[i]
// (k (q_m − θ_i), a torque) after them for every elastic joint i: the signals the
// tolerance mode controls (docs/theory.md §11.1, §21).
std::vector<std::string> error_signal_names(const Arm& arm);
RowMatrix error_signals(const Arm& arm, const Trajectory& traj);
Eigen::VectorXd error_signal_floors(const Arm& arm, const SimulationOptions& options);

// The base method chosen when none is named (auto_method): generalized_alpha
// with rho_inf = 1 when the arm is damped and stiff — RK4's stable step at
// least stiff_steps_per_output times finer than the output spacing H, every
// mode with ω H >= 1 damped by at least minimum_fast_damping (ζ = c/(2ω)),
// every elastic joint with a damper, of damping ratio >= minimum_fast_damping on
// its own mode √(k / J_m r²) when H does not resolve it (docs/theory.md §11.3: the fast modes
// RK4 resolves have decayed; on arm B with 12 modes and 2 % damping 0.6 s
// against 8.1 s for the largest fixed RK4 step that meets 1e-3, and never
// chosen for an undamped mode, whose phase generalized-α loses); else rk8
// when RK4's stable step is below H (modes too fast for the output grid,
// whose phase must be integrated: order 8 needs 2-5x fewer evaluations than
// RK4 there, docs/theory.md §11.4); else rk4 (the output grid resolves every
// mode: RK4's 4 evaluations a step beat RK8's 12).
// A triple that meets the tolerance outside the asymptotic range gets its
// sharpening run only when its estimate exceeds this fraction of the
// tolerance: an estimate of at most 0.3 tol is within 3x of every error of at
// least 0.1 tol, which is all the estimate promises (docs/theory.md §11.1).
constexpr double sharp_estimate_fraction = 0.3;
constexpr double stiff_steps_per_output = 16.0;
constexpr double minimum_fast_damping = 0.01;
bool damped_and_stiff(const Arm& arm, const JointTorques& torques, double H);

// The climb of the tolerance mode for any fixed-step loop whose runs at
// h = H/k land on the same output times: simulate's, and track's (driven from
// Python). run(k) returns the signals of a run at k steps per output interval
// (a run that had to be repeated may return a larger k); the climb returns the
// k of the run whose error it estimates, the estimate and every k it ran.
struct ClimbRun {
  long k = 0;
  RowMatrix y;        // (K, signals) on the output times
  Eigen::VectorXd t;  // the output times (K)
};
struct ClimbEstimate {
  Eigen::VectorXd relative, time, scale, order;  // per signal: estimate / scale, time of the largest difference, scale, p_e
  Eigen::VectorXd excess;                        // per signal: (D_1/D_2) / the order's ratio (0 at round-off)
  double worst = 0.0;                            // largest relative estimate
  Eigen::Index signal = 0;                       // its signal
  double coarse = 0.0;                           // largest relative difference of the last pair
  double order_used = 0.0;                       // p_e of the worst signal
};
struct ClimbOutcome {
  long k = 0;
  ClimbEstimate estimate;
  std::vector<long> ks;
};
struct ClimbProblem {
  std::function<ClimbRun(long)> run;
  int order = 4;  // the base method's
  long k0 = 1;    // the first run (the stability limit, or 1)
  double tolerance = default_tolerance;
  Eigen::VectorXd floors;   // of each signal's scale
  int min_runs = 3;         // 4: the estimate from a second triple (errors that fall erratically with the step)
  // For the message when a run would exceed max_steps: the signals' names, the output
  // spacing, the output intervals, the budget, the method's name and an optional note.
  std::vector<std::string> names;
  double output_dt = 1e-3;
  long intervals = 1;
  long max_steps = 20000000;
  std::string what = "rk4";
  std::function<std::string()> note;
  // std::domain_error (naming the signal, its estimate, the time and the step)
  // when k runs would exceed max_steps.
  void check_budget(long k, const ClimbEstimate* last, long last_k) const;
};
ClimbOutcome climb_to_tolerance(const ClimbProblem& problem);

// The tolerance mode (simulate() calls it when options.tolerance > 0).
// std::invalid_argument for a tolerance <= 0, NaN, below minimum_tolerance or
// >= 1; std::domain_error naming the signal, the time and the step when the
// target cannot be reached within options.max_steps steps per run.
Trajectory simulate_to_tolerance(const Arm& arm, Workspace& ws, const JointTorques& torques,
                                 const SimulationOptions& options);

}  // namespace flexarm
