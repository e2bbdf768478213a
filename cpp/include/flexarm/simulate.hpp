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
// profile does not cost them their order; generalized_alpha then restarts
// from the equations with the inputs' right limit (q̈ and its auxiliary
// acceleration a set to the new consistent acceleration).
//
// generalized_alpha (docs/theory.md §10) solves the residual
//   r = M(q) q̈ + h + K q + D q̇ + G − B τ(t, q, q̇) = 0
// by Newton iterations on the matrix S = ∂r/∂q + γ' ∂r/∂q̇ + β' ∂r/∂q̈.
// NewtonTangent::exact (the default) differentiates every term: the inertial
// forces, stiffness, damping and joints exactly by dual numbers
// (inverse_dynamics_tangent, derivatives.hpp), the torques through the
// derivatives their sources report (JointPD: kp, kd; StateFeedback: its
// gain; a Python callable reports none). NewtonTangent::modified leaves out
// the inertial forces' tangent ∂(M q̈ + h + G)/∂q, ∂h/∂q̇: S = β' M +
// γ' (D − B ∂τ/∂q̇) + K_t − B ∂τ/∂q (modified Newton: linear convergence,
// and failures for fast light arms, docs/theory.md §10).
#pragma once

#include <Eigen/Core>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "flexarm/arm.hpp"
#include "flexarm/derivatives.hpp"
#include "flexarm/generalized_alpha.hpp"
#include "flexarm/integrators.hpp"
#include "flexarm/stability.hpp"
#include "flexarm/torque_inputs.hpp"
#include "flexarm/workspace.hpp"

namespace flexarm {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// The Newton matrix of generalized_alpha (see above).
enum class NewtonTangent {
  exact,     // every term differentiated (quadratic convergence)
  modified,  // the inertial forces' tangent left out
};
// "exact" / "modified"; std::invalid_argument naming `tangent` otherwise.
NewtonTangent newton_tangent_from_name(const std::string& name);
std::string newton_tangent_name(NewtonTangent tangent);

// The settings of a simulation: the one definition of their defaults and
// checks (check()), used by simulate, simulate_batch, the Python entry points,
// the model file's [simulation] table and the CLI (bound once as
// flexarm.SimulationOptions). A new setting is one field here, one line in
// check() and one property in the binding.
struct SimulationOptions {
  double t_end = 1.0;  // [s], > 0
  double dt = 1e-4;    // [s], > 0: the fixed step, or the output spacing of dopri5
  Method method = Method::rk4;
  int record_every = 1;  // record every record_every-th step (>= 1)
  double rtol = 1e-8;    // dopri5 tolerances
  double atol = 1e-10;
  // generalized_alpha: spectral radius at infinite frequency, in [0, 1]
  // (1: no numerical damping; lower values damp the modes above about
  // 1/(2 dt) Hz faster); the Newton tolerance on the residual relative to
  // the size of its terms, or on the increment (the iterations stop when the
  // increment still to come, predicted from their contraction, is at most
  // newton_increment_tolerance · ‖h² q̈‖∞, the step's own motion, so that the
  // acceleration it leaves wrong is that fraction of the accelerations; 0: only
  // at round-off), and when the iteration matrix is rebuilt.
  double rho_inf = default_rho_inf;
  double newton_tolerance = 1e-9;
  double newton_increment_tolerance = 1e-12;
  JacobianUpdate jacobian_update = JacobianUpdate::when_slow;
  NewtonTangent tangent = NewtonTangent::exact;
  // Refuse a fixed step of an explicit method above its stability limit
  // (stable_step(arm, torques, method): the arm's highest mode with the
  // JointPD gains); never refuses generalized_alpha.
  bool check_stability = true;
  // Tolerance-driven mode (tolerance > 0; docs/theory.md §11.1, tolerance.hpp):
  // the method and the step are chosen so that every recorded signal's
  // global error is at most `tolerance` of its range (floored at
  // angle_floor [rad] for the hub angles, length_floor [m] for deflections
  // and positions, torque_floor [N m] for the torques); dt and
  // record_every are then not used; output_dt is the output spacing (0: the
  // default of default_output_spacing(t_end)). auto_method: choose the base
  // method (rk4; rk8 when RK4's stable step is below the output spacing; or
  // generalized_alpha with rho_inf = 1 for a damped, stiff arm:
  // damped_and_stiff of tolerance.hpp); false: use `method` (rk4, rk8,
  // exponential_rosenbrock or generalized_alpha) as given.
  double tolerance = 0.0;
  double output_dt = 0.0;
  double angle_floor = 1e-6;
  double length_floor = 1e-6;
  double torque_floor = 1e-6;
  bool auto_method = true;
  long max_steps = 20'000'000;  // tolerance mode: the most steps one run may take
  // Tolerance mode: the threads of its first three runs (steps H/k0, H/2k0,
  // H/4k0, which every climb makes; docs/theory.md §11.1). 0: two when the
  // machine has two hardware threads, else one; 1: one after the other; 2 or
  // more: two. The finest run goes on a second thread while the two coarser
  // ones run here, so the three take about the finest's time; the result is
  // the same to the bit. Always one for a Python callable (a function source);
  // a batch of more than one worker sets 0 to 1.
  int threads = 0;
  // Run-time stability monitor of the explicit fixed-step methods (rk4, rk8,
  // semi_implicit_euler; stability_monitor.hpp): about every
  // monitor_interval steps the step is checked against the eigenvalues of
  // the linearised equations at the current state, feedback gains included;
  // a step outside the method's stability region stops the run
  // (std::domain_error with the time and the limit). 0 turns it off;
  // check_stability = false turns it off too.
  long monitor_interval = 256;
  // Clip every joint torque to the arm's limits, |τ_i| <= hubs[i].torque_limit
  // (arm.torque_limits()), before it drives the arm; the recorded torque is
  // the clipped one. Off by default: the simulation applies what it is given.
  bool clip_torques = false;
  Eigen::VectorXd q0;   // initial q (N entries); empty means zero
  Eigen::VectorXd qd0;  // initial q̇ (N entries); empty means zero
  // Called about every poll_interval steps (e.g. to let Python handle
  // Ctrl-C); may throw to abort the simulation. The tolerance mode with
  // threads != 1 calls it from its second thread too, at the same time as
  // from this one: it must be safe to call concurrently.
  std::function<void()> poll;
  long poll_interval = 4096;

