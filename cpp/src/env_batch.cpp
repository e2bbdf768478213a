#include "flexarm/env_batch.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

#include "flexarm/validation.hpp"

namespace flexarm {

namespace {

void require_limits(const std::string& name, const Eigen::VectorXd& v, int n) {
  if (v.size() != n) invalid(name, std::to_string(v.size()) + " values", "one per joint (" + std::to_string(n) + ")");
  for (Eigen::Index i = 0; i < v.size(); ++i)
    if (!(std::isfinite(v[i]) && v[i] > 0.0))
      invalid(name + "[" + std::to_string(i) + "]", detail::format_value(v[i]), "a positive finite limit");
}

}  // namespace

EnvBatch::EnvBatch(const Arm& shape, int copies, VectorStepperOptions options, EnvSpec spec)
    : stepper_(shape, copies, std::move(options)), spec_(std::move(spec)) {
  const int n = shape.n_links();
  require_limits("torque_limit", spec_.torque_limits, n);
  if (spec_.rate_action) require_limits("torque_rate_limit", spec_.torque_rate_limits, n);
  if (spec_.action_delay < 0)
    invalid("action_delay", std::to_string(spec_.action_delay), "a whole number of control steps >= 0");
  if (spec_.max_episode_steps < 1)
    invalid("max_episode_steps", std::to_string(spec_.max_episode_steps), "a whole number >= 1");
  for (int c : spec_.obs_columns)
    if (c < 0 || c >= stepper_.width())
      invalid("obs_columns", std::to_string(c), "columns of the output row (0 to " + std::to_string(stepper_.width() - 1) + ")");
  sensor_size_ = static_cast<int>(spec_.obs_columns.size());
  if (spec_.noise.size() == 0) spec_.noise = Eigen::VectorXd::Zero(sensor_size_);
  if (spec_.noise.size() != sensor_size_)
    invalid("observation_noise", std::to_string(spec_.noise.size()) + " values",
            "one standard deviation per sensor entry (" + std::to_string(sensor_size_) + ")");
  for (Eigen::Index i = 0; i < spec_.noise.size(); ++i)
    if (!(std::isfinite(spec_.noise[i]) && spec_.noise[i] >= 0.0))
      invalid("observation_noise", detail::format_value(spec_.noise[i]), "a standard deviation >= 0");
  const auto C = static_cast<std::size_t>(copies);
  goal_ = RowMatrix::Zero(copies, goal_size());
  command_ = RowMatrix::Zero(copies, n);
  applied_ = RowMatrix::Zero(copies, n);
  delay_.assign(C, RowMatrix::Zero(spec_.action_delay, n));
  delay_head_.assign(C, 0);
  noise_rng_.resize(C);
  steps_.assign(C, 0);
  obs_ = FloatRows::Zero(copies, obs_size());
  reward_ = Eigen::VectorXd::Zero(copies);
  terminated_.assign(C, 0);
  truncated_.assign(C, 0);
  diverged_.assign(C, 0);
}

int EnvBatch::obs_size() const { return sensor_size_ + (spec_.task == EnvTask::rest_to_rest ? n_links() : 6); }

void EnvBatch::reset(int k, std::shared_ptr<const Arm> arm, const VectorRef& q, const VectorRef& qd,
                     const VectorRef& goal, std::uint64_t noise_seed, int substeps) {
  require_vector("goal", goal, goal_size());
  stepper_.reset(k, std::move(arm), q, qd, substeps);  // checks k, the arm, q and qd
  const auto i = static_cast<std::size_t>(k);
  goal_.row(k) = goal.transpose();
  command_.row(k).setZero();
  applied_.row(k).setZero();
  delay_[i].setZero();
  delay_head_[i] = 0;
  noise_rng_[i].seed(noise_seed);
  steps_[i] = 0;
  reward_[k] = 0.0;
  terminated_[i] = truncated_[i] = diverged_[i] = 0;
  observe(k, true);
}

void EnvBatch::observe(int k, bool noisy) {
  const auto row = stepper_.outputs().row(k);
  const int n = n_links(), N = stepper_.dof();
  auto o = obs_.row(k);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int i = 0; i < sensor_size_; ++i) {
    double v = row[spec_.obs_columns[static_cast<std::size_t>(i)]];
    if (noisy && spec_.noise[i] > 0.0) v += spec_.noise[i] * normal(noise_rng_[static_cast<std::size_t>(k)]);
    o[i] = static_cast<float>(v);
  }
  const auto g = goal_.row(k);
  if (spec_.task == EnvTask::rest_to_rest) {
    for (int j = 0; j < n; ++j) o[sensor_size_ + j] = static_cast<float>(g[j] - row[j]);
    return;
  }
  // TipReach: target p* = c + r (cos φ, sin φ), φ = ω t + φ0; velocity r ω (−sin φ, cos φ).
  const double t = static_cast<double>(steps_[static_cast<std::size_t>(k)]) * stepper_.options().control_dt;
  const double phase = g[3] * t + g[4], c = std::cos(phase), s = std::sin(phase);
  const double px = g[0] + g[2] * c, py = g[1] + g[2] * s;
  const Eigen::Index ee = 2 * N + n;
  o[sensor_size_ + 0] = static_cast<float>(px - row[ee]);
  o[sensor_size_ + 1] = static_cast<float>(py - row[ee + 1]);
  o[sensor_size_ + 2] = static_cast<float>(px);
  o[sensor_size_ + 3] = static_cast<float>(py);
  o[sensor_size_ + 4] = static_cast<float>(-g[2] * g[3] * s);
  o[sensor_size_ + 5] = static_cast<float>(g[2] * g[3] * c);
}

