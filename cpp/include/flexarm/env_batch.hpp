// The per-step logic of the learning environments in C++ (docs/environments.md):
// copies of a task on a VectorStepper, one call per environment step for all
// of them. Per copy: the action (torques, or torque rates integrated into
// the held torque), clipped to the limits; an action delay of whole control
// steps; the physics step (vector_stepper.hpp); the observation (chosen
// columns of the stepper's output row, plus Gaussian noise from the copy's
// own generator, plus the goal terms of the task); the reward of the task
// (costs integrated over the control step plus a success bonus); success,
// the time limit and divergence.
//
// Episodes start in reset(): the arm, the initial state, the goal and the
// noise seed are drawn by the caller (flexarm.envs draws them in Python from
// the copy's numpy generator), so a copy's episode depends only on them and
// on its actions, never on the other copies or the threads.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <random>
#include <vector>

#include "flexarm/vector_stepper.hpp"

namespace flexarm {

enum class EnvTask { rest_to_rest, tip_reach };

// Weights w_k of the cost terms and the success tolerances (flexarm.envs.tasks).
struct EnvReward {
  // RestToRest: angle_error, joint_rate, deflection, deflection_rate, torque;
  // TipReach: position_error, joint_rate, deflection_rate, torque.
  double angle_error = 1.0, position_error = 100.0, joint_rate = 0.01, deflection = 100.0, deflection_rate = 1.0,
         torque = 0.01, success = 10.0;
  double tol_angle = 0.01, tol_position = 5e-3, tol_joint_rate = 0.02, tol_deflection = 1e-3,
         tol_deflection_rate = 0.01;
  bool terminate_on_success = true;
};

struct EnvSpec {
  EnvTask task = EnvTask::rest_to_rest;
  Eigen::VectorXd torque_limits;       // (n) [N m], > 0
  bool rate_action = false;            // actions are torque rates [N m/s]
  Eigen::VectorXd torque_rate_limits;  // (n) [N m/s], > 0
  int action_delay = 0;                // whole control steps, >= 0
  long max_episode_steps = 300;        // truncation
  std::vector<int> obs_columns;        // columns of the stepper's output row
  Eigen::VectorXd noise;               // (len(obs_columns)) standard deviations, >= 0
  EnvReward reward;
  bool moving_target = false;          // TipReach: goal = (centre x, y, radius, rate, phase)
};

class EnvBatch {
 public:
  EnvBatch(const Arm& shape, int copies, VectorStepperOptions options, EnvSpec spec);

  int copies() const { return stepper_.copies(); }
  int n_links() const { return stepper_.n_links(); }
  int goal_size() const { return spec_.task == EnvTask::rest_to_rest ? n_links() : 5; }
  int obs_size() const;
  const VectorStepper& stepper() const { return stepper_; }
  const EnvSpec& spec() const { return spec_; }

  // New episode of copy k: arm, start state, goal (goal_size()), noise seed.
  void reset(int k, std::shared_ptr<const Arm> arm, const VectorRef& q, const VectorRef& qd, const VectorRef& goal,
             std::uint64_t noise_seed, int substeps = 0);

  // One step of every copy with active[k] (all when empty). actions: copies × n.
  // Throws std::invalid_argument for a wrong shape or a non-finite action
  // before anything moves.
  void step(const Eigen::Ref<const RowMatrix>& actions, const std::vector<char>& active = {});

  using FloatRows = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const FloatRows& observations() const { return obs_; }  // copies × obs_size()
  const Eigen::VectorXd& rewards() const { return reward_; }
  const std::vector<char>& terminated() const { return terminated_; }
  const std::vector<char>& truncated() const { return truncated_; }
  const std::vector<char>& diverged() const { return diverged_; }
  long steps(int k) const { return steps_.at(static_cast<std::size_t>(k)); }
  Eigen::VectorXd command(int k) const { return command_.row(k).transpose(); }
  Eigen::VectorXd goal(int k) const { return goal_.row(k).transpose(); }

 private:
  void observe(int k, bool noisy);
  void score(int k);

  VectorStepper stepper_;
  EnvSpec spec_;
  int sensor_size_ = 0;
  RowMatrix goal_, command_, applied_;
  std::vector<RowMatrix> delay_;          // per copy: delay × n, oldest first (a ring)
  std::vector<int> delay_head_;
  std::vector<std::mt19937_64> noise_rng_;
  std::vector<long> steps_;
  FloatRows obs_;
  Eigen::VectorXd reward_;
  std::vector<char> terminated_, truncated_, diverged_;
};

}  // namespace flexarm
