// An operation tape: a recording scalar type `Rec` on which the templated
// equations (recursive_pass.hpp) run once, leaving the straight-line program
// they executed as a list of nodes (docs/casadi.md). Python replays the tape
// on casadi.SX, so the CasADi graph comes from the same C++ equations that
// serve arm.forward_dynamics, with no link to libcasadi.
//
// Rec supports what the templated code uses: + − × / (also with doubles),
// unary minus, the compound assignments, sin, cos, sqrt and asin (found by
// argument-dependent lookup). It has no comparisons: a recorded program
// cannot branch on data, so the tape is the same function at every state.
//
// While recording, constants are folded (an operation on two constants is a
// constant computed in double, as the double code computes it), x·0, x·1,
// x ± 0 and x/1 are simplified, and repeated operations on the same operands
// share one node (hash-consing), so passes that share frames share their
// trigonometry. Internal header.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <unordered_map>
#include <vector>

namespace flexarm::detail {

enum class TapeOp : std::int32_t { input = 0, constant = 1, add, sub, mul, div, neg, sin, cos, sqrt, asin };

class Tape {
 public:
  // Node arrays: op, first and second operand (−1: none), constant value;
  // an input node's first operand is its position in the input list.
  std::vector<std::int32_t> op, arg0, arg1;
  std::vector<double> value;
  std::vector<std::int32_t> inputs;   // node of each input
  std::vector<std::int32_t> outputs;  // node of each output (−1 never: constants get a node)

  std::int32_t add_input() {
    const auto id = push(TapeOp::input, static_cast<std::int32_t>(inputs.size()), -1, 0.0);
    inputs.push_back(id);
    return id;
  }
  std::int32_t constant(double v) {
    std::uint64_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    auto it = constants_.find(bits);
    if (it != constants_.end()) return it->second;
    const auto id = push(TapeOp::constant, -1, -1, v);
    constants_.emplace(bits, id);
    return id;
  }
  std::int32_t node(TapeOp o, std::int32_t a, std::int32_t b = -1) {
    if ((o == TapeOp::add || o == TapeOp::mul) && b < a) std::swap(a, b);  // commutative: one node
    const std::uint64_t key = (static_cast<std::uint64_t>(static_cast<std::uint32_t>(a)) << 32) |
                              static_cast<std::uint32_t>(b);
    auto& table = memo_[static_cast<int>(o)];
    auto it = table.find(key);
    if (it != table.end()) return it->second;
    const auto id = push(o, a, b, 0.0);
    table.emplace(key, id);
    return id;
  }
  // Keeps only the nodes the outputs need, renumbered in order.
  void prune();
  // The outputs for the given inputs, evaluated in double (for tests).
  std::vector<double> evaluate(const std::vector<double>& in) const;

 private:
  std::int32_t push(TapeOp o, std::int32_t a, std::int32_t b, double v) {
    op.push_back(static_cast<std::int32_t>(o));
    arg0.push_back(a);
    arg1.push_back(b);
    value.push_back(v);
    return static_cast<std::int32_t>(op.size() - 1);
  }
  std::unordered_map<std::uint64_t, std::int32_t> constants_;
  std::unordered_map<std::uint64_t, std::int32_t> memo_[11];
};

// The tape being recorded (one per thread; set by TapeScope).
inline Tape*& active_tape() {
  thread_local Tape* tape = nullptr;
  return tape;
}

struct TapeScope {
  explicit TapeScope(Tape& t) : previous(active_tape()) { active_tape() = &t; }
  ~TapeScope() { active_tape() = previous; }
  TapeScope(const TapeScope&) = delete;
  TapeScope& operator=(const TapeScope&) = delete;
  Tape* previous;
};

// A recorded scalar: a node of the active tape, or a constant not yet on it.
struct Rec {
  std::int32_t id = -1;  // −1: the constant c
  double c = 0.0;

  Rec() = default;
  Rec(double v) : c(v) {}  // NOLINT(google-explicit-constructor): constants mix freely
  static Rec input() {
    Rec r;
    r.id = active_tape()->add_input();
    return r;
  }
  bool is_constant() const { return id < 0; }
  bool is(double v) const { return id < 0 && c == v; }
  // The node of this value (a constant gets its node on first use).
  std::int32_t node() const { return id >= 0 ? id : active_tape()->constant(c); }

