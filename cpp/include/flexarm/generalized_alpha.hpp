// Generalized-α time integration (docs/theory.md §10) of second-order
// equations written as a residual,
//   r(t, q, q̇, q̈) = M(q) q̈ + f(t, q, q̇) = 0,
// in the form of Arnold & Brüls (2007) for nonlinear multibody systems, with
// the parameters of Chung & Hulbert (1993) for a spectral radius ρ∞ ∈ [0, 1]
// at infinite frequency:
//   α_m = (2ρ∞ − 1)/(ρ∞ + 1),  α_f = ρ∞/(ρ∞ + 1),  γ = ½ + α_f − α_m,  β = ¼ (γ + ½)².
// State per step: q_k, q̇_k, the true acceleration q̈_k (satisfying the
// equations at t_k) and the auxiliary acceleration a_k, with
//   (1 − α_m) a_{k+1} + α_m a_k = (1 − α_f) q̈_{k+1} + α_f q̈_k,
//   q̇_{k+1} = q̇_k + h (1 − γ) a_k + h γ a_{k+1},
//   q_{k+1} = q_k + h q̇_k + h² (½ − β) a_k + h² β a_{k+1}.
// The equations at t_{k+1} are solved by Newton iterations on the increment
// Δq with the iteration matrix S = β' M + γ' C_t + K_t (β' = (1 − α_m)/(β h²
// (1 − α_f)), γ' = γ/(β h)), C_t ≈ ∂r/∂q̇ and K_t ≈ ∂r/∂q supplied by the
// system: q ← q + Δq, q̇ ← q̇ + γ' Δq, q̈ ← q̈ + β' Δq. An approximate S, or
// one kept from an earlier iterate, only slows the convergence; the solution
// is the same. They also stop when Δq reaches the round-off of q (a few ulps
// of ‖q‖∞ + ‖h q̇‖∞ + ‖h² q̈‖∞), where the residual cannot fall further.
//
// Second-order accurate; unconditionally stable for linear problems; the
// high frequencies are damped to ρ∞ per step (ρ∞ = 1: the trapezoidal rule,
// no numerical damping; ρ∞ = 0: asymptotic annihilation in one step).
//
// A step never allocates: every buffer, the matrix and its LU factorisation
// are sized at construction.
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>
#include <string>

namespace flexarm {

using VectorRef = Eigen::Ref<const Eigen::VectorXd>;

// The equations M(q) q̈ + f(t, q, q̇) = 0 seen by the implicit integrator.
class ResidualSystem {
 public:
  virtual ~ResidualSystem() = default;
  virtual int dof() const = 0;
  // r = M(q) q̈ + f(t, q, q̇). Returns the size of its terms (e.g. the largest
  // |entry| of any one force that is summed into r, > 0 unless all vanish):
  // the Newton iterations stop when ‖r‖∞ <= tolerance · size.
  // left_limit: evaluate inputs that jump at t just before t.
  virtual double residual(double t, const VectorRef& q, const VectorRef& qd, const VectorRef& qdd,
                          Eigen::Ref<Eigen::VectorXd> r, bool left_limit) = 0;
  // M at (t, q), for the consistent initial acceleration q̈ = −M⁻¹ f.
  virtual void mass_matrix(double t, const VectorRef& q, Eigen::Ref<Eigen::MatrixXd> M) = 0;
  // S = beta_p M(q) + gamma_p C_t + K_t at the given state, C_t ≈ ∂r/∂q̇,
  // K_t ≈ ∂r/∂q (any approximation that keeps S non-singular converges).
  virtual void iteration_matrix(double t, const VectorRef& q, const VectorRef& qd, const VectorRef& qdd,
                                double beta_p, double gamma_p, Eigen::Ref<Eigen::MatrixXd> S) = 0;
};

// When the iteration matrix is rebuilt and factorised.
enum class JacobianUpdate {
  every_step,  // at the predictor of every step
  when_slow,   // kept across steps; rebuilt when the step size changes (by more than 0.1 %), and at
               // the current iterate when the iterations contract slower than settings.slow_rate
               // or diverge (at most settings.max_rebuilds times per step; a diverging update is
               // undone first), or (once per step) from the predictor when they fail
  every_iteration,  // at every iterate: Newton's method proper (quadratic with an exact matrix)
};

// The default spectral radius at infinite frequency of generalized_alpha: the
// one definition every settings struct (SimulationOptions, TrackingOptions)
// and binding reads.
constexpr double default_rho_inf = 0.8;

struct GeneralizedAlphaSettings {
  double rho_inf = default_rho_inf;  // spectral radius at infinite frequency, in [0, 1]
  double tolerance = 1e-9;          // ‖r‖∞ <= tolerance · size of the terms
  double increment_tolerance = 1e-12;  // or the ‖Δq‖∞ still to come <= this · ‖h² q̈‖∞, converging
  int max_iterations = 25;
  JacobianUpdate jacobian_update = JacobianUpdate::when_slow;
  double slow_rate = 0.3;  // contraction ‖Δ_k‖/‖Δ_{k−1}‖ above which S is rebuilt (when_slow)
  int max_rebuilds = 4;    // when_slow: rebuilds at the iterate per step
  // A step whose iterations fail is redone as 2, 4, … 2^max_halvings equal
  // steps (Newton's basin can be smaller than the step: fast rotation).
  int max_halvings = 3;
};

// The Chung–Hulbert parameters for rho_inf; std::invalid_argument naming
// rho_inf when it is not in [0, 1] (NaN included).
struct GeneralizedAlphaParameters {
  double alpha_m, alpha_f, gamma, beta;
  explicit GeneralizedAlphaParameters(double rho_inf);
};

class GeneralizedAlpha {
 public:
  GeneralizedAlpha(int dof, GeneralizedAlphaSettings settings = {});