void EnvBatch::score(int k) {
  const auto row = stepper_.outputs().row(k);
  const int n = n_links(), N = stepper_.dof();
  const EnvReward& w = spec_.reward;
  const Eigen::Index tau0 = 2 * N, ee = 2 * N + n, w0 = ee + 2, wd0 = w0 + n;
  double rate2 = 0, defl2 = 0, defl_rate2 = 0, torque2 = 0;
  bool slow = true, still = true, straight = true;
  for (int j = 0; j < n; ++j) {
    const double v = row[N + j], d = row[w0 + j], dd = row[wd0 + j], f = row[tau0 + j] / spec_.torque_limits[j];
    rate2 += v * v;
    defl2 += d * d;
    defl_rate2 += dd * dd;
    torque2 += f * f;
    slow = slow && std::abs(v) <= w.tol_joint_rate;
    still = still && std::abs(dd) <= w.tol_deflection_rate;
    straight = straight && std::abs(d) <= w.tol_deflection;
  }
  const double h = stepper_.options().control_dt;
  const auto g = goal_.row(k);
  double cost = w.joint_rate * rate2 + w.deflection_rate * defl_rate2 + w.torque * torque2;
  bool success;
  if (spec_.task == EnvTask::rest_to_rest) {
    double err2 = 0;
    bool there = true;
    for (int j = 0; j < n; ++j) {
      const double e = row[j] - g[j];
      err2 += e * e;
      there = there && std::abs(e) <= w.tol_angle;
    }
    cost += w.angle_error * err2 + w.deflection * defl2;
    success = there && slow && straight && still;
  } else {
    const double t = static_cast<double>(steps_[static_cast<std::size_t>(k)]) * h;
    const double phase = g[3] * t + g[4];
    const double ex = row[ee] - (g[0] + g[2] * std::cos(phase)), ey = row[ee + 1] - (g[1] + g[2] * std::sin(phase));
    const double err2 = ex * ex + ey * ey;
    cost += w.position_error * err2;
    success = !spec_.moving_target && std::sqrt(err2) <= w.tol_position && slow && still;
  }
  reward_[k] = -h * cost + (success ? w.success : 0.0);
  terminated_[static_cast<std::size_t>(k)] = success && w.terminate_on_success;
}

void EnvBatch::step(const Eigen::Ref<const RowMatrix>& actions, const std::vector<char>& active) {
  const int C = copies(), n = n_links();
  if (actions.rows() != C || actions.cols() != n)
    invalid("action", "an array of shape (" + std::to_string(actions.rows()) + ", " + std::to_string(actions.cols()) + ")",
            C == 1 ? "shape (" + std::to_string(n) + ",): one value per joint"
                   : "shape (" + std::to_string(C) + ", " + std::to_string(n) + "): one value per joint and copy");
  if (!actions.allFinite())
    invalid("action", "NaN or inf", spec_.rate_action ? "finite torque rates [N m/s]" : "finite torques [N m]");
  if (!active.empty() && static_cast<int>(active.size()) != C)
    invalid("active", std::to_string(active.size()) + " flags", "one per copy (" + std::to_string(C) + ")");
  const double h = stepper_.options().control_dt;
  std::vector<char> moving(static_cast<std::size_t>(C), 0);
  for (int k = 0; k < C; ++k) {
    const auto i = static_cast<std::size_t>(k);
    terminated_[i] = truncated_[i] = 0;
    if ((!active.empty() && !active[i]) || stepper_.status(k) != VectorStepper::ok) continue;
    moving[i] = 1;
    for (int j = 0; j < n; ++j) {
      const double lim = spec_.torque_limits[j];
      double cmd;
      if (spec_.rate_action) {
        const double r = std::clamp(actions(k, j), -spec_.torque_rate_limits[j], spec_.torque_rate_limits[j]);
        cmd = std::clamp(command_(k, j) + r * h, -lim, lim);
      } else {
        cmd = std::clamp(actions(k, j), -lim, lim);
      }
      command_(k, j) = cmd;
    }
    if (spec_.action_delay > 0) {  // apply the oldest command, store the new one in its place
      RowMatrix& buf = delay_[i];
      int& head = delay_head_[i];
      applied_.row(k) = buf.row(head);
      buf.row(head) = command_.row(k);
      head = (head + 1) % spec_.action_delay;
    } else {
      applied_.row(k) = command_.row(k);
    }
  }
  // The observation and reward of each copy on the thread that advanced it,
  // while its output row is in that core's cache; each touches copy k's own
  // entries only.
  const std::function<void(int)> finish = [this](int k) {
    const auto i = static_cast<std::size_t>(k);
    ++steps_[i];
    diverged_[i] = stepper_.status(k) == VectorStepper::diverged;
    if (diverged_[i]) {  // keep the last (finite) observation; no reward for the failed step
      reward_[k] = 0.0;
      truncated_[i] = 1;
      return;
    }
    observe(k, true);
    score(k);
    truncated_[i] = !terminated_[i] && steps_[i] >= spec_.max_episode_steps;
  };
  stepper_.step(applied_, moving, finish);
}

}  // namespace flexarm
