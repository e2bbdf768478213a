// Many independent copies of an arm, each advanced by one control interval
// per call with its torques held constant over the interval (a zero-order
// hold), on the thread pool of batch.hpp: the engine of the learning
// environments (docs/environments.md), one call per environment step.
//
// Per copy: its own Arm (e.g. with randomised payload, EI, damping or hub
// friction), Workspace, state x = (q, q̇) and integration:
// - rk4 / semi_implicit_euler: m fixed substeps of h/m per control interval
//   h, m chosen at reset from that copy's own arm, the smallest m with
//   h/m <= safety · stable_step(arm, zero torques, method) (or given;
//   safety 0.25 by default: ω_max h/m <= 0.7, where RK4 damps the highest
//   mode by less than 0.1 % per substep, against 17 % at the stable limit). The
//   substeps lie on the global grid t_K = K h/m, exactly the grid of
//   simulate() with dt = h/m and the torques as a zero-order-hold Table with
//   a switch every h; the torque is constant over each interval, so the
//   dynamics equal that simulation to round-off.
// - generalized_alpha: the implicit method of generalized_alpha.hpp (ρ∞ =
//   rho_inf) on the same grid, restarted with the new torque at every
//   control time as simulate() restarts at a breakpoint; no stability limit,
//   so m may be small (given); chosen, m is the rk4 rule's (the same
//   resolution of the fastest mode).
// - dopri5: the adaptive Dormand–Prince 5(4) pair of integrators.hpp with
//   tolerances rtol, atol, stopping on every control time (a torque switch);
//   its step-size controller carries over from interval to interval as in
//   simulate() with dt = h.
//
// After each step the stepper fills one row of outputs per copy (the
// sensors of the environments): q, q̇, the applied torque, the end effector
// p_n(l_n) from the exact (nonlinear, deformed) kinematics, the tip
// deflections w_i(l_i) and their rates, and the bending strain at given
// points, ε = w''(x) · depth/2 (docs/theory.md §3).
//
// A copy whose state becomes non-finite or leaves |x_k| <= divergence_bound
// (or whose mass matrix cannot be factorised) stops with status diverged and
// the reason; the other copies go on. Results do not depend on the number of threads.
//
// The copies run on worker threads started once (at the first step that has
// work for more than one) and kept until the stepper is destroyed, so a
// step starts no thread; the calling thread works too. Each thread owns a
// contiguous block of the copies (the same copies step after step, so their
// data stays in that core's cache) and helps with the others' blocks once its
// own is done. Copies reset with the same std::shared_ptr<const Arm> share it
// (read only), and keep the substep count chosen for it.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "flexarm/arm.hpp"
#include "flexarm/integrators.hpp"
#include "flexarm/simulate.hpp"
#include "flexarm/workspace.hpp"

namespace flexarm {

// A strain gauge: on link `link`, x [m] from its joint, on the surface at
// depth/2 from the neutral axis (depth: the section's size in the bending
// direction [m]).
struct StrainPoint {
  int link = 0;
  double x = 0.0;
  double depth = 0.0;
};

struct VectorStepperOptions {
  double control_dt = 0.01;  // [s], > 0: the hold interval h
  Method method = Method::rk4;  // rk4, semi_implicit_euler, generalized_alpha or dopri5
  double safety = 0.25;      // substep = h/m <= safety · stable step, in (0, 1]
  double rtol = 1e-8, atol = 1e-10;  // dopri5
  double rho_inf = default_rho_inf;  // generalized_alpha, in [0, 1]
  NewtonTangent tangent = NewtonTangent::exact;  // generalized_alpha's Newton matrix (simulate.hpp)
  bool clip_torques = false;  // clip τ_i to ±hubs[i].torque_limit before applying it
  // A copy whose |q_k| or |q̇_k| exceeds this (rad, m, rad/s, m/s) has diverged
  // (long before the state overflows; an arm never gets there physically).
  double divergence_bound = 1e6;
  std::vector<StrainPoint> strain;
  int threads = 0;            // 0: one per hardware thread (batch_threads)
};

class VectorStepper {
 public:
  enum Status : int { ok = 0, diverged = 1, unset = 2 };

