// Input shapers; see input_shaper.hpp and docs/theory.md §9.
#include "flexarm/input_shaper.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>
#include <memory>
#include <utility>

#include "flexarm/validation.hpp"

namespace flexarm {

ShaperKind shaper_kind_from_name(const std::string& name) {
  if (name == "zv") return ShaperKind::zv;
  if (name == "zvd") return ShaperKind::zvd;
  if (name == "zvdd") return ShaperKind::zvdd;
  if (name == "ei") return ShaperKind::ei;
  invalid("kind", "'" + name + "'", "one of 'zv', 'zvd', 'zvdd', 'ei'");
}

std::string shaper_kind_name(ShaperKind kind) {
  switch (kind) {
    case ShaperKind::zv: return "zv";
    case ShaperKind::zvd: return "zvd";
    case ShaperKind::zvdd: return "zvdd";
    case ShaperKind::ei: return "ei";
  }
  return "?";
}

namespace {
std::string g(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}
}  // namespace

InputShaper::InputShaper(ShaperKind kind, double frequency_hz, double damping_ratio, double tolerance) {
  require_positive("frequency_hz", frequency_hz);
  if (!std::isfinite(damping_ratio) || damping_ratio < 0.0 || damping_ratio >= 1.0)
    invalid("damping_ratio", detail::format_value(damping_ratio), "a damping ratio with 0 <= damping_ratio < 1");
  if (!std::isfinite(tolerance) || !(tolerance > 0.0) || !(tolerance < 1.0))
    invalid("tolerance", detail::format_value(tolerance),
            "a tolerable residual vibration ratio with 0 < tolerance < 1 (e.g. 0.05 for 5 %)");
  const double root = std::sqrt(1.0 - damping_ratio * damping_ratio);
  const double K = std::exp(-damping_ratio * M_PI / root);
  const double Td = 1.0 / (frequency_hz * root);
  switch (kind) {
    case ShaperKind::zv:
      times_ = {0.0, 0.5 * Td};
      amplitudes_ = {1.0, K};
      break;
    case ShaperKind::zvd:
      times_ = {0.0, 0.5 * Td, Td};
      amplitudes_ = {1.0, 2.0 * K, K * K};
      break;
    case ShaperKind::zvdd:
      times_ = {0.0, 0.5 * Td, Td, 1.5 * Td};
      amplitudes_ = {1.0, 3.0 * K, 3.0 * K * K, K * K * K};
      break;
    case ShaperKind::ei:
      times_ = {0.0, 0.5 * Td, Td};
      amplitudes_ = {0.25 * (1.0 + tolerance), 0.5 * (1.0 - tolerance), 0.25 * (1.0 + tolerance)};
      break;
  }
  const double sum = std::accumulate(amplitudes_.begin(), amplitudes_.end(), 0.0);
  for (double& a : amplitudes_) a /= sum;
  description_ = shaper_kind_name(kind) + "(" + g(frequency_hz) + " Hz, zeta=" + g(damping_ratio);
  if (kind == ShaperKind::ei) description_ += ", V=" + g(tolerance);
  description_ += ")";
}

InputShaper InputShaper::from_impulses(std::vector<double> times, std::vector<double> amplitudes,
                                       std::string description) {
  if (times.empty()) invalid("times", "an empty list", "at least one impulse time");
  if (amplitudes.size() != times.size())
    invalid("amplitudes", std::to_string(amplitudes.size()) + " values",
            "one amplitude per time (" + std::to_string(times.size()) + ")");
  double sum = 0.0;
  for (std::size_t k = 0; k < times.size(); ++k) {
    require_non_negative("times[" + std::to_string(k) + "]", times[k]);
    require_finite("amplitudes[" + std::to_string(k) + "]", amplitudes[k]);
    if (k > 0 && !(times[k] > times[k - 1]))
      invalid("times[" + std::to_string(k) + "]", detail::format_value(times[k]),
              "strictly increasing impulse times (times[" + std::to_string(k - 1) +
                  "] = " + detail::format_value(times[k - 1]) + ")");
    sum += amplitudes[k];
  }
  if (!(std::abs(sum - 1.0) <= 1e-9))
    invalid("amplitudes", "values summing to " + detail::format_value(sum),
            "amplitudes summing to 1 (a shaper must not change the final value of a command)");
  InputShaper s;
  s.times_ = std::move(times);
  s.amplitudes_ = std::move(amplitudes);
  s.description_ = description.empty() ? std::to_string(s.times_.size()) + " impulses" : std::move(description);
  return s;
}

InputShaper InputShaper::convolve(const InputShaper& other) const {
  std::vector<std::pair<double, double>> all;
  all.reserve(times_.size() * other.times_.size());
  for (std::size_t i = 0; i < times_.size(); ++i)
    for (std::size_t j = 0; j < other.times_.size(); ++j)
      all.emplace_back(times_[i] + other.times_[j], amplitudes_[i] * other.amplitudes_[j]);
  std::sort(all.begin(), all.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  const double eps = 1e-12 * std::max({1.0, duration(), other.duration()});
  InputShaper s;
  for (const auto& [t, a] : all) {
    if (!s.times_.empty() && t - s.times_.back() <= eps) {
      s.amplitudes_.back() += a;
    } else {
      s.times_.push_back(t);
      s.amplitudes_.push_back(a);
    }
  }
  s.description_ = description_ + " * " + other.description_;
  return s;
}

Eigen::VectorXd InputShaper::sensitivity(const Eigen::Ref<const Eigen::VectorXd>& frequencies_hz,
                                         double damping_ratio) const {
  if (!std::isfinite(damping_ratio) || damping_ratio < 0.0 || damping_ratio >= 1.0)
    invalid("damping_ratio", detail::format_value(damping_ratio), "a damping ratio with 0 <= damping_ratio < 1");
  Eigen::VectorXd v(frequencies_hz.size());
  const double root = std::sqrt(1.0 - damping_ratio * damping_ratio);
  const double tN = times_.back();
  for (Eigen::Index k = 0; k < frequencies_hz.size(); ++k) {
    require_positive("frequencies_hz[" + std::to_string(k) + "]", frequencies_hz[k]);
    const double w = 2.0 * M_PI * frequencies_hz[k], wd = w * root;
    double c = 0.0, s = 0.0;
    // e^{ζω(t_i − t_N)} instead of e^{−ζωt_N} e^{ζωt_i}: no overflow.
    for (std::size_t i = 0; i < times_.size(); ++i) {
      const double e = amplitudes_[i] * std::exp(damping_ratio * w * (times_[i] - tN));
      c += e * std::cos(wd * times_[i]);
      s += e * std::sin(wd * times_[i]);
    }
    v[k] = std::hypot(c, s);
  }
  return v;
}

Shaped shape(const InputShaper& shaper, TorqueProfile base) {
  validate_profile(base, "profile");
  Shaped s;
  s.base = std::make_shared<const ShapedBase>(ShapedBase{std::move(base)});
  s.times = shaper.times();
  s.amplitudes = shaper.amplitudes();
  return s;
}

JointTrajectory shape(const InputShaper& shaper, const JointTrajectory& trajectory) {
  const bool quintic = trajectory.interpolation() == Interpolation::quintic;
  const int n = trajectory.joints();
  const Eigen::Index K = trajectory.knots();
  for (Eigen::Index k : {Eigen::Index{0}, K - 1})
    for (int j = 0; j < n; ++j)
      if (trajectory.velocities()(k, j) != 0.0 || (quintic && trajectory.accelerations()(k, j) != 0.0))
        invalid("trajectory", std::string("a motion that ") + (k == 0 ? "starts" : "ends") + " moving (joint " +
                    std::to_string(j) + ")",
                "a trajectory that starts and ends at rest (zero velocity and acceleration): only such a "
                "motion can be held before and after itself and shaped exactly");
  const std::vector<double>& ti = shaper.times();
  const std::vector<double>& ai = shaper.amplitudes();
  std::vector<double> knots;
  knots.reserve(static_cast<std::size_t>(K) * ti.size());
  for (double t0 : ti)
    for (Eigen::Index k = 0; k < K; ++k) knots.push_back(trajectory.times()[k] + t0);
  std::sort(knots.begin(), knots.end());
  const double eps = 1e-12 * std::max(1.0, knots.back() - knots.front());
  std::vector<double> merged;
  for (double t : knots)
    if (merged.empty() || t - merged.back() > eps) merged.push_back(t);
  const auto M = static_cast<Eigen::Index>(merged.size());
  JointTrajectory::Matrix p = JointTrajectory::Matrix::Zero(M, n), v = p, a = p;
  for (Eigen::Index m = 0; m < M; ++m)
    for (int j = 0; j < n; ++j)
      for (std::size_t i = 0; i < ti.size(); ++i) {
        double th, thd, thdd;
        trajectory.evaluate_joint(merged[static_cast<std::size_t>(m)] - ti[i], j, th, thd, thdd);
        p(m, j) += ai[i] * th;
        v(m, j) += ai[i] * thd;
        a(m, j) += ai[i] * thdd;
      }
  Eigen::VectorXd times = Eigen::Map<const Eigen::VectorXd>(merged.data(), M);
  return JointTrajectory(std::move(times), std::move(p), std::move(v), std::move(a), trajectory.interpolation());
}

}  // namespace flexarm
