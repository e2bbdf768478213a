// Linearisation of a multiple-shooting horizon (docs/theory.md §14,
// docs/optimal_control.md): for every interval k of K at once, the end state
// Φ(x_k, u_k) of `substeps` steps of dt / substeps from the node state x_k
// with the torque u_k held (zero-order hold), and its exact Jacobians
// A_k = ∂Φ/∂x_k (2N × 2N), B_k = ∂Φ/∂u_k (2N × n).
//
// Φ and its Jacobians are those of rollout() (derivatives.hpp) of the single
// interval: the same steps and the same chain rule through the substeps, so
// the results agree with K one-interval rollouts to round-off. The intervals
// are independent (each starts from its own node state), so they can be
// computed on several threads; the result does not depend on the thread count.
//
// Every function checks its inputs and throws std::invalid_argument naming
// the argument; a diverging interval throws std::domain_error naming it.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "flexarm/arm.hpp"
#include "flexarm/integrators.hpp"

namespace flexarm {

struct HorizonOptions {
  // Method::rk4 or Method::semi_implicit_euler (a fixed-step map).
  Method method = Method::rk4;
  // Steps per interval; 0: the fewest stable steps (at least 1).
  int substeps = 0;
  // Worker threads (contiguous blocks of intervals, one derivative workspace
  // each); 0: one per hardware thread. Never more workers than intervals.
  int threads = 1;
  // Throw std::invalid_argument when dt / substeps exceeds the method's
  // stable step for the arm's highest frequency.
  bool check_stability = true;
};

struct HorizonLinearization {
  Eigen::MatrixXd end_states;     // K × 2N: row k is Φ(x_k, u_k)
  std::vector<Eigen::MatrixXd> A;  // K of 2N × 2N: ∂Φ/∂x_k (0 × 0 where not asked for)
  std::vector<Eigen::MatrixXd> B;  // K of 2N × n: ∂Φ/∂u_k (0 × 0 where not asked for)
  int substeps = 1;                // steps per interval used
};

// X: K × 2N node states (row k is x_k = (q, q̇) at the start of interval k);
// U: K × n torques (row k held over interval k); dt > 0 the interval length.
// sensitivities: empty (A_k, B_k of every interval) or K flags (only where
// true; the end states are always computed). No sensitivities at all: pass
// K false flags.
HorizonLinearization linearize_horizon(const Arm& arm, const Eigen::Ref<const Eigen::MatrixXd>& X,
                                       const Eigen::Ref<const Eigen::MatrixXd>& U, double dt,
                                       const std::vector<bool>& sensitivities = {},
                                       const HorizonOptions& options = {});

// The condensed QP of the linearised horizon: with
//   δx_{k+1} = A_k δx_k + B_k δu_k + d_k (k = 0..K−1) from δx_0,
// the state deviations are eliminated, δx_{k+1} = c_k + G_k δU (G_k's block j
// is A_k ⋯ A_{j+1} B_j for j ≤ k, zero after k), and
//   ½ Σ_k (|e_k + δx_{k+1}|²_{W_k} + |r_k + δu_k|²_R) = ½ δUᵀ H δU + gᵀ δU + const
// with H = blockdiag(R) + Σ_k G_kᵀ W_k G_k, g = blockdiag(R) r + Σ_k G_kᵀ W_k (e_k + c_k).
// In O(K²) by the backward recursions
// S_k = W_k + A_{k+1}ᵀ S_{k+1} A_{k+1}, λ_k = W_k (e_k + c_k) + A_{k+1}ᵀ λ_{k+1}:
// block (i, j ≤ i) of H is B_iᵀ S_i (G_i)_j, block j of g is B_jᵀ λ_j + R r_j.
struct CondensedHorizon {
  Eigen::MatrixXd H;  // K n × K n, exactly symmetric
  Eigen::VectorXd g;  // K n
  Eigen::MatrixXd G;  // K·2N × K n: rows k·2N … are G_k
  Eigen::MatrixXd c;  // K × 2N: row k is c_k
};
// A, B, W: K matrices each (2N × 2N, 2N × n, 2N × 2N; W_k weighs x_{k+1}, the
// last the terminal weight); d, e: K × 2N; dx0: 2N; R: n × n; r: K × n.
CondensedHorizon condense_horizon(const std::vector<Eigen::MatrixXd>& A, const std::vector<Eigen::MatrixXd>& B,
                                  const Eigen::Ref<const Eigen::MatrixXd>& d, const Eigen::Ref<const Eigen::VectorXd>& dx0,
                                  const std::vector<Eigen::MatrixXd>& W, const Eigen::Ref<const Eigen::MatrixXd>& R,
                                  const Eigen::Ref<const Eigen::MatrixXd>& e, const Eigen::Ref<const Eigen::MatrixXd>& r);

}  // namespace flexarm
