// Joint torque inputs τ(t, q, q̇) for simulation (docs/theory.md §4: the motor
// torques of B τ). One source per joint: a time profile (Constant, Step,
// BangBang, Sine, Table, or Shaped: a profile convolved with an input
// shaper, docs/theory.md §9) or a joint PD controller tracking a constant,
// a profile or a joint trajectory, with an optional feed-forward profile.
// Or one whole-arm source: a state feedback (state_feedback.hpp). Profiles are right-continuous: at a switching time the
// new value applies. Each source lists its breakpoints (times where its value
// or its slope jumps) so that the integrators can stop exactly on them.
//
// Evaluation never allocates; sources are plain values (std::variant), so a
// list of them is cheap to copy and safe to share between threads.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

namespace flexarm {

class Arm;

using VectorRef = Eigen::Ref<const Eigen::VectorXd>;

// τ = value for all t.
struct Constant {
  double value = 0.0;  // [N m]
};

// τ = 0 for t < time, amplitude for t >= time.
struct Step {
  double amplitude = 0.0;  // [N m]
  double time = 0.0;       // [s]
};

// τ = +amplitude on [start_time, switch_time), −amplitude on
// [switch_time, end_time), 0 elsewhere. Requires start <= switch <= end.
struct BangBang {
  double amplitude = 0.0;    // [N m]
  double switch_time = 0.0;  // [s]
  double end_time = 0.0;     // [s]
  double start_time = 0.0;   // [s]
};

// τ = offset + amplitude sin(2π frequency_hz t + phase).
struct Sine {
  double amplitude = 0.0;     // [N m]
  double frequency_hz = 0.0;  // [Hz], >= 0
  double phase = 0.0;         // [rad]
  double offset = 0.0;        // [N m]
};

// Piecewise linear through (times[k], values[k]); held at the first value
// before times[0] and at the last after times.back(). Times strictly
// increasing, at least one point.
// hold = true: a zero-order hold instead (piecewise constant, for sampled
// controllers and optimiser grids): values[k] on [times[k], times[k+1]),
// values[0] before times[0], the last value from times.back() on; right-
// continuous like the other profiles, with a breakpoint at every time.
struct Table {
  std::vector<double> times;   // [s]
  std::vector<double> values;  // [N m]
  bool hold = false;           // zero-order hold instead of linear interpolation
};

struct ShapedBase;
class InputShaper;
class JointTrajectory;
class StateFeedback;

// A profile convolved with an impulse sequence (an input shaper, docs/theory.md
// §9): value(t) = Σ_i amplitudes[i] base(t − times[i]). The base is shared
// (immutable), so copies are cheap and safe across threads. Build it with
// shape() (input_shaper.hpp).
struct Shaped {
  std::shared_ptr<const ShapedBase> base;
  std::vector<double> times;       // [s], the shaper's impulse times
  std::vector<double> amplitudes;  // summing to 1
};

using TorqueProfile = std::variant<Constant, Step, BangBang, Sine, Table, Shaped>;

struct ShapedBase {
  TorqueProfile profile;
};

// τ = kp (θ_ref(t) − θ_joint) + kd (θ̇_ref(t) − θ̇_joint) + feedforward(t).
// The reference is, by priority: `trajectory` (θ and θ̇ of column `joint`,
// held at rest before its start and after its end), `reference` (a profile
// θ_ref(t) with rate profile_rate()), else the constant `target` (θ̇_ref = 0:
// τ = kp (target − θ) − kd θ̇). joint = -1 means "the joint this source
// drives" (its position in the list of sources).
struct JointPD {
  double kp = 0.0;      // [N m/rad], >= 0
  double kd = 0.0;      // [N m s/rad], >= 0
  double target = 0.0;  // [rad]
  std::optional<TorqueProfile> feedforward;
  int joint = -1;
  std::optional<TorqueProfile> reference;             // θ_ref(t) [rad]
  std::shared_ptr<const JointTrajectory> trajectory;  // θ_ref(t), θ̇_ref(t) of all joints
  // Index in q of the angle it measures: −1 reads θ_joint; JointTorques::bind
  // sets the motor coordinate of an elastic joint (docs/theory.md §21).
  int coordinate = -1;
  int measured() const { return coordinate >= 0 ? coordinate : joint; }
};

using TorqueInput = std::variant<Constant, Step, BangBang, Sine, Table, Shaped, JointPD>;

// Value of a profile at time t.
double profile_value(const TorqueProfile& profile, double t);
// Time derivative of a profile at t (right derivative at a breakpoint):
// 0 for Constant, Step and BangBang (the jumps are not differentiated), the
// segment slope for Table (0 outside its times; 0 for a hold table), exact
// for Sine and Shaped.
double profile_rate(const TorqueProfile& profile, double t);
// Breakpoints of a profile (see breakpoints() below).
std::vector<double> profile_breakpoints(const TorqueProfile& profile);
// Checks a profile's parameters (std::invalid_argument naming `name`.field).
void validate_profile(const TorqueProfile& profile, const std::string& name);
std::string describe_profile(const TorqueProfile& profile);
// Value of a source at (t, q, q̇); q and q̇ are only read by JointPD, whose
// joint must have been resolved (>= 0) and be < q.size().
double torque_value(const TorqueInput& input, double t, const VectorRef& q, const VectorRef& qd);
// Derivatives of the source driving joint `row` with respect to the state,
// for the iteration matrix of the implicit integrator: sets row `row` of
// dtau_dq and dtau_dqd (n × N each) to ∂τ_row/∂q and ∂τ_row/∂q̇ at (t, q, q̇)
// (JointPD: −kp and −kd at its joint; time profiles: 0). Every kind of
// source reports its own derivatives here (a new kind must add its case).
void torque_gradient(const TorqueInput& input, int row, double t, const VectorRef& q, const VectorRef& qd,
                     Eigen::Ref<Eigen::MatrixXd> dtau_dq, Eigen::Ref<Eigen::MatrixXd> dtau_dqd);
// Times at which the value or the slope of the source jumps (sorted, may
// repeat across sources; Sine and Constant have none).
std::vector<double> breakpoints(const TorqueInput& input);
// Throws std::invalid_argument naming `name` and the field (e.g.
// "torques[1].times") when a parameter is out of range. n_joints >= 0 checks
// a JointPD's joint index; pass -1 to skip that check.
void validate(const TorqueInput& input, const std::string& name, int n_joints = -1);
// A short description, e.g. "BangBang(amplitude=1, switch_time=0.5, ...)".
std::string describe(const TorqueInput& input);

// The torques of all n joints of an arm: one TorqueInput per joint
// (evaluated in C++), a StateFeedback acting on the whole state (C++), or a
// function f(t, q, q̇, τ) that fills τ (used for a Python callable; it may
// throw, and the exception propagates out of the simulation).
class JointTorques {
 public:
  using Function = std::function<void(double t, const VectorRef& q, const VectorRef& qd,
                                      Eigen::Ref<Eigen::VectorXd> tau)>;

