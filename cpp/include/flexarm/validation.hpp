// Input checks shared by every public entry point. Each failure throws
// std::invalid_argument whose message names the parameter, the value received
// and what is expected, so that a user can fix the call from the message alone.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <stdexcept>
#include <string>

namespace flexarm {

namespace detail {
// The shortest text that reads back as v (0.1, not 0.10000000000000001).
inline std::string format_value(double v) {
  std::string text;
  for (int digits = 6; digits <= 17; ++digits) {
    std::ostringstream s;
    s.precision(digits);
    s << v;
    text = s.str();
    if (!std::isfinite(v) || std::strtod(text.c_str(), nullptr) == v) break;
  }
  return text;
}
}  // namespace detail

[[noreturn]] inline void invalid(const std::string& name, const std::string& got,
                                 const std::string& expected) {
  throw std::invalid_argument(name + " = " + got + " is invalid: expected " + expected);
}

inline void require_finite(const std::string& name, double v) {
  if (!std::isfinite(v)) invalid(name, detail::format_value(v), "a finite number");
}

inline void require_positive(const std::string& name, double v) {
  if (!std::isfinite(v) || !(v > 0.0))
    invalid(name, detail::format_value(v), "a positive finite number");
}

inline void require_non_negative(const std::string& name, double v) {
  if (!std::isfinite(v) || v < 0.0)
    invalid(name, detail::format_value(v), "a finite number >= 0");
}

inline void require_count(const std::string& name, long v, long lo, long hi) {
  if (v < lo || v > hi)
    invalid(name, std::to_string(v),
            "a whole number from " + std::to_string(lo) + " to " + std::to_string(hi));
}

// An output argument of a fixed shape (it is written, not resized).
inline void require_output(const std::string& name, Eigen::Index rows, Eigen::Index cols, Eigen::Index expected_rows,
                           Eigen::Index expected_cols) {
  if (rows != expected_rows || cols != expected_cols)
    invalid(name, "an output of shape " + std::to_string(rows) + "x" + std::to_string(cols),
            "shape " + std::to_string(expected_rows) + "x" + std::to_string(expected_cols));
}

// A vector argument: length check and finiteness of every entry.
inline void require_vector(const std::string& name, const Eigen::Ref<const Eigen::VectorXd>& v,
                           Eigen::Index expected_size) {
  if (v.size() != expected_size)
    invalid(name, "a vector of length " + std::to_string(v.size()),
            "length " + std::to_string(expected_size));
  for (Eigen::Index k = 0; k < v.size(); ++k)
    if (!std::isfinite(v[k]))
      invalid(name + "[" + std::to_string(k) + "]", detail::format_value(v[k]), "a finite number");
}

}  // namespace flexarm
