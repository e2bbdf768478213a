// Input shapers (docs/theory.md §9, §15): a sequence of impulses A_i at
// times t_i (amplitudes summing to 1) that, convolved with a command, cancels
// the residual vibration of a mode of frequency f and damping ratio ζ.
//
// With K = exp(−ζπ/√(1−ζ²)) and the damped period T_d = 1/(f √(1−ζ²)):
//   ZV   [1, K]/(1+K)                       at [0, T_d/2]
//   ZVD  [1, 2K, K²]/(1+K)²                 at [0, T_d/2, T_d]
//   ZVDD [1, 3K, 3K², K³]/(1+K)³            at [0, T_d/2, T_d, 3T_d/2]
//   EI   [(1+V)/4, (1−V)/2, (1+V)/4]        at [0, T_d/2, T_d]
// EI is the undamped extra-insensitive shaper with tolerable vibration V
// (Singer & Seering 1990's formula for ζ = 0); for ζ > 0 the same amplitudes
// are placed on the damped period T_d, an approximation (exact at ζ = 0).
//
// Shapers for several modes are convolved: every pairwise sum of times with
// the product of the amplitudes, equal times merged.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "flexarm/joint_trajectory.hpp"
#include "flexarm/torque_inputs.hpp"

namespace flexarm {

enum class ShaperKind { zv, zvd, zvdd, ei };
// "zv", "zvd", "zvdd", "ei" (case-sensitive); std::invalid_argument naming
// `kind` and the accepted names otherwise.
ShaperKind shaper_kind_from_name(const std::string& name);
std::string shaper_kind_name(ShaperKind kind);

class InputShaper {
 public:
  // The shaper of `kind` for one mode: frequency_hz > 0, 0 <= damping_ratio
  // < 1, tolerance in (0, 1) (EI only; checked for every kind). Throws
  // std::invalid_argument naming the argument.
  InputShaper(ShaperKind kind, double frequency_hz, double damping_ratio = 0.0, double tolerance = 0.05);
  // An explicit impulse sequence: times finite, >= 0 and strictly increasing,
  // amplitudes finite and summing to 1 (within 1e-9). At least one impulse.
  static InputShaper from_impulses(std::vector<double> times, std::vector<double> amplitudes,
                                   std::string description = "");

  const std::vector<double>& times() const { return times_; }            // [s]
  const std::vector<double>& amplitudes() const { return amplitudes_; }  // sum 1
  int size() const { return static_cast<int>(times_.size()); }
  // t_last − t_first [s]: the delay the shaper adds to a command.
  double duration() const { return times_.back() - times_.front(); }
  const std::string& description() const { return description_; }

  // The shaper for both modes: times t_i + s_j, amplitudes A_i B_j, equal
  // times (within 1e-12 of the longer duration) merged, sorted.
  InputShaper convolve(const InputShaper& other) const;

  // Residual vibration ratio V(f) of a mode of frequency f [Hz] and damping
  // ratio ζ driven by the shaped impulse (or step), relative to the
  // unshaped one (ω = 2πf, ω_d = ω√(1−ζ²), t_N the last impulse time):
  //   V = exp(−ζωt_N) √((Σ A_i e^{ζωt_i} cos ω_d t_i)² + (Σ A_i e^{ζωt_i} sin ω_d t_i)²),
  // the standard percentage-vibration formula (Singer & Seering 1990): the
  // shaped vibration amplitude at t_N over the unshaped one at t = 0. Compared
  // at the same time after t_N, the ratio of amplitudes is V e^{ζωt_N}; for
  // ζ = 0 the two agree.
  // frequencies > 0, 0 <= damping_ratio < 1.
  Eigen::VectorXd sensitivity(const Eigen::Ref<const Eigen::VectorXd>& frequencies_hz,
                              double damping_ratio = 0.0) const;

 private:
  InputShaper() = default;
  std::vector<double> times_, amplitudes_;
  std::string description_;
};

// The shaped profile Σ_i A_i base(t − t_i) (a TorqueProfile, usable as a
// torque or as a JointPD reference). Its breakpoints are the base's shifted
// by every t_i.
Shaped shape(const InputShaper& shaper, TorqueProfile base);

// The shaped joint motion θ_s(t) = Σ_i A_i θ(t − t_i) (θ̇, θ̈ alike), with θ
// held at rest before the trajectory's start and after its end. The
// trajectory must start and end at rest (θ̇ = 0, and θ̈ = 0 for quintic),
// else std::invalid_argument naming `trajectory`. The result is exact: on
// every interval between the shifted knots each term is one polynomial of
// the interpolation's degree, so the Hermite interpolant through θ, θ̇ (θ̈)
// of the sum at the merged knots reproduces it. It runs from the start to
// end + shaper.duration().
JointTrajectory shape(const InputShaper& shaper, const JointTrajectory& trajectory);

}  // namespace flexarm
