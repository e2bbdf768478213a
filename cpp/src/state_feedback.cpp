// Whole-arm state feedback; see state_feedback.hpp.
#include "flexarm/state_feedback.hpp"

#include <algorithm>
#include <utility>

#include "flexarm/validation.hpp"

namespace flexarm {

namespace {
std::string shape_of(Eigen::Index r, Eigen::Index c) {
  return "(" + std::to_string(r) + ", " + std::to_string(c) + ")";
}
}  // namespace

StateFeedback::StateFeedback(Eigen::MatrixXd gain, Eigen::VectorXd reference, std::vector<TorqueProfile> feedforward)
    : gain_(std::move(gain)), feedforward_(std::move(feedforward)) {
  if (reference.size() == 0) reference = Eigen::VectorXd::Zero(gain_.cols());
  if (reference.size() != gain_.cols())
    invalid("StateFeedback.reference", "a state of " + std::to_string(reference.size()) + " entries",
            "one entry per column of K (" + std::to_string(gain_.cols()) + " = 2 dof: q then qd)");
  states_ = reference.transpose();
  check("StateFeedback");
}

StateFeedback::StateFeedback(Eigen::MatrixXd gain, std::vector<double> reference_times, RowMatrix reference_states,
                             std::vector<TorqueProfile> feedforward)
    : gain_(std::move(gain)),
      times_(std::move(reference_times)),
      states_(std::move(reference_states)),
      feedforward_(std::move(feedforward)) {
  if (times_.empty()) invalid("StateFeedback.reference_times", "an empty list", "at least one time");
  if (states_.rows() != static_cast<Eigen::Index>(times_.size()) || states_.cols() != gain_.cols())
    invalid("StateFeedback.reference", "an array of shape " + shape_of(states_.rows(), states_.cols()),
            "shape " + shape_of(static_cast<Eigen::Index>(times_.size()), gain_.cols()) +
                ": one state (q, qd) per reference time, as many entries as K has columns");
  for (std::size_t k = 0; k < times_.size(); ++k) {
    require_finite("StateFeedback.reference_times[" + std::to_string(k) + "]", times_[k]);
    if (k > 0 && !(times_[k] > times_[k - 1]))
      invalid("StateFeedback.reference_times[" + std::to_string(k) + "]", detail::format_value(times_[k]),
              "strictly increasing times (sort them and remove repeated times)");
  }
  check("StateFeedback");
}

void StateFeedback::check(const std::string& name) const {
  if (gain_.rows() < 1 || gain_.cols() < 2 || gain_.cols() % 2 != 0)
    invalid(name + ".K", "a matrix of shape " + shape_of(gain_.rows(), gain_.cols()),
            "shape (n_links, 2 dof): one row per joint, one column per state entry (q then qd)");
  for (Eigen::Index i = 0; i < gain_.rows(); ++i)
    for (Eigen::Index j = 0; j < gain_.cols(); ++j)
      if (!std::isfinite(gain_(i, j)))
        invalid(name + ".K[" + std::to_string(i) + ", " + std::to_string(j) + "]",
                detail::format_value(gain_(i, j)), "a finite number");
  for (Eigen::Index i = 0; i < states_.rows(); ++i)
    for (Eigen::Index j = 0; j < states_.cols(); ++j)
      if (!std::isfinite(states_(i, j)))
        invalid(name + ".reference[" + std::to_string(i) + ", " + std::to_string(j) + "]",
                detail::format_value(states_(i, j)), "a finite number");
  if (!feedforward_.empty() && static_cast<Eigen::Index>(feedforward_.size()) != gain_.rows())
    invalid(name + ".feedforward", std::to_string(feedforward_.size()) + " profiles",
            "None or one profile per joint (" + std::to_string(gain_.rows()) + ")");
  for (std::size_t i = 0; i < feedforward_.size(); ++i)
    validate_profile(feedforward_[i], name + ".feedforward[" + std::to_string(i) + "]");
}

void StateFeedback::validate(int n_joints, int dof, const std::string& name) const {
  const Eigen::Index rows = n_joints, cols = dof >= 0 ? 2 * dof : gain_.cols();
  if (gain_.rows() != rows || gain_.cols() != cols)
    invalid(name + ".K", "a gain of shape " + shape_of(gain_.rows(), gain_.cols()),
            "shape (n_links, 2 dof) = " + shape_of(rows, cols) +
                " for this arm: one row per joint, columns for x = (q, qd)");
  check(name);
}

void StateFeedback::reference(double t, Eigen::Ref<Eigen::VectorXd> out) const {
  if (times_.size() <= 1 || t <= times_.front()) {
    out = states_.row(0).transpose();
    return;
  }
  if (t >= times_.back()) {
    out = states_.row(states_.rows() - 1).transpose();
    return;
  }
  const auto k = static_cast<Eigen::Index>(std::upper_bound(times_.begin(), times_.end(), t) - times_.begin());
  const double s = (t - times_[k - 1]) / (times_[k] - times_[k - 1]);
  out = ((1.0 - s) * states_.row(k - 1) + s * states_.row(k)).transpose();
}

void StateFeedback::evaluate(double t, const VectorRef& q, const VectorRef& qd,
                             Eigen::Ref<Eigen::VectorXd> tau) const {
  const Eigen::Index n = gain_.rows(), N = gain_.cols() / 2;
  for (Eigen::Index i = 0; i < n; ++i) tau[i] = feedforward_.empty() ? 0.0 : profile_value(feedforward_[i], t);
  // x_ref(t) = (1 − s) row k0 + s row k1 (k0 = k1 when held or constant).
  Eigen::Index k0 = 0, k1 = 0;
  double s = 0.0;
  if (times_.size() > 1) {
    if (t >= times_.back()) {
      k0 = k1 = static_cast<Eigen::Index>(times_.size()) - 1;
    } else if (t > times_.front()) {
      k1 = static_cast<Eigen::Index>(std::upper_bound(times_.begin(), times_.end(), t) - times_.begin());
      k0 = k1 - 1;
      s = (t - times_[k0]) / (times_[k1] - times_[k0]);
    }
  }
  for (Eigen::Index c = 0; c < 2 * N; ++c) {
    const double x = c < N ? q[c] : qd[c - N];
    const double e = x - ((1.0 - s) * states_(k0, c) + s * states_(k1, c));
    for (Eigen::Index i = 0; i < n; ++i) tau[i] -= gain_(i, c) * e;
  }
}

std::vector<double> StateFeedback::breakpoints() const {
  std::vector<double> b = times_;
  for (const auto& p : feedforward_)
    for (double t : profile_breakpoints(p)) b.push_back(t);
  std::sort(b.begin(), b.end());
  return b;
}

std::string StateFeedback::describe() const {
  std::string s = "StateFeedback(K " + shape_of(gain_.rows(), gain_.cols()) + ", reference=";
  s += times_.empty() ? std::string("constant") : std::to_string(times_.size()) + " states";
  if (!feedforward_.empty()) {
    s += ", feedforward=[";
    for (std::size_t i = 0; i < feedforward_.size(); ++i) s += (i ? ", " : "") + describe_profile(feedforward_[i]);
    s += "]";
  }
  return s + ")";
}

}  // namespace flexarm
