// Time integrators for second-order systems q̈ = f(t, q, q̇), such as the
// equations of motion of docs/theory.md §4. The state is x = (q, q̇) (2N entries,
// positions first). Every stepper preallocates its stages: a step never
// allocates.
//
// - Rk4: classic fixed-step Runge–Kutta of order 4. Stable for the undamped
//   oscillator while ω h < 2√2 ≈ 2.83; rk4_stability_factor = 2.78 keeps a
//   small margin for modal damping and for the frequencies changing with the
//   configuration.
// - SemiImplicitEuler: symplectic Euler (q̇ first, then q with the new q̇),
//   order 1, stable while ω h < 2; its energy error stays bounded instead of
//   drifting.
// - Rk8: fixed-step Runge–Kutta of order 8 on the 12 stages of Dormand and
//   Prince's 8(5,3) pair (the DOP853 code of Hairer, Nørsett & Wanner,
//   Solving ODEs I, §II.10), without its error estimators. 12 evaluations a
//   step. Stable for the undamped oscillator while ω h < 5.96;
//   rk8_stability_factor = 5.86 keeps RK4's margin. Where the step is set by
//   accuracy rather than stability (lightly damped fast modes that must keep
//   their phase) its error falls as h⁸: the tolerance mode's base on such
//   arms (docs/theory.md §11.4).
// - DormandPrince54: explicit embedded pair of orders 5(4) (Dormand & Prince
//   1980) with the step-size controller of Hairer, Nørsett & Wanner, Solving
//   ODEs I, §II.4 (error norm, safety factor, PI stabilisation β = 0.04 as in
//   their DOPRI5 code). advance() lands exactly on a target time by clipping
//   the last step, so breakpoints of the inputs and output times are hit
//   exactly without interpolation.
//
// - GeneralizedAlpha (generalized_alpha.hpp): implicit, order 2, fixed step,
//   unconditionally stable for linear problems (no stability limit), high
//   frequencies damped to rho_inf per step.
// - ExponentialRosenbrock (exponential_rosenbrock.hpp): exprb32, order 3,
//   fixed step, exact for the linearisation over each step (no stability
//   limit, no numerical damping of the fast modes).
//
// A step that ends on a breakpoint of the inputs (a time where τ(t) jumps)
// evaluates its last stages just before the breakpoint (the left limit), so
// that each step only sees one smooth piece of the input and keeps its order.
#pragma once

#include <Eigen/Core>
#include <complex>
#include <functional>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace flexarm {

using VectorRef = Eigen::Ref<const Eigen::VectorXd>;

enum class Method { rk4, semi_implicit_euler, dopri5, generalized_alpha, exponential_rosenbrock, rk8 };

// Every accepted method name with the method it selects, canonical names
// first: "rk4", "semi_implicit_euler", "dopri5", "generalized_alpha",
// "exponential_rosenbrock", "rk8", then the aliases "euler", "symplectic_euler",
// "rk45", "genalpha", "generalized-alpha", "exprb32". The one list every entry point (C++, Python, CLI) uses.
const std::vector<std::pair<std::string, Method>>& method_names();
// The method of a name of method_names(); throws std::invalid_argument naming
// `method` otherwise.
Method method_from_name(const std::string& name);
// Canonical name: "rk4", "semi_implicit_euler", "dopri5", "generalized_alpha",
// "exponential_rosenbrock", "rk8".
std::string method_name(Method method);

// ω h limits of the fixed-step methods for an undamped mode of angular frequency ω.
constexpr double rk4_stability_factor = 2.78;
constexpr double semi_implicit_euler_stability_factor = 2.0;
constexpr double rk8_stability_factor = 5.86;
// Whether a method is explicit with a fixed step (rk4, rk8,
// semi_implicit_euler): the ones with a stability limit.
bool is_explicit_fixed_step(Method method);
// R(z) of an explicit Runge–Kutta method (rk4, rk8): the factor a step of
// size h multiplies a solution of ẋ = λ x by, z = h λ. RK4: the Taylor
// polynomial of exp of degree 4; RK8: degree 12, from its tableau
// (R(z) = 1 + Σ_k z^{k+1} bᵀ A^k 1), exp's Taylor polynomial to degree 8.
// Throws std::invalid_argument for the other methods.
std::complex<double> amplification_factor(Method method, std::complex<double> z);
// Largest stable fixed step [s] for a highest angular frequency omega_max
// [rad/s]: factor / ω_max; +inf for dopri5 (adaptive), generalized_alpha
// (implicit, unconditionally stable), exponential_rosenbrock (exact for the
// linearisation over a step) or omega_max = 0.
double stable_step_limit(Method method, double omega_max);

