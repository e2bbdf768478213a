#include "flexarm/torque_inputs.hpp"

#include "flexarm/arm.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <type_traits>

#include "flexarm/joint_trajectory.hpp"
#include "flexarm/state_feedback.hpp"
#include "flexarm/validation.hpp"

namespace flexarm {

namespace {

template <class... Ts>
struct overloaded : Ts... {
  using Ts::operator()...;
};
template <class... Ts>
overloaded(Ts...) -> overloaded<Ts...>;

double table_value(const Table& table, double t) {
  const auto& ts = table.times;
  const auto& vs = table.values;
  if (t < ts.front()) return vs.front();
  if (t >= ts.back()) return vs.back();
  // First time > t; 1 <= k <= size − 1 here.
  const auto k = static_cast<std::size_t>(std::upper_bound(ts.begin(), ts.end(), t) - ts.begin());
  if (table.hold) return vs[k - 1];  // zero-order hold: the value of the segment's start
  const double s = (t - ts[k - 1]) / (ts[k] - ts[k - 1]);
  return vs[k - 1] + s * (vs[k] - vs[k - 1]);
}

struct ProfileValue {
  double t;
  double operator()(const Constant& c) const { return c.value; }
  double operator()(const Step& s) const { return t >= s.time ? s.amplitude : 0.0; }
  double operator()(const BangBang& b) const {
    if (t < b.start_time || t >= b.end_time) return 0.0;
    return t < b.switch_time ? b.amplitude : -b.amplitude;
  }
  double operator()(const Sine& s) const {
    return s.offset + s.amplitude * std::sin(2.0 * M_PI * s.frequency_hz * t + s.phase);
  }
  double operator()(const Table& table) const { return table_value(table, t); }
  double operator()(const Shaped& sh) const {
    // One dispatch on the base's type, then the impulses.
    return std::visit(
        [&](const auto& base) {
          double v = 0.0;
          for (std::size_t i = 0; i < sh.times.size(); ++i) v += sh.amplitudes[i] * ProfileValue{t - sh.times[i]}(base);
          return v;
        },
        sh.base->profile);
  }
};

// Slope of a table at t: the segment [times[k], times[k+1]) holding t.
double table_rate(const Table& table, double t) {
  const auto& ts = table.times;
  const auto& vs = table.values;
  if (table.hold || ts.size() < 2 || t < ts.front() || t >= ts.back()) return 0.0;
  const auto k = static_cast<std::size_t>(std::upper_bound(ts.begin(), ts.end(), t) - ts.begin());
  return (vs[k] - vs[k - 1]) / (ts[k] - ts[k - 1]);
}

struct ProfileRate {
  double t;
  double operator()(const Constant&) const { return 0.0; }
  double operator()(const Step&) const { return 0.0; }
  double operator()(const BangBang&) const { return 0.0; }
  double operator()(const Sine& s) const {
    const double w = 2.0 * M_PI * s.frequency_hz;
    return s.amplitude * w * std::cos(w * t + s.phase);
  }
  double operator()(const Table& table) const { return table_rate(table, t); }
  double operator()(const Shaped& sh) const {
    return std::visit(
        [&](const auto& base) {
          using B = std::decay_t<decltype(base)>;
          if constexpr (std::is_same_v<B, Constant> || std::is_same_v<B, Step> || std::is_same_v<B, BangBang>) {
            return 0.0;  // piecewise constant: so is every shifted copy
          } else {
            double v = 0.0;
            for (std::size_t i = 0; i < sh.times.size(); ++i) v += sh.amplitudes[i] * ProfileRate{t - sh.times[i]}(base);
            return v;
          }
        },
        sh.base->profile);
  }
};

}  // namespace

std::vector<double> profile_breakpoints(const TorqueProfile& p) {
  return std::visit(overloaded{[](const Constant&) { return std::vector<double>{}; },
                               [](const Step& s) { return std::vector<double>{s.time}; },
                               [](const BangBang& b) {
                                 return std::vector<double>{b.start_time, b.switch_time, b.end_time};
                               },
                               [](const Sine&) { return std::vector<double>{}; },
                               [](const Table& t) { return t.times; },
                               [](const Shaped& sh) {
                                 const std::vector<double> base = profile_breakpoints(sh.base->profile);
                                 std::vector<double> out;
                                 out.reserve(base.size() * sh.times.size());
                                 // The smallest time x with fl(x − t_i) >= b: the base
                                 // has switched at x and not one ulp before (what the
                                 // integrators take as the left limit).
                                 for (double ti : sh.times)
                                   for (double b : base) {
                                     double x = b + ti;
                                     while (x - ti < b) x = std::nextafter(x, HUGE_VAL);
                                     while (std::nextafter(x, -HUGE_VAL) - ti >= b) x = std::nextafter(x, -HUGE_VAL);
                                     out.push_back(x);
                                   }
                                 std::sort(out.begin(), out.end());
                                 return out;
                               }},
                    p);
}

void validate_profile(const TorqueProfile& p, const std::string& name) {
  std::visit(overloaded{[&](const Constant& c) { require_finite(name + ".value", c.value); },
                        [&](const Step& s) {
                          require_finite(name + ".amplitude", s.amplitude);
                          require_finite(name + ".time", s.time);
                        },
                        [&](const BangBang& b) {
                          require_finite(name + ".amplitude", b.amplitude);
                          require_finite(name + ".start_time", b.start_time);
                          require_finite(name + ".switch_time", b.switch_time);
                          require_finite(name + ".end_time", b.end_time);
                          if (b.switch_time < b.start_time)
                            invalid(name + ".switch_time", detail::format_value(b.switch_time),
                                    "a time >= start_time = " + detail::format_value(b.start_time));
                          if (b.end_time < b.switch_time)
                            invalid(name + ".end_time", detail::format_value(b.end_time),
                                    "a time >= switch_time = " + detail::format_value(b.switch_time));
                        },
                        [&](const Sine& s) {
                          require_finite(name + ".amplitude", s.amplitude);
                          require_non_negative(name + ".frequency_hz", s.frequency_hz);
                          require_finite(name + ".phase", s.phase);
                          require_finite(name + ".offset", s.offset);
                        },
                        [&](const Table& t) {
                          if (t.times.empty())
                            invalid(name + ".times", "an empty list", "at least one time");
                          if (t.values.size() != t.times.size())
                            invalid(name + ".values", std::to_string(t.values.size()) + " values",
                                    "one value per time (" + std::to_string(t.times.size()) + ")");
                          for (std::size_t k = 0; k < t.times.size(); ++k) {
                            require_finite(name + ".times[" + std::to_string(k) + "]", t.times[k]);
                            require_finite(name + ".values[" + std::to_string(k) + "]", t.values[k]);
                            if (k > 0 && !(t.times[k] > t.times[k - 1]))
                              invalid(name + ".times[" + std::to_string(k) + "]",
                                      detail::format_value(t.times[k]),
                                      "strictly increasing times (times[" + std::to_string(k - 1) +
                                          "] = " + detail::format_value(t.times[k - 1]) +
                                          "); sort the table and remove repeated times");
                          }
                        },
                        [&](const Shaped& sh) {
                          if (!sh.base) invalid(name + ".base", "nothing", "a profile to shape");
                          if (sh.times.empty()) invalid(name + ".times", "an empty list", "at least one impulse");
                          if (sh.amplitudes.size() != sh.times.size())
                            invalid(name + ".amplitudes", std::to_string(sh.amplitudes.size()) + " values",
                                    "one amplitude per impulse time (" + std::to_string(sh.times.size()) + ")");
                          for (std::size_t k = 0; k < sh.times.size(); ++k) {
                            require_finite(name + ".times[" + std::to_string(k) + "]", sh.times[k]);
                            require_finite(name + ".amplitudes[" + std::to_string(k) + "]", sh.amplitudes[k]);
                          }
                          validate_profile(sh.base->profile, name + ".base");
                        }},
             p);
}

namespace {

std::string g(double v) {
  std::ostringstream s;
  s.precision(12);
  s << v;
  return s.str();
}

}  // namespace

std::string describe_profile(const TorqueProfile& p) {
  return std::visit(
      overloaded{[](const Constant& c) { return "Constant(" + g(c.value) + ")"; },
                 [](const Step& s) { return "Step(amplitude=" + g(s.amplitude) + ", time=" + g(s.time) + ")"; },
                 [](const BangBang& b) {
                   return "BangBang(amplitude=" + g(b.amplitude) + ", switch_time=" + g(b.switch_time) +
                          ", end_time=" + g(b.end_time) + ", start_time=" + g(b.start_time) + ")";
                 },
                 [](const Sine& s) {
                   return "Sine(amplitude=" + g(s.amplitude) + ", frequency_hz=" + g(s.frequency_hz) +
                          ", phase=" + g(s.phase) + ", offset=" + g(s.offset) + ")";
                 },
                 [](const Table& t) {
                   return "Table(" + std::to_string(t.times.size()) + " points" + (t.hold ? ", hold" : "") + ")";
                 },
                 [](const Shaped& sh) {
                   const double span = sh.times.empty() ? 0.0 : sh.times.back() - sh.times.front();
                   return "Shaped(" + (sh.base ? describe_profile(sh.base->profile) : std::string("?")) + ", " +
                          std::to_string(sh.times.size()) + " impulses over " + g(span) + " s)";
                 }},
      p);
}

namespace {

// A TorqueInput that is not a JointPD, as a TorqueProfile.
TorqueProfile as_profile(const TorqueInput& input) {
  return std::visit(overloaded{[](const JointPD&) -> TorqueProfile { return Constant{}; },
                               [](const auto& p) -> TorqueProfile { return p; }},
                    input);
}

}  // namespace

double profile_value(const TorqueProfile& profile, double t) { return std::visit(ProfileValue{t}, profile); }
double profile_rate(const TorqueProfile& profile, double t) { return std::visit(ProfileRate{t}, profile); }

double torque_value(const TorqueInput& input, double t, const VectorRef& q, const VectorRef& qd) {
  return std::visit(overloaded{[&](const JointPD& pd) {
                                 const int j = pd.joint, c = pd.measured();
                                 double tau;
                                 if (pd.trajectory) {
                                   double th, thd, thdd;
                                   pd.trajectory->evaluate_joint(t, j, th, thd, thdd);
                                   tau = pd.kp * (th - q[c]) + pd.kd * (thd - qd[c]);
                                 } else if (pd.reference) {
                                   tau = pd.kp * (profile_value(*pd.reference, t) - q[c]) +
                                         pd.kd * (profile_rate(*pd.reference, t) - qd[c]);
                                 } else {
                                   tau = pd.kp * (pd.target - q[c]) - pd.kd * qd[c];
                                 }
                                 if (pd.feedforward) tau += profile_value(*pd.feedforward, t);
                                 return tau;
                               },
                               [&](const auto& p) { return ProfileValue{t}(p); }},
                    input);
}

void torque_gradient(const TorqueInput& input, int row, double /*t*/, const VectorRef& /*q*/,
                     const VectorRef& /*qd*/, Eigen::Ref<Eigen::MatrixXd> dtau_dq,
                     Eigen::Ref<Eigen::MatrixXd> dtau_dqd) {
  dtau_dq.row(row).setZero();
  dtau_dqd.row(row).setZero();
  // One case per kind of source, no generic fallback: a new kind of source
  // does not compile until it states its derivatives.
  std::visit(overloaded{[&](const JointPD& pd) {
                          dtau_dq(row, pd.measured()) = -pd.kp;
                          dtau_dqd(row, pd.measured()) = -pd.kd;
                        },
                        [](const Constant&) {}, [](const Step&) {}, [](const BangBang&) {}, [](const Sine&) {},
                        [](const Table&) {}, [](const Shaped&) {}},
             input);
}

std::vector<double> breakpoints(const TorqueInput& input) {
  if (const auto* pd = std::get_if<JointPD>(&input)) {
    std::vector<double> b = pd->feedforward ? profile_breakpoints(*pd->feedforward) : std::vector<double>{};
    if (pd->trajectory) {
      b.push_back(pd->trajectory->start_time());
      for (double k : pd->trajectory->breakpoints()) b.push_back(k);
      b.push_back(pd->trajectory->end_time());
    } else if (pd->reference) {
      for (double k : profile_breakpoints(*pd->reference)) b.push_back(k);
    }
    std::sort(b.begin(), b.end());
    return b;
  }
  return profile_breakpoints(as_profile(input));
}

void validate(const TorqueInput& input, const std::string& name, int n_joints) {
  if (const auto* pd = std::get_if<JointPD>(&input)) {
    require_non_negative(name + ".kp", pd->kp);
    require_non_negative(name + ".kd", pd->kd);
    require_finite(name + ".target", pd->target);
    if (pd->joint < -1 || (n_joints >= 0 && pd->joint >= n_joints))
      invalid(name + ".joint", std::to_string(pd->joint),
              n_joints >= 0 ? "a joint index from 0 to " + std::to_string(n_joints - 1) + " (or None)"
                            : std::string("a joint index >= 0 (or None)"));
    if (pd->feedforward) validate_profile(*pd->feedforward, name + ".feedforward");
    if (pd->reference) validate_profile(*pd->reference, name + ".target");
    if (pd->trajectory) {
      const int m = pd->trajectory->joints();
      if (n_joints >= 0 && m != n_joints)
        invalid(name + ".target", "a JointTrajectory of " + std::to_string(m) + " joints",
                "a trajectory of all the arm's joints (" + std::to_string(n_joints) + "); the controller follows "
                "column `joint` of it");
      if (pd->joint >= m)
        invalid(name + ".target", "a JointTrajectory of " + std::to_string(m) + " joints",
                "a trajectory with a column for joint " + std::to_string(pd->joint));
    }
    return;
  }
  validate_profile(as_profile(input), name);
}

std::string describe(const TorqueInput& input) {
  if (const auto* pd = std::get_if<JointPD>(&input)) {
    std::string s = "JointPD(kp=" + g(pd->kp) + ", kd=" + g(pd->kd) + ", target=";
    if (pd->trajectory)
      s += "JointTrajectory(joints=" + std::to_string(pd->trajectory->joints()) + ", " +
           g(pd->trajectory->start_time()) + ".." + g(pd->trajectory->end_time()) + " s)";
    else if (pd->reference)
      s += describe_profile(*pd->reference);
    else
      s += g(pd->target);
    if (pd->feedforward) s += ", feedforward=" + describe_profile(*pd->feedforward);
    if (pd->joint >= 0) s += ", joint=" + std::to_string(pd->joint);
    return s + ")";
  }
  return describe_profile(as_profile(input));
}

JointTorques::JointTorques(std::vector<TorqueInput> inputs)
    : n_joints_(static_cast<int>(inputs.size())), inputs_(std::move(inputs)) {
  for (std::size_t i = 0; i < inputs_.size(); ++i)
    if (auto* pd = std::get_if<JointPD>(&inputs_[i]); pd && pd->joint == -1) pd->joint = static_cast<int>(i);
}

JointTorques& JointTorques::bind(const Arm& arm) {
  for (auto& in : inputs_)
    if (auto* pd = std::get_if<JointPD>(&in); pd && pd->joint >= 0 && pd->joint < arm.n_links())
      pd->coordinate = arm.is_elastic(pd->joint) ? arm.motor_index(pd->joint) : -1;
  return *this;
}

bool JointTorques::bound_to(const Arm& arm) const {
  for (const auto& in : inputs_)
    if (const auto* pd = std::get_if<JointPD>(&in); pd && pd->joint >= 0 && pd->joint < arm.n_links() &&
                                                    arm.is_elastic(pd->joint) &&
                                                    pd->coordinate != arm.motor_index(pd->joint))
      return false;
  return true;
}

JointTorques::JointTorques(int n_joints, Function function, std::vector<double> breakpoints)
    : n_joints_(n_joints), function_(std::move(function)), function_breakpoints_(std::move(breakpoints)) {
  if (!function_) invalid("torques", "an empty function", "a callable f(t, q, qd) -> tau");
  for (std::size_t k = 0; k < function_breakpoints_.size(); ++k)
    if (!std::isfinite(function_breakpoints_[k]))
      invalid("torques.breakpoints[" + std::to_string(k) + "]", detail::format_value(function_breakpoints_[k]),
              "a finite time [s] where the function jumps");
}

JointTorques::JointTorques(std::shared_ptr<const StateFeedback> feedback) : feedback_(std::move(feedback)) {
  if (!feedback_) invalid("torques", "an empty state feedback", "a StateFeedback");
  n_joints_ = feedback_->joints();
}

JointTorques JointTorques::sampled(const std::vector<double>& times,
                                   const Eigen::Ref<const Eigen::MatrixXd>& values, bool hold) {
  if (static_cast<Eigen::Index>(times.size()) != values.rows())
    invalid("torques", "an array with " + std::to_string(values.rows()) + " rows",
            "one row per output time (" + std::to_string(times.size()) + " rows, shape (K, n_links))");
  std::vector<TorqueInput> inputs;
  for (Eigen::Index j = 0; j < values.cols(); ++j) {
    Table table;
    table.times = times;
    table.hold = hold;
    table.values.resize(times.size());
    for (Eigen::Index k = 0; k < values.rows(); ++k) table.values[k] = values(k, j);
    inputs.emplace_back(std::move(table));
  }
  return JointTorques(std::move(inputs));
}

void JointTorques::validate(int n_joints, const std::string& name, int dof) const {
  if (feedback_) {
    feedback_->validate(n_joints, dof, name);
    return;
  }
  if (n_joints_ != n_joints)
    invalid(name, std::to_string(n_joints_) + " torque entries",
            "one entry per joint (" + std::to_string(n_joints) + ")");
  for (std::size_t i = 0; i < inputs_.size(); ++i)
    flexarm::validate(inputs_[i], name + "[" + std::to_string(i) + "]", n_joints);
}

void JointTorques::evaluate(double t, const VectorRef& q, const VectorRef& qd,
                            Eigen::Ref<Eigen::VectorXd> tau) const {
  if (function_)
    function_(t, q, qd, tau);
  else if (feedback_)
    feedback_->evaluate(t, q, qd, tau);
  else
    for (int i = 0; i < n_joints_; ++i) tau[i] = torque_value(inputs_[i], t, q, qd);
  if (limits_.size() != 0) clip(tau);
}

void JointTorques::clip(Eigen::Ref<Eigen::VectorXd> tau) const {
  for (Eigen::Index i = 0; i < tau.size(); ++i) tau[i] = std::clamp(tau[i], -limits_[i], limits_[i]);
}

JointTorques JointTorques::clipped(const Eigen::VectorXd& limits, const std::string& name) const {
  if (limits.size() != n_joints_)
    invalid(name, std::to_string(limits.size()) + " limits", "one per joint (" + std::to_string(n_joints_) + ")");
  for (Eigen::Index i = 0; i < limits.size(); ++i)
    if (!(limits[i] > 0.0))  // NaN too; +inf is no limit
      invalid(name + "[" + std::to_string(i) + "]", detail::format_value(limits[i]),
              "a torque limit > 0 [N m] (inf: none)");
  JointTorques out = *this;
  out.limits_ = limits;
  return out;
}

bool JointTorques::gradient(double t, const VectorRef& q, const VectorRef& qd, Eigen::Ref<Eigen::MatrixXd> dtau_dq,
                            Eigen::Ref<Eigen::MatrixXd> dtau_dqd) const {
  if (function_) {
    dtau_dq.setZero();
    dtau_dqd.setZero();
    return false;
  }
  if (feedback_) {  // τ = τ_ff(t) − K (x − x_ref(t)), x = (q, q̇)
    const Eigen::MatrixXd& K = feedback_->gain();
    const Eigen::Index N = K.cols() / 2;
    dtau_dq = -K.leftCols(N);
    dtau_dqd = -K.rightCols(N);
  } else {
    for (int i = 0; i < n_joints_; ++i) torque_gradient(inputs_[i], i, t, q, qd, dtau_dq, dtau_dqd);
  }
  if (limits_.size() != 0) {  // a saturated torque does not change with the state
    // (only when an iteration matrix is built: the allocation is off the hot path)
    Eigen::VectorXd raw(n_joints_);
    if (feedback_)
      feedback_->evaluate(t, q, qd, raw);
    else
      for (int i = 0; i < n_joints_; ++i) raw[i] = torque_value(inputs_[i], t, q, qd);
    for (int i = 0; i < n_joints_; ++i)
      if (std::abs(raw[i]) > limits_[i]) {
        dtau_dq.row(i).setZero();
        dtau_dqd.row(i).setZero();
      }
  }
  return true;
}

std::vector<double> JointTorques::breakpoints(double t_begin, double t_end) const {
  std::vector<double> out;
  for (const auto& input : inputs_)
    for (double b : flexarm::breakpoints(input))
      if (b > t_begin && b < t_end) out.push_back(b);
  if (feedback_)
    for (double b : feedback_->breakpoints())
      if (b > t_begin && b < t_end) out.push_back(b);
  for (double b : function_breakpoints_)
    if (b > t_begin && b < t_end) out.push_back(b);
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

std::vector<std::string> JointTorques::describe() const {
  std::vector<std::string> out;
  if (feedback_) out.push_back(feedback_->describe());
  for (const auto& input : inputs_) out.push_back(flexarm::describe(input));
  return out;
}

}  // namespace flexarm
