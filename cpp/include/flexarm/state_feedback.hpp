// Whole-arm state feedback (docs/theory.md §15): the joint torques
//   τ(t) = τ_ff(t) − K (x − x_ref(t)),   x = (q, q̇) (2N entries),
// with K of shape (n, 2N) (e.g. from an LQR design on the linearisation),
// x_ref a constant state or a piecewise-linear table of states over time
// (held at the first state before its first time and at the last after its
// last), and τ_ff optional per-joint time profiles. It acts on all joints at
// once, so it is passed as the whole torques argument (JointTorques), not as
// one entry per joint. Evaluation does not allocate; the object is immutable.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "flexarm/torque_inputs.hpp"

namespace flexarm {

class StateFeedback {
 public:
  using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  // Constant reference: `reference` empty (x_ref = 0) or 2N entries.
  // feedforward: empty or one profile per joint (K.rows()).
  StateFeedback(Eigen::MatrixXd gain, Eigen::VectorXd reference = {}, std::vector<TorqueProfile> feedforward = {});
  // Reference table: reference_times (T >= 1, strictly increasing) and
  // reference_states (T × 2N), linear in between.
  StateFeedback(Eigen::MatrixXd gain, std::vector<double> reference_times, RowMatrix reference_states,
                std::vector<TorqueProfile> feedforward = {});

  int joints() const { return static_cast<int>(gain_.rows()); }
  int states() const { return static_cast<int>(gain_.cols()); }
  const Eigen::MatrixXd& gain() const { return gain_; }
  const std::vector<double>& reference_times() const { return times_; }
  const RowMatrix& reference_states() const { return states_; }  // T × 2N (T = 1: constant)
  const std::vector<TorqueProfile>& feedforward() const { return feedforward_; }

  // Checks the shapes against an arm of n_joints joints and dof coordinates
  // (K must be (n_joints, 2 dof)); dof < 0 skips that check. Names the field
  // (`name`.K, `name`.reference, `name`.feedforward[i]).
  void validate(int n_joints, int dof, const std::string& name = "torques") const;
  // x_ref at t into out (2N entries, preallocated).
  void reference(double t, Eigen::Ref<Eigen::VectorXd> out) const;
  // τ at (t, q, q̇) into tau (n entries); q, q̇ of N = states()/2 entries.
  void evaluate(double t, const VectorRef& q, const VectorRef& qd, Eigen::Ref<Eigen::VectorXd> tau) const;
  // The reference table's times and the feed-forward's breakpoints, sorted.
  std::vector<double> breakpoints() const;
  std::string describe() const;

 private:
  void check(const std::string& name) const;
  Eigen::MatrixXd gain_;
  std::vector<double> times_;  // empty: constant reference (states_ has one row)
  RowMatrix states_;
  std::vector<TorqueProfile> feedforward_;
};

}  // namespace flexarm
