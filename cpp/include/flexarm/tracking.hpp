// Flexible inverse dynamics: the joint torques that make the arm follow a
// prescribed joint motion θ(t) (docs/theory.md §4 split into its joint and modal rows).
//
// With θ, θ̇, θ̈ prescribed, the lower (modal) rows of
//   M(q) q̈ + h(q, q̇) + K q + D q̇ + G(q) = B τ,   B = [I_n; 0]
// do not contain τ; they are the equations of the link vibrations driven by
// the joint motion:
//   M_δδ δ̈ = −[(M q̈ + h + G)_δ |_{δ̈ = 0} + K_δδ δ + D_δδ δ̇].
// track() integrates them for (δ, δ̇) by classic RK4 with fixed step dt,
// evaluating θ(t) at every stage time, and then reads the torques from the
// upper rows, τ = (M q̈ + h + G)_θ + D_θθ θ̇, with the full q̈ = (θ̈, δ̈). With
// every link rigid (no modes) there is nothing to integrate and τ is exactly
// the rigid-arm inverse dynamics.
//
// Time grid: t_k = t_start + k dt up to t_end (the last step shorter when
// t_end − t_start is not a whole number of steps, up to 1e-9 of a step);
// steps are split at the trajectory's breakpoints (cubic knots) with the left
// limit taken at the end of the first part. Outputs every record_every-th
// grid time and at t_end.
//
// method = generalized_alpha integrates the same modal rows implicitly
// (docs/theory.md §10; residual M_δδ δ̈ + (M q̈ + h + G)_δ|_{δ̈=0} + K_δδ δ +
// D_δδ δ̇, iteration matrix β' M_δδ + γ' D_δδ + K_δδ) with spectral radius
// rho_inf, restarting at the trajectory's breakpoints; it has no stability
// limit (check_stability never refuses it).
//
// Stability: RK4 on an undamped mode of angular frequency ω is stable while
// ω dt < 2√2 ≈ 2.83. With the joints prescribed, the modes that the modal rows
// integrate are those of the arm with its joints locked (M_δδ, K_δδ), whose
// highest frequency depends on the relative joint angles; the check refuses
// dt > 2.78/ω_max, ω_max the highest locked-joint frequency over the straight
// arm and 33 configurations sampled evenly in time along the trajectory.
//
// Elastic joints (docs/theory.md §21.7, reduced rotor model only): the links
// see only the joint torque τ_link = k (q_m − θ) + d (q̇_m − θ̇), so the
// tracking above runs on the same arm with its joints made rigid (same hubs;
// the rotor is not on the link side) and gives τ_link(t), θ(t), δ(t). Then
// q_m = θ + e with k e + d ė = τ_link (d = 0: e = τ_link/k; d > 0: e from
// e(t_start) = τ_link/k by RK4 on the output grid, τ_link between grid points
// from its cubic Hermite interpolant) and the motor torque is
// τ_m = J_m r² q̈_m + b_m q̇_m + τ_link. τ̇_link and τ̈_link come from 7-point
// finite-difference stencils (Fornberg weights; one-sided near the ends) on
// the fine grid of step dt, whose difference from the 5-point stencils is
// the error estimate motor_torque_error. The trajectory must be C⁴
// (continuity() >= 4, profile nonic): θ⁗ enters τ_m.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <limits>
#include <string>

#include "flexarm/arm.hpp"
#include "flexarm/generalized_alpha.hpp"
#include "flexarm/integrators.hpp"
#include "flexarm/joint_trajectory.hpp"
#include "flexarm/workspace.hpp"

namespace flexarm {

// Initial modal state: static — the (quasi-)static equilibrium of the modal
// rows at t_start, K δ + (M q̈ + h + G)_δ(θ_0, θ̇_0, θ̈_0, δ, δ̇ = 0, δ̈ = 0) = 0,
// which for a motion starting at rest is the deflection under gravity; zero —
// δ = 0. δ̇ = 0 in both.
enum class InitialModes { static_equilibrium, zero };
// "static" / "zero"; std::invalid_argument naming `initial_modes` otherwise.
InitialModes initial_modes_from_name(const std::string& name);

struct TrackingOptions {
  double dt = 1e-4;                                        // fixed step [s], > 0
  Method method = Method::rk4;                             // rk4 or generalized_alpha
  double rho_inf = default_rho_inf;                        // generalized_alpha: spectral radius in [0, 1]
  int record_every = 1;                                    // >= 1
  double t_end = std::numeric_limits<double>::quiet_NaN();  // NaN: the trajectory's end time
  InitialModes initial_modes = InitialModes::static_equilibrium;
  bool check_stability = true;
  int static_max_iterations = 200;    // fixed-point iterations for the static start
  double static_tolerance = 1e-14;    // relative change of δ that ends them
  std::function<void()> poll;         // called about every poll_interval steps; may throw
  long poll_interval = 4096;
};

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// K output samples, one row per output time.
struct TrackingResult {
  Eigen::VectorXd t;                 // (K) [s]
  RowMatrix q, qd, qdd;              // (K, N): θ prescribed, δ integrated, then q_m of each elastic joint
  RowMatrix tau;                     // (K, n) joint inputs [N m]: motor torque (after the gear) of an elastic joint
  RowMatrix link_torques;            // (K, n) torque on each link's hub [N m]: the joint spring and damper of an
                                     // elastic joint, tau of a rigid one
  RowMatrix reaction_forces;         // (K, 2n): world (x, y) force at joint i on everything beyond it [N]
  RowMatrix tip_deflections;         // (K, n): w_i(l_i) [m]
  RowMatrix end_effector;            // (K, 2): p_n(l_n) of the deformed arm [m]
  RowMatrix end_effector_velocity;   // (K, 2) [m/s]
  RowMatrix end_effector_acceleration;  // (K, 2) [m/s²]
  RowMatrix commanded_end_effector;  // (K, 2): the rigid arm at θ(t) [m]
  RowMatrix com_position, com_velocity, com_acceleration;  // (K, 2n): link centres of mass
  double dt = 0.0;
  int record_every = 1;
  long steps = 0;                    // steps taken (split steps count twice)
  double stable_step = 0.0;          // 2.78/ω_max [s] (inf for rigid links)
  int static_iterations = 0;         // iterations of the static start
  double motor_torque_error = 0.0;   // elastic joints: estimated largest error of tau from the differentiation [N m]
};

// Largest RK4 step [s] accepted by track(): 2.78/ω_max as described above;
// +inf when every link is rigid. The second form uses the straight arm and
// the configuration theta0 only.
double tracking_step_limit(const Arm& arm, const JointTrajectory& trajectory);
double tracking_step_limit(const Arm& arm, const Eigen::Ref<const Eigen::VectorXd>& theta0);

// Throws std::invalid_argument (naming the argument and the fix) for bad
// options, std::domain_error (with the time) if the modal state stops being finite.
TrackingResult track(const Arm& arm, Workspace& ws, const JointTrajectory& trajectory,
                     const TrackingOptions& options);
TrackingResult track(const Arm& arm, const JointTrajectory& trajectory, const TrackingOptions& options);

}  // namespace flexarm