  // One source per joint; a JointPD with joint = -1 is bound to its position.
  explicit JointTorques(std::vector<TorqueInput> inputs);
  // breakpoints: the times where the function jumps (or its derivative does), which
  // no integrator can see; steps end on them as on a profile's (finite, any order).
  JointTorques(int n_joints, Function function, std::vector<double> breakpoints = {});
  // A whole-arm state feedback (state_feedback.hpp); shared, immutable.
  explicit JointTorques(std::shared_ptr<const StateFeedback> feedback);
  // Torques sampled at `times` (strictly increasing, K entries): values is
  // K × n, linear in between (hold: piecewise constant, values row k on
  // [times[k], times[k+1])), held outside (one Table per joint).
  static JointTorques sampled(const std::vector<double>& times, const Eigen::Ref<const Eigen::MatrixXd>& values,
                              bool hold = false);

  int size() const { return n_joints_; }
  bool is_function() const { return static_cast<bool>(function_); }
  bool is_state_feedback() const { return static_cast<bool>(feedback_); }
  const std::vector<TorqueInput>& inputs() const { return inputs_; }
  const StateFeedback* state_feedback() const { return feedback_.get(); }

  // Points every JointPD at the angle it measures on `arm`: the motor angle
  // q_m of an elastic joint, the joint angle of a rigid one (docs/theory.md
  // §21). Needed before a JointPD runs on an arm with elastic joints
  // (validate(arm, ...) of simulate.hpp refuses an unbound one); returns *this.
  JointTorques& bind(const Arm& arm);
  // Whether every JointPD on an elastic joint of `arm` measures its motor.
  bool bound_to(const Arm& arm) const;
  // Checks the parameters of every source for an arm with n_joints joints
  // and dof coordinates (-1: not checked; a StateFeedback needs it);
  // `name` prefixes messages ("torques" gives "torques[1].switch_time ...").
  void validate(int n_joints, const std::string& name = "torques", int dof = -1) const;
  // One line per source (per joint, or one for a state feedback).
  std::vector<std::string> describe() const;
  // τ at (t, q, q̇): n entries. No allocation for the C++ sources.
  void evaluate(double t, const VectorRef& q, const VectorRef& qd, Eigen::Ref<Eigen::VectorXd> tau) const;
  // ∂τ/∂q and ∂τ/∂q̇ (n × N each) at (t, q, q̇), no allocation. Returns false
  // for a function (a Python callable), whose derivatives are unknown: both
  // are then set to zero.
  bool gradient(double t, const VectorRef& q, const VectorRef& qd, Eigen::Ref<Eigen::MatrixXd> dtau_dq,
                Eigen::Ref<Eigen::MatrixXd> dtau_dqd) const;
  // Sorted, unique breakpoints of all sources strictly inside (t_begin, t_end).
  std::vector<double> breakpoints(double t_begin, double t_end) const;

  // The same sources with every τ_i clipped to [−limits[i], limits[i]]
  // (n entries, > 0, +inf: no limit): evaluate() clips, gradient() gives
  // zero rows where a torque is saturated (|τ_i| > limits[i]). Throws
  // std::invalid_argument naming `name` for a bad limit.
  JointTorques clipped(const Eigen::VectorXd& limits, const std::string& name = "torque_limits") const;
  bool is_clipped() const { return limits_.size() != 0; }
  const Eigen::VectorXd& clip_limits() const { return limits_; }

 private:
  void clip(Eigen::Ref<Eigen::VectorXd> tau) const;
  int n_joints_ = 0;
  Eigen::VectorXd limits_;  // empty: no clipping
  std::vector<TorqueInput> inputs_;
  Function function_;
  std::vector<double> function_breakpoints_;
  std::shared_ptr<const StateFeedback> feedback_;
};

}  // namespace flexarm