  // The checks that need no arm (std::invalid_argument naming the field and the fix).
  void check() const;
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
  long evaluations = 0;     // right-hand-side evaluations (forward dynamics calls; residuals for generalized_alpha)
  double rho_inf = 0.0;     // generalized_alpha only
  long newton_iterations = 0;  // generalized_alpha: linear solves
  long factorizations = 0;     // generalized_alpha: iteration matrices built and factorised
  // Tolerance-driven runs only (empty / zero otherwise; docs/theory.md §11.1):
  double tolerance = 0.0;                  // the target
  double output_dt = 0.0;                  // the output spacing used [s]
  std::string error_estimator;             // how error_estimate was obtained ("richardson")
  std::vector<std::string> error_signals;  // theta[i], tip_deflection[i], end_effector_x/_y, tau[i]
  Eigen::VectorXd error_estimate;          // per signal: estimated max |error| / max(range, floor)
  Eigen::VectorXd error_time;              // per signal: time [s] of the largest estimated error
  Eigen::VectorXd signal_scale;            // per signal: max(range, floor) it is relative to
  std::vector<double> run_steps;           // the fixed step of every run made, in order [s]
  long total_steps = 0;                    // steps of all those runs (the cost of the estimate included)
  long total_evaluations = 0;              // evaluations of all those runs
};

// The arm's equations as a residual for the implicit integrator (docs/theory.md §4):
// r = M q̈ + h + K q + D q̇ + G − B τ(t, q, q̇), with the iteration matrix
// described at the top of this file. Holds every buffer it needs (the dual
// numbers' workspace of the exact tangent is built at its first use).
class ArmResidual final : public ResidualSystem {
 public:
  ArmResidual(const Arm& arm, Workspace& ws, const JointTorques& torques,
              NewtonTangent tangent = NewtonTangent::exact);
  ~ArmResidual() override;
  int dof() const override { return arm_.dof(); }
  double residual(double t, const VectorRef& q, const VectorRef& qd, const VectorRef& qdd,
                  Eigen::Ref<Eigen::VectorXd> r, bool left_limit) override;
  void mass_matrix(double t, const VectorRef& q, Eigen::Ref<Eigen::MatrixXd> M) override;
  void iteration_matrix(double t, const VectorRef& q, const VectorRef& qd, const VectorRef& qdd, double beta_p,
                        double gamma_p, Eigen::Ref<Eigen::MatrixXd> S) override;
  NewtonTangent tangent() const { return tangent_; }

  long evaluations = 0;  // residual evaluations

 private:
  const Arm& arm_;
  Workspace& ws_;
  const JointTorques& torques_;
  NewtonTangent tangent_;
  std::unique_ptr<DerivativeWorkspace> dws_;
  Eigen::VectorXd tau_, force_;
  Eigen::MatrixXd dtau_dq_, dtau_dqd_;
};

// max_angular_frequency(arm, torques) and stable_step(arm, torques, method):
// flexarm/stability.hpp.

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