// q̈ = f(t, q, q̇).
class SecondOrderSystem {
 public:
  virtual ~SecondOrderSystem() = default;
  virtual int dof() const = 0;
  virtual void acceleration(double t, const VectorRef& q, const VectorRef& qd,
                            Eigen::Ref<Eigen::VectorXd> qdd) = 0;
};

class Rk4 {
 public:
  explicit Rk4(int dof);
  // x ← x(t + h), in place. end_on_breakpoint: evaluate the stage at t + h
  // with the left limit of the inputs.
  void step(SecondOrderSystem& system, double t, double h, Eigen::Ref<Eigen::VectorXd> x,
            bool end_on_breakpoint = false);

 private:
  int n_;
  Eigen::VectorXd k1_, k2_, k3_, k4_, xs_;
};

class SemiImplicitEuler {
 public:
  explicit SemiImplicitEuler(int dof);
  // q̇ ← q̇ + h f(t, q, q̇), then q ← q + h q̇ (the new q̇).
  void step(SecondOrderSystem& system, double t, double h, Eigen::Ref<Eigen::VectorXd> x,
            bool end_on_breakpoint = false);

 private:
  int n_;
  Eigen::VectorXd qdd_;
};

class Rk8 {
 public:
  explicit Rk8(int dof);
  // x ← x(t + h), in place. end_on_breakpoint: evaluate the stage at t + h
  // (the last, c = 1) with the left limit of the inputs.
  void step(SecondOrderSystem& system, double t, double h, Eigen::Ref<Eigen::VectorXd> x,
            bool end_on_breakpoint = false);

  static constexpr int stages = 12;

 private:
  int n_;
  Eigen::MatrixXd k_;  // 2N × 12: the stage derivatives
  Eigen::VectorXd xs_;
};

struct AdaptiveSettings {
  double rtol = 1e-8;   // relative tolerance per component
  double atol = 1e-10;  // absolute tolerance per component (units of q and q̇)
  double safety = 0.9;
  double min_factor = 0.2;  // bounds of h_new / h
  double max_factor = 10.0;
  double beta = 0.04;  // PI stabilisation exponent (0 gives the plain controller)
  double max_step = std::numeric_limits<double>::infinity();
  long max_steps = 100'000'000;  // accepted + rejected, over the whole run
  // Called every poll_interval accepted steps (e.g. to check for Ctrl-C); may throw.
  std::function<void()> poll;
  long poll_interval = 4096;
};

// DOPRI5's tolerances, checked: rtol 0 or at least 100 machine epsilons (below
// that the error control asks for steps that round-off cannot give, and the run
// does not end), atol > 0 (a state component at 0, as every one of an arm at
// rest, has no relative scale). Throws std::invalid_argument naming the field.
constexpr double minimum_rtol = 100.0 * std::numeric_limits<double>::epsilon();
void check_adaptive_tolerances(double rtol, double atol);

class DormandPrince54 {
 public:
  DormandPrince54(int dof, AdaptiveSettings settings = {});

  // Integrate from (t, x) to exactly t_target > t; on return t == t_target.
  // target_is_breakpoint: the inputs jump at t_target, so the last stages
  // use their left limit and the next step starts afresh (no FSAL reuse).
  // Throws std::domain_error when the step size underflows or the state
  // becomes non-finite, std::runtime_error after settings.max_steps steps.
  void advance(SecondOrderSystem& system, double& t, double t_target, Eigen::Ref<Eigen::VectorXd> x,
               bool target_is_breakpoint = false);

  long accepted_steps() const { return accepted_; }
  long rejected_steps() const { return rejected_; }
  long evaluations() const { return evaluations_; }
  // Step size the controller proposes next (0 before the first step).
  double proposed_step() const { return h_; }

 private:
  void evaluate(SecondOrderSystem& system, double t, const Eigen::VectorXd& x, Eigen::VectorXd& k);
  double initial_step(SecondOrderSystem& system, double t, const Eigen::VectorXd& x, double span);
  double error_norm(const Eigen::VectorXd& x0, const Eigen::VectorXd& x1) const;

  int n_;
  AdaptiveSettings s_;
  Eigen::VectorXd x0_, xs_, x1_, err_, k1_, k2_, k3_, k4_, k5_, k6_, k7_;
  bool have_k1_ = false;  // k1_ holds f(t, x) (first same as last)
  double h_ = 0.0, previous_error_ = 1e-4;
  bool last_rejected_ = false;
  long accepted_ = 0, rejected_ = 0, evaluations_ = 0;
};

}  // namespace flexarm