  Rec& operator+=(const Rec& b);
  Rec& operator-=(const Rec& b);
  Rec& operator*=(const Rec& b);
  Rec& operator/=(const Rec& b);
};

inline Rec make_node(TapeOp o, const Rec& a, const Rec& b) {
  Rec r;
  r.id = active_tape()->node(o, a.node(), b.node());
  return r;
}
inline Rec make_node(TapeOp o, const Rec& a) {
  Rec r;
  r.id = active_tape()->node(o, a.node());
  return r;
}

inline Rec operator+(const Rec& a, const Rec& b) {
  if (a.is_constant() && b.is_constant()) return Rec(a.c + b.c);
  if (a.is(0.0)) return b;
  if (b.is(0.0)) return a;
  return make_node(TapeOp::add, a, b);
}
inline Rec operator-(const Rec& a) {
  if (a.is_constant()) return Rec(-a.c);
  return make_node(TapeOp::neg, a);
}
inline Rec operator-(const Rec& a, const Rec& b) {
  if (a.is_constant() && b.is_constant()) return Rec(a.c - b.c);
  if (b.is(0.0)) return a;
  if (a.is(0.0)) return -b;
  return make_node(TapeOp::sub, a, b);
}
inline Rec operator*(const Rec& a, const Rec& b) {
  if (a.is_constant() && b.is_constant()) return Rec(a.c * b.c);
  if (a.is(0.0) || b.is(0.0)) return Rec(0.0);  // the recorded values are finite
  if (a.is(1.0)) return b;
  if (b.is(1.0)) return a;
  if (a.is(-1.0)) return -b;
  if (b.is(-1.0)) return -a;
  return make_node(TapeOp::mul, a, b);
}
inline Rec operator/(const Rec& a, const Rec& b) {
  if (a.is_constant() && b.is_constant()) return Rec(a.c / b.c);
  if (a.is(0.0)) return Rec(0.0);
  if (b.is(1.0)) return a;
  return make_node(TapeOp::div, a, b);
}
inline Rec operator+(const Rec& a) { return a; }
inline Rec& Rec::operator+=(const Rec& b) { return *this = *this + b; }
inline Rec& Rec::operator-=(const Rec& b) { return *this = *this - b; }
inline Rec& Rec::operator*=(const Rec& b) { return *this = *this * b; }
inline Rec& Rec::operator/=(const Rec& b) { return *this = *this / b; }

// With doubles (overloads, so that `2.0 * x` does not need a conversion).
inline Rec operator+(const Rec& a, double b) { return a + Rec(b); }
inline Rec operator+(double a, const Rec& b) { return Rec(a) + b; }
inline Rec operator-(const Rec& a, double b) { return a - Rec(b); }
inline Rec operator-(double a, const Rec& b) { return Rec(a) - b; }
inline Rec operator*(const Rec& a, double b) { return a * Rec(b); }
inline Rec operator*(double a, const Rec& b) { return Rec(a) * b; }
inline Rec operator/(const Rec& a, double b) { return a / Rec(b); }
inline Rec operator/(double a, const Rec& b) { return Rec(a) / b; }

inline Rec sin(const Rec& a) { return a.is_constant() ? Rec(std::sin(a.c)) : make_node(TapeOp::sin, a); }
inline Rec cos(const Rec& a) { return a.is_constant() ? Rec(std::cos(a.c)) : make_node(TapeOp::cos, a); }
inline Rec sqrt(const Rec& a) { return a.is_constant() ? Rec(std::sqrt(a.c)) : make_node(TapeOp::sqrt, a); }
inline Rec asin(const Rec& a) { return a.is_constant() ? Rec(std::asin(a.c)) : make_node(TapeOp::asin, a); }

// A recorded value has no number at recording time: checks on a value that
// the double code makes (e.g. a slope below 1 before a square root) are not
// part of the recorded function, so they see 0.
inline double real_value(const Rec&) { return 0.0; }

inline void Tape::prune() {
  const std::size_t n = op.size();
  std::vector<char> keep(n, 0);
  for (auto o : outputs) keep[o] = 1;
  for (auto i : inputs) keep[i] = 1;  // inputs stay (their positions are the interface)
  for (std::size_t k = n; k-- > 0;) {
    if (!keep[k]) continue;
    if (arg0[k] >= 0 && op[k] != static_cast<std::int32_t>(TapeOp::input)) keep[arg0[k]] = 1;
    if (arg1[k] >= 0) keep[arg1[k]] = 1;
  }
  std::vector<std::int32_t> new_id(n, -1);
  std::int32_t next = 0;
  for (std::size_t k = 0; k < n; ++k) {
    if (!keep[k]) continue;
    new_id[k] = next;
    const bool is_input = op[k] == static_cast<std::int32_t>(TapeOp::input);
    op[next] = op[k];
    arg0[next] = (is_input || arg0[k] < 0) ? arg0[k] : new_id[arg0[k]];
    arg1[next] = arg1[k] < 0 ? -1 : new_id[arg1[k]];
    value[next] = value[k];
    ++next;
  }
  op.resize(next);
  arg0.resize(next);
  arg1.resize(next);
  value.resize(next);
  for (auto& i : inputs) i = new_id[i];
  for (auto& o : outputs) o = new_id[o];
  constants_.clear();
  for (auto& m : memo_) m.clear();
}

inline std::vector<double> Tape::evaluate(const std::vector<double>& in) const {
  if (in.size() != inputs.size()) throw std::invalid_argument("Tape::evaluate: wrong number of inputs");
  std::vector<double> v(op.size());
  for (std::size_t k = 0; k < op.size(); ++k) {
    const double a = arg0[k] >= 0 && op[k] > 1 ? v[arg0[k]] : 0.0, b = arg1[k] >= 0 ? v[arg1[k]] : 0.0;
    switch (static_cast<TapeOp>(op[k])) {
      case TapeOp::input: v[k] = in[arg0[k]]; break;
      case TapeOp::constant: v[k] = value[k]; break;
      case TapeOp::add: v[k] = a + b; break;
      case TapeOp::sub: v[k] = a - b; break;
      case TapeOp::mul: v[k] = a * b; break;
      case TapeOp::div: v[k] = a / b; break;
      case TapeOp::neg: v[k] = -a; break;
      case TapeOp::sin: v[k] = std::sin(a); break;
      case TapeOp::cos: v[k] = std::cos(a); break;
      case TapeOp::sqrt: v[k] = std::sqrt(a); break;
      case TapeOp::asin: v[k] = std::asin(a); break;
    }
  }
  std::vector<double> out(outputs.size());
  for (std::size_t k = 0; k < outputs.size(); ++k) out[k] = v[outputs[k]];
  return out;
}

}  // namespace flexarm::detail