  // Sets (q, q̇) at time t, the true acceleration from the equations
  // (q̈ = −M⁻¹ r(t, q, q̇, 0), inputs right-continuous at t) and a = q̈.
  // Also used to restart after a jump of the inputs at t.
  void initialize(ResidualSystem& system, double t, const VectorRef& q, const VectorRef& qd);
  // One step from t to t + h. end_on_breakpoint: the inputs jump at t + h;
  // the equations there use their left limit (call initialize() after it to
  // continue with the right limit). When Newton does not converge, the
  // interval is redone in 2, 4, … equal steps (settings.max_halvings); then
  // throws std::domain_error naming the time, the residual and a hint.
  void step(ResidualSystem& system, double t, double h, bool end_on_breakpoint = false);

  const Eigen::VectorXd& q() const { return q_; }
  const Eigen::VectorXd& qd() const { return qd_; }
  const Eigen::VectorXd& qdd() const { return qdd_; }
  const Eigen::VectorXd& auxiliary_acceleration() const { return a_; }
  const GeneralizedAlphaParameters& parameters() const { return p_; }
  const GeneralizedAlphaSettings& settings() const { return s_; }

  long steps() const { return steps_; }
  long iterations() const { return iterations_; }           // Newton iterations (solves)
  long residual_evaluations() const { return residuals_; }
  long factorizations() const { return factorizations_; }
  long split_steps() const { return split_steps_; }  // steps that were redone in parts

 private:
  bool try_step(ResidualSystem& system, double t, double h, bool end_on_breakpoint, double& residual);
  void factorize(ResidualSystem& system, double t, double h);
  void predict(double h);
  bool iterate(ResidualSystem& system, double t_eval, double h, bool left_limit, double& last_residual);

  int n_;
  GeneralizedAlphaSettings s_;
  GeneralizedAlphaParameters p_;
  Eigen::VectorXd q_, qd_, qdd_, a_;            // state at the start (then end) of the step
  Eigen::VectorXd q0_, qd0_, qdd0_, a0_;        // state at the start of the (part of the) step
  Eigen::VectorXd start_q_, start_qd_, start_qdd_, start_a_;  // at the start of a step being split
  Eigen::VectorXd r_, dq_;
  Eigen::MatrixXd S_;
  Eigen::PartialPivLU<Eigen::MatrixXd> lu_;
  double h_factored_ = 0.0;  // step of the current factorisation (0: none)
  long steps_ = 0, iterations_ = 0, residuals_ = 0, factorizations_ = 0, split_steps_ = 0;
};

}  // namespace flexarm
