// Forward-mode automatic differentiation (docs/theory.md §14): a dual number
// v + Σ_k d_k ε_k with K independent infinitesimal directions (ε_j ε_k = 0),
// so that one evaluation of a function of duals gives its value and K
// directional derivatives exactly (to round-off, no truncation error). The
// operators are the ones the templated recursive pass (recursive_pass.hpp)
// uses: + − × / between duals and with doubles, unary −, the compound
// assignments, and sin, cos found by argument-dependent lookup.
//
// Internal header. The directions are a fixed-size array, so a Dual never
// allocates and the loops over k unroll and vectorise. The array comes first
// and the struct is 16-byte aligned: every d[] then starts on a 16-byte
// boundary (also in arrays of Duals), and GCC turns the k loops into packed
// SSE2 arithmetic; with v first (d at offset 8) it emitted mostly scalar code
// and the 12-direction pass of the derivatives took 25 % longer
// (bench/README.md). Same operations per direction, so the same results bit
// for bit.
#pragma once

#include <cmath>

namespace flexarm::detail {

template <int K>
struct alignas(16) Dual {
  double d[K] = {};
  double v = 0.0;

  Dual() = default;
  // Implicit from a double: a constant (zero derivatives), so S(0.0) and
  // `S x = 1.0` work as they do for double and complex.
  Dual(double value) : v(value) {}  // NOLINT(google-explicit-constructor)

  Dual& operator+=(const Dual& b) {
    v += b.v;
    for (int k = 0; k < K; ++k) d[k] += b.d[k];
    return *this;
  }
  Dual& operator-=(const Dual& b) {
    v -= b.v;
    for (int k = 0; k < K; ++k) d[k] -= b.d[k];
    return *this;
  }
  Dual& operator*=(const Dual& b) {
    for (int k = 0; k < K; ++k) d[k] = d[k] * b.v + v * b.d[k];
    v *= b.v;
    return *this;
  }
  Dual& operator+=(double b) {
    v += b;
    return *this;
  }
  Dual& operator-=(double b) {
    v -= b;
    return *this;
  }
  Dual& operator*=(double b) {
    v *= b;
    for (int k = 0; k < K; ++k) d[k] *= b;
    return *this;
  }
};

template <int K>
inline Dual<K> operator+(const Dual<K>& a, const Dual<K>& b) {
  Dual<K> r;
  r.v = a.v + b.v;
  for (int k = 0; k < K; ++k) r.d[k] = a.d[k] + b.d[k];
  return r;
}
template <int K>
inline Dual<K> operator-(const Dual<K>& a, const Dual<K>& b) {
  Dual<K> r;
  r.v = a.v - b.v;
  for (int k = 0; k < K; ++k) r.d[k] = a.d[k] - b.d[k];
  return r;
}
template <int K>
inline Dual<K> operator*(const Dual<K>& a, const Dual<K>& b) {
  Dual<K> r;
  r.v = a.v * b.v;
  for (int k = 0; k < K; ++k) r.d[k] = a.d[k] * b.v + a.v * b.d[k];
  return r;
}
template <int K>
inline Dual<K> operator/(const Dual<K>& a, const Dual<K>& b) {
  Dual<K> r;
  const double inv = 1.0 / b.v;
  r.v = a.v * inv;
  for (int k = 0; k < K; ++k) r.d[k] = (a.d[k] - r.v * b.d[k]) * inv;
  return r;
}
template <int K>
inline Dual<K> operator-(const Dual<K>& a) {
  Dual<K> r;
  r.v = -a.v;
  for (int k = 0; k < K; ++k) r.d[k] = -a.d[k];
  return r;
}
template <int K>
inline Dual<K> operator+(const Dual<K>& a) {
  return a;
}

// Mixed with doubles.
template <int K>
inline Dual<K> operator+(const Dual<K>& a, double b) {
  Dual<K> r = a;
  r.v += b;
  return r;
}
template <int K>
inline Dual<K> operator+(double a, const Dual<K>& b) {
  return b + a;
}
template <int K>
inline Dual<K> operator-(const Dual<K>& a, double b) {
  Dual<K> r = a;
  r.v -= b;
  return r;
}
template <int K>
inline Dual<K> operator-(double a, const Dual<K>& b) {
  Dual<K> r;
  r.v = a - b.v;
  for (int k = 0; k < K; ++k) r.d[k] = -b.d[k];
  return r;
}
template <int K>
inline Dual<K> operator*(const Dual<K>& a, double b) {
  Dual<K> r;
  r.v = a.v * b;
  for (int k = 0; k < K; ++k) r.d[k] = a.d[k] * b;
  return r;
}
template <int K>
inline Dual<K> operator*(double a, const Dual<K>& b) {
  return b * a;
}
template <int K>
inline Dual<K> operator/(const Dual<K>& a, double b) {
  return a * (1.0 / b);
}
template <int K>
inline Dual<K> operator/(double a, const Dual<K>& b) {
  Dual<K> r;
  r.v = a / b.v;
  const double f = -r.v / b.v;
  for (int k = 0; k < K; ++k) r.d[k] = f * b.d[k];
  return r;
}

// Elementary functions (found by ADL from the templated code).
template <int K>
inline Dual<K> sin(const Dual<K>& a) {
  Dual<K> r;
  r.v = std::sin(a.v);
  const double c = std::cos(a.v);
  for (int k = 0; k < K; ++k) r.d[k] = c * a.d[k];
  return r;
}
template <int K>
inline Dual<K> cos(const Dual<K>& a) {
  Dual<K> r;
  r.v = std::cos(a.v);
  const double s = -std::sin(a.v);
  for (int k = 0; k < K; ++k) r.d[k] = s * a.d[k];
  return r;
}
template <int K>
inline Dual<K> sqrt(const Dual<K>& a) {
  Dual<K> r;
  r.v = std::sqrt(a.v);
  const double f = 0.5 / r.v;
  for (int k = 0; k < K; ++k) r.d[k] = f * a.d[k];
  return r;
}
// asin: d/dx asin x = 1/√(1 − x²) (|x| < 1; at ±1 the derivative is infinite).
template <int K>
inline Dual<K> asin(const Dual<K>& a) {
  Dual<K> r;
  r.v = std::asin(a.v);
  const double f = 1.0 / std::sqrt(1.0 - a.v * a.v);
  for (int k = 0; k < K; ++k) r.d[k] = f * a.d[k];
  return r;
}

}  // namespace flexarm::detail
