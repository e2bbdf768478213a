#include "flexarm/integrators.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

#include "flexarm/validation.hpp"

namespace flexarm {

const std::vector<std::pair<std::string, Method>>& method_names() {
  static const std::vector<std::pair<std::string, Method>> names = {
      {"rk4", Method::rk4},
      {"semi_implicit_euler", Method::semi_implicit_euler},
      {"dopri5", Method::dopri5},
      {"generalized_alpha", Method::generalized_alpha},
      {"exponential_rosenbrock", Method::exponential_rosenbrock},
      {"rk8", Method::rk8},
      {"euler", Method::semi_implicit_euler},
      {"symplectic_euler", Method::semi_implicit_euler},
      {"rk45", Method::dopri5},
      {"genalpha", Method::generalized_alpha},
      {"generalized-alpha", Method::generalized_alpha},
      {"exprb32", Method::exponential_rosenbrock},
  };
  return names;
}

Method method_from_name(const std::string& name) {
  for (const auto& [alias, method] : method_names())
    if (alias == name) return method;
  std::string all;
  for (const auto& entry : method_names()) all += (all.empty() ? "'" : ", '") + entry.first + "'";
  invalid("method", "'" + name + "'", "one of " + all);
}

std::string method_name(Method method) {
  switch (method) {
    case Method::rk4: return "rk4";
    case Method::semi_implicit_euler: return "semi_implicit_euler";
    case Method::dopri5: return "dopri5";
    case Method::generalized_alpha: return "generalized_alpha";
    case Method::exponential_rosenbrock: return "exponential_rosenbrock";
    case Method::rk8: return "rk8";
  }
  return "unknown";
}

double stable_step_limit(Method method, double omega_max) {
  const double inf = std::numeric_limits<double>::infinity();
  if (!(omega_max > 0.0)) return inf;
  switch (method) {
    case Method::rk4: return rk4_stability_factor / omega_max;
    case Method::semi_implicit_euler: return semi_implicit_euler_stability_factor / omega_max;
    case Method::rk8: return rk8_stability_factor / omega_max;
    case Method::dopri5:
    case Method::generalized_alpha:
    case Method::exponential_rosenbrock: return inf;
  }
  return inf;
}

bool is_explicit_fixed_step(Method method) {
  return method == Method::rk4 || method == Method::rk8 || method == Method::semi_implicit_euler;
}

// The 12 stages of Dormand & Prince's 8(5,3) pair with its order-8 weights b,
// as in Hairer's DOP853 code (the digits of scipy.integrate's copy of it).
namespace dop853 {
constexpr double c[12] = {0.0, 0.05260015195876773, 0.0789002279381516, 0.1183503419072274, 0.2816496580927726, 0.3333333333333333, 0.25, 0.3076923076923077, 0.6512820512820513, 0.6, 0.8571428571428571, 1.0};
constexpr double b[12] = {0.054293734116568765, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003, -5.801203960010585, 0.3111643669578199, -0.1521609496625161, 0.20136540080403034, 0.04471061572777259};
// a[i][j], j < i (row i: stage i+1)
constexpr double a[12][11] = {
    {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
    {0.05260015195876773, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
    {0.0197250569845379, 0.0591751709536137, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
    {0.02958758547680685, 0.0, 0.08876275643042054, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
    {0.2413651341592667, 0.0, -0.8845494793282861, 0.924834003261792, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
    {0.037037037037037035, 0.0, 0.0, 0.17082860872947386, 0.12546768756682242, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
    {0.037109375, 0.0, 0.0, 0.17025221101954405, 0.06021653898045596, -0.017578125, 0.0, 0.0, 0.0, 0.0, 0.0},
    {0.03709200011850479, 0.0, 0.0, 0.17038392571223998, 0.10726203044637328, -0.015319437748624402, 0.008273789163814023, 0.0, 0.0, 0.0, 0.0},
    {0.6241109587160757, 0.0, 0.0, -3.3608926294469414, -0.868219346841726, 27.59209969944671, 20.154067550477894, -43.48988418106996, 0.0, 0.0, 0.0},
    {0.47766253643826434, 0.0, 0.0, -2.4881146199716677, -0.590290826836843, 21.230051448181193, 15.279233632882423, -33.28821096898486, -0.020331201708508627, 0.0, 0.0},
    {-0.9371424300859873, 0.0, 0.0, 5.186372428844064, 1.0914373489967295, -8.149787010746927, -18.52006565999696, 22.739487099350505, 2.4936055526796523, -3.0467644718982196, 0.0},
    {2.273310147516538, 0.0, 0.0, -10.53449546673725, -2.0008720582248625, -17.9589318631188, 27.94888452941996, -2.8589982771350235, -8.87285693353063, 12.360567175794303, 0.6433927460157636},
};
}  // namespace dop853

namespace {
// Coefficients γ_k of R(z) = Σ_k γ_k z^k for RK8, from its tableau:
// γ_0 = 1, γ_{k+1} = bᵀ A^k 1.
const std::array<double, 13>& rk8_polynomial() {
  static const std::array<double, 13> g = [] {
    std::array<double, 13> out{};
    std::array<double, 12> v{}, w{};
    v.fill(1.0);
    out[0] = 1.0;
    for (int k = 0; k < 12; ++k) {
      double s = 0.0;
      for (int i = 0; i < 12; ++i) s += dop853::b[i] * v[i];
      out[k + 1] = s;
      for (int i = 0; i < 12; ++i) {
        double r = 0.0;
        for (int j = 0; j < i; ++j) r += dop853::a[i][j] * v[j];
        w[i] = r;
      }
      v = w;
    }
    return out;
  }();
  return g;
}
}  // namespace

std::complex<double> amplification_factor(Method method, std::complex<double> z) {
  if (method == Method::rk4) return 1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)));
  if (method == Method::rk8) {
    const auto& g = rk8_polynomial();
    std::complex<double> r = g[12];
    for (int k = 11; k >= 0; --k) r = r * z + g[k];
    return r;
  }
  invalid("method", "'" + method_name(method) + "'", "'rk4' or 'rk8' (an explicit Runge–Kutta method)");
}

namespace {
// k = (q̇, f(t, q, q̇)) for x = (q, q̇).
inline void derivative(SecondOrderSystem& system, int n, double t, const Eigen::VectorXd& x,
                       Eigen::VectorXd& k) {
  k.head(n) = x.tail(n);
  system.acceleration(t, x.head(n), x.tail(n), k.tail(n));
}
// Time at which to evaluate the inputs for a stage at the end of a step.
inline double end_time(double t, double h, bool end_on_breakpoint) {
  return end_on_breakpoint ? std::nextafter(t + h, t) : t + h;
}
}  // namespace

Rk4::Rk4(int dof)
    : n_(dof), k1_(2 * dof), k2_(2 * dof), k3_(2 * dof), k4_(2 * dof), xs_(2 * dof) {}

void Rk4::step(SecondOrderSystem& system, double t, double h, Eigen::Ref<Eigen::VectorXd> x,
               bool end_on_breakpoint) {
  xs_ = x;
  derivative(system, n_, t, xs_, k1_);
  xs_ = x + (0.5 * h) * k1_;
  derivative(system, n_, t + 0.5 * h, xs_, k2_);
  xs_ = x + (0.5 * h) * k2_;
  derivative(system, n_, t + 0.5 * h, xs_, k3_);
  xs_ = x + h * k3_;
  derivative(system, n_, end_time(t, h, end_on_breakpoint), xs_, k4_);
  x += (h / 6.0) * (k1_ + 2.0 * (k2_ + k3_) + k4_);
}

Rk8::Rk8(int dof) : n_(dof), k_(2 * dof, stages), xs_(2 * dof) {}

void Rk8::step(SecondOrderSystem& system, double t, double h, Eigen::Ref<Eigen::VectorXd> x,
               bool end_on_breakpoint) {
  const Eigen::Index m = 2 * n_;
  for (int i = 0; i < stages; ++i) {
    xs_ = x;
    for (int j = 0; j < i; ++j) {
      const double aij = dop853::a[i][j];
      if (aij != 0.0) xs_.noalias() += (h * aij) * k_.col(j);
    }
    // Only the last stage sits at c = 1 (the end of the step).
    const double ti = i == stages - 1 ? end_time(t, h, end_on_breakpoint) : t + dop853::c[i] * h;
    k_.col(i).head(n_) = xs_.tail(n_);
    system.acceleration(ti, xs_.head(n_), xs_.tail(n_), k_.col(i).tail(n_));
  }
  for (int i = 0; i < stages; ++i)
    if (dop853::b[i] != 0.0) x.noalias() += (h * dop853::b[i]) * k_.col(i).head(m);
}

SemiImplicitEuler::SemiImplicitEuler(int dof) : n_(dof), qdd_(dof) {}

void SemiImplicitEuler::step(SecondOrderSystem& system, double t, double h, Eigen::Ref<Eigen::VectorXd> x,
                             bool /*end_on_breakpoint: the only stage is at t*/) {
  system.acceleration(t, x.head(n_), x.tail(n_), qdd_);
  x.tail(n_) += h * qdd_;
  x.head(n_) += h * x.tail(n_);
}

// Dormand–Prince 5(4) tableau (Hairer, Nørsett & Wanner, table II.5.2).
namespace dp {
constexpr double c2 = 1.0 / 5, c3 = 3.0 / 10, c4 = 4.0 / 5, c5 = 8.0 / 9;
constexpr double a21 = 1.0 / 5;
constexpr double a31 = 3.0 / 40, a32 = 9.0 / 40;
constexpr double a41 = 44.0 / 45, a42 = -56.0 / 15, a43 = 32.0 / 9;
constexpr double a51 = 19372.0 / 6561, a52 = -25360.0 / 2187, a53 = 64448.0 / 6561, a54 = -212.0 / 729;
constexpr double a61 = 9017.0 / 3168, a62 = -355.0 / 33, a63 = 46732.0 / 5247, a64 = 49.0 / 176,
                 a65 = -5103.0 / 18656;
constexpr double a71 = 35.0 / 384, a73 = 500.0 / 1113, a74 = 125.0 / 192, a75 = -2187.0 / 6784,
                 a76 = 11.0 / 84;
// Error weights b_i − b̂_i.
constexpr double e1 = 71.0 / 57600, e3 = -71.0 / 16695, e4 = 71.0 / 1920, e5 = -17253.0 / 339200,
                 e6 = 22.0 / 525, e7 = -1.0 / 40;
}  // namespace dp

void check_adaptive_tolerances(double rtol, double atol) {
  if (!(rtol == 0.0 || (rtol >= minimum_rtol && std::isfinite(rtol))))
    invalid("rtol", detail::format_value(rtol),
            "0 or a relative tolerance >= 2.2e-14 (100 machine epsilons; below it the error control asks for "
            "steps that round-off cannot give, and the run does not end), e.g. 1e-8");
  if (!(atol > 0.0 && std::isfinite(atol)))
    invalid("atol", detail::format_value(atol),
            "an absolute tolerance > 0 in the units of q and q̇, e.g. 1e-10 (a state component at 0, as every one "
            "of an arm at rest, has no relative scale)");
}

DormandPrince54::DormandPrince54(int dof, AdaptiveSettings settings)
    : n_(dof), s_(std::move(settings)) {
  check_adaptive_tolerances(s_.rtol, s_.atol);
  for (auto* v : {&x0_, &xs_, &x1_, &err_, &k1_, &k2_, &k3_, &k4_, &k5_, &k6_, &k7_}) v->resize(2 * dof);
}

void DormandPrince54::evaluate(SecondOrderSystem& system, double t, const Eigen::VectorXd& x,
                               Eigen::VectorXd& k) {
  derivative(system, n_, t, x, k);
  ++evaluations_;
}

double DormandPrince54::error_norm(const Eigen::VectorXd& x0, const Eigen::VectorXd& x1) const {
  double sum = 0.0;
  for (Eigen::Index i = 0; i < x0.size(); ++i) {
    const double sc = s_.atol + s_.rtol * std::max(std::abs(x0[i]), std::abs(x1[i]));
    const double r = err_[i] / sc;
    sum += r * r;
  }
  return std::sqrt(sum / static_cast<double>(x0.size()));
}

// Initial step of Hairer, Nørsett & Wanner §II.4 (their HINIT), with k1_ = f(t, x).
double DormandPrince54::initial_step(SecondOrderSystem& system, double t, const Eigen::VectorXd& x,
                                     double span) {
  const Eigen::Index m = x.size();
  double dnf = 0.0, dny = 0.0;
  for (Eigen::Index i = 0; i < m; ++i) {
    const double sc = s_.atol + s_.rtol * std::abs(x[i]);
    dnf += (k1_[i] / sc) * (k1_[i] / sc);
    dny += (x[i] / sc) * (x[i] / sc);
  }
  dnf /= m;
  dny /= m;
  const double hmax = std::min(s_.max_step, span);
  double h = (dnf <= 1e-10 || dny <= 1e-10) ? 1e-6 : 0.01 * std::sqrt(dny / dnf);
  h = std::min(h, hmax);
  xs_ = x + h * k1_;
  evaluate(system, t + h, xs_, k2_);
  double der2 = 0.0;
  for (Eigen::Index i = 0; i < m; ++i) {
    const double sc = s_.atol + s_.rtol * std::abs(x[i]);
    const double d = (k2_[i] - k1_[i]) / sc;
    der2 += d * d;
  }
  der2 = std::sqrt(der2 / m) / h;
  const double der12 = std::max(der2, std::sqrt(dnf));
  const double h1 = der12 <= 1e-15 ? std::max(1e-6, h * 1e-3) : std::pow(0.01 / der12, 0.2);
  return std::min({100.0 * h, h1, hmax});
}

void DormandPrince54::advance(SecondOrderSystem& system, double& t, double t_target,
                              Eigen::Ref<Eigen::VectorXd> x, bool target_is_breakpoint) {
  using namespace dp;
  if (!(t_target > t)) return;
  if (t_target - t <= 1e-14 * std::max(1.0, std::abs(t))) {  // t's rounding: see below
    t = t_target;
    if (target_is_breakpoint) have_k1_ = false;
    return;
  }
  x0_ = x;
  if (!have_k1_) {
    evaluate(system, t, x0_, k1_);
    have_k1_ = true;
  }
  if (h_ <= 0.0) h_ = initial_step(system, t, x0_, t_target - t);

  const double expo = 0.2 - 0.75 * s_.beta;
  while (t < t_target) {
    if (accepted_ + rejected_ >= s_.max_steps)
      throw std::runtime_error("dopri5: more than max_steps = " + std::to_string(s_.max_steps) +
                               " steps before t = " + detail::format_value(t_target) +
                               " s; loosen rtol/atol or use a fixed-step method");
    // A remainder of the order of t's rounding is the target itself: a step
    // that short is below the underflow limit (a run at rtol 1e-12 ended a
    // step 11 ulps before its breakpoint at t = 1 s and stopped there).
    const double rounding = 1e-14 * std::max(1.0, std::abs(t));
    if (t_target - t <= rounding) {
      t = t_target;
      break;
    }
    double h = std::min(h_, s_.max_step);
    // Clip onto the target; a remainder below 1% of h, or of the order of
    // t's rounding, would waste a step.
    bool last = t + 1.01 * h >= t_target || t_target - (t + h) <= rounding;
    // A step just rejected is not stretched back onto the target over a remainder of t's rounding:
    // with a jump at the target the inputs did not report, the stretched step failed the same way
    // for ever (a span between one and two roundings). Half the span instead; the controller shrinks
    // it from there, and the underflow check below ends a span that cannot be crossed. (After a
    // rejection the first condition alone never recurs: the controller shrinks h by at least 1/0.9.)
    if (last && last_rejected_ && t + 1.01 * h < t_target) {
      last = false;
      h = 0.5 * (t_target - t);
    }
    if (last) h = t_target - t;
    if (!(h > rounding))
      throw std::domain_error("dopri5: step size underflow (h = " + detail::format_value(h) + " s) at t = " +
                              detail::format_value(t) +
                              " s; the equations are too stiff or the state diverged — loosen rtol/atol "
                              "or check the torques");
    const double t_end_stage = (last && target_is_breakpoint) ? std::nextafter(t_target, t) : t + h;

    xs_ = x0_ + h * (a21 * k1_);
    evaluate(system, t + c2 * h, xs_, k2_);
    xs_ = x0_ + h * (a31 * k1_ + a32 * k2_);
    evaluate(system, t + c3 * h, xs_, k3_);
    xs_ = x0_ + h * (a41 * k1_ + a42 * k2_ + a43 * k3_);
    evaluate(system, t + c4 * h, xs_, k4_);
    xs_ = x0_ + h * (a51 * k1_ + a52 * k2_ + a53 * k3_ + a54 * k4_);
    evaluate(system, t + c5 * h, xs_, k5_);
    xs_ = x0_ + h * (a61 * k1_ + a62 * k2_ + a63 * k3_ + a64 * k4_ + a65 * k5_);
    evaluate(system, t_end_stage, xs_, k6_);
    x1_ = x0_ + h * (a71 * k1_ + a73 * k3_ + a74 * k4_ + a75 * k5_ + a76 * k6_);
    evaluate(system, t_end_stage, x1_, k7_);
    err_ = h * (e1 * k1_ + e3 * k3_ + e4 * k4_ + e5 * k5_ + e6 * k6_ + e7 * k7_);
    double err = error_norm(x0_, x1_);
    if (!std::isfinite(err) || !x1_.allFinite()) err = std::numeric_limits<double>::infinity();

    // Controller of Hairer's DOPRI5: h_new = h / fac, fac = err^expo / err_old^β / safety.
    const double fac11 = std::isfinite(err) ? std::pow(err, expo) : 1e300;
    if (err <= 1.0) {
      double fac = fac11 / std::pow(previous_error_, s_.beta) / s_.safety;
      fac = std::clamp(fac, 1.0 / s_.max_factor, 1.0 / s_.min_factor);
      double h_new = h / fac;
      if (last_rejected_) h_new = std::min(h_new, h);
      previous_error_ = std::max(err, 1e-4);
      last_rejected_ = false;
      ++accepted_;
      t = last ? t_target : t + h;
      x0_ = x1_;
      k1_.swap(k7_);  // FSAL: f(t + h, x1)
      // A step clipped onto the target says nothing against the step
      // proposed before it: keep the larger of the two.
      h_ = last ? std::max(h_, h_new) : h_new;
      if (s_.poll && s_.poll_interval > 0 && accepted_ % s_.poll_interval == 0) s_.poll();
    } else {
      h_ = h / std::min(1.0 / s_.min_factor, fac11 / s_.safety);
      last_rejected_ = true;
      ++rejected_;
    }
  }
  x = x0_;
  // After a breakpoint k1 must be re-evaluated with the inputs' right limit.
  if (target_is_breakpoint) have_k1_ = false;
}

}  // namespace flexarm