  // `shape`: an arm of the shape every copy must have (links, modes).
  VectorStepper(const Arm& shape, int copies, VectorStepperOptions options);
  ~VectorStepper();
  VectorStepper(VectorStepper&&) noexcept;
  VectorStepper& operator=(VectorStepper&&) noexcept;

  int copies() const { return static_cast<int>(copies_.size()); }
  int n_links() const { return n_; }
  int dof() const { return dof_; }
  const VectorStepperOptions& options() const { return options_; }
  // Columns of an output row: q (N), q̇ (N), τ (n), end effector (2), tip
  // deflections (n), their rates (n), strains (len(strain)).
  int width() const { return 2 * dof_ + 3 * n_ + 2 + static_cast<int>(options_.strain.size()); }

  // Starts copy k afresh: its arm (same shape as `shape`), state at time 0,
  // and substeps (0: chosen from the arm, see above). Fills its output row
  // (τ = 0). Throws std::invalid_argument naming the argument.
  void reset(int k, std::shared_ptr<const Arm> arm, const VectorRef& q, const VectorRef& qd, int substeps = 0);

  // Advances every copy with active[k] (all when `active` is empty) by one
  // control interval under the torques tau.row(k) (copies × n), held
  // constant. Copies that are not active, diverged or unset keep their state.
  void step(const Eigen::Ref<const RowMatrix>& tau, const std::vector<char>& active = {});
  // The same, then after(k) for every copy k it advanced, on the thread that
  // advanced it, once its output row is filled (per-copy work of the caller,
  // e.g. observations and rewards, on the threads; after(k) may touch copy
  // k's own data only).
  void step(const Eigen::Ref<const RowMatrix>& tau, const std::vector<char>& active,
            const std::function<void(int)>& after);

  const RowMatrix& outputs() const { return outputs_; }  // copies × width()
  Status status(int k) const { return copies_.at(k).status; }
  const std::string& error(int k) const { return copies_.at(k).error; }
  int substeps(int k) const { return copies_.at(k).substeps; }
  double substep(int k) const { return options_.control_dt / copies_.at(k).substeps; }
  long control_steps(int k) const { return copies_.at(k).control_steps; }
  double time(int k) const { return static_cast<double>(copies_.at(k).control_steps) * options_.control_dt; }
  const Arm& arm(int k) const;
  Eigen::VectorXd state(int k) const { return copies_.at(k).x; }
  // Right-hand-side evaluations of copy k since its reset.
  long evaluations(int k) const { return copies_.at(k).evaluations; }

 private:
  struct Implicit;  // generalized_alpha: the integrator and its residual of the held torque
  class Pool;       // the worker threads
  // Aligned to a cache line: the copies of two threads never share one.
  struct alignas(64) Copy {
    Copy();
    ~Copy();
    Copy(Copy&&) noexcept;
    std::shared_ptr<const Arm> arm;
    std::unique_ptr<Workspace> ws;
    std::unique_ptr<DormandPrince54> adaptive;  // dopri5 only
    std::unique_ptr<SemiImplicitEuler> euler;   // semi_implicit_euler only
    std::unique_ptr<Implicit> implicit;         // generalized_alpha only
    Eigen::VectorXd x, tau, qdd;                // state (2N), held torque (n), scratch
    Eigen::MatrixXd strain_rows;                // strains = strain_rows · q (rows: strain points)
    int substeps = 1;
    const Arm* chosen_for = nullptr;  // the arm `substeps` was chosen from (0 at reset), if any
    long control_steps = 0, evaluations = 0;
    Status status = unset;
    std::string error;
  };
  void advance(Copy& c, const Eigen::Ref<const Eigen::RowVectorXd>& tau);
  void advance_implicit(Copy& c);
  void check_divergence(Copy& c, const std::string& failure);
  void record(Copy& c, Eigen::Index row);

  VectorStepperOptions options_;
  int n_ = 0, dof_ = 0;
  std::vector<int> mode_counts_;
  std::vector<Copy> copies_;
  RowMatrix outputs_;
  std::vector<int> todo_;        // copies to advance in this step
  std::unique_ptr<Pool> pool_;   // started at the first step with work for two threads
};

}  // namespace flexarm
