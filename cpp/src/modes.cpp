// Mode solver of docs/theory.md §5. See modes.hpp for the method.
#include "flexarm/modes.hpp"

#include <Eigen/SVD>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "flexarm/validation.hpp"

namespace flexarm {
namespace {

constexpr double pi = 3.14159265358979323846;

// The products of trigonometric and hyperbolic functions in the frequency
// equation, each divided by cosh(x):
//   d = (1 − cos x cosh x)/cosh x, f1 = (sin x cosh x + cos x sinh x)/cosh x,
//   f2 = (sin x cosh x − cos x sinh x)/cosh x, f3 = sin x sinh x / cosh x,
//   e = 1/cosh x.
// Below x = 1 they come from their Taylor series, which avoids the
// cancellation of 1 − cos x cosh x ≈ x⁴/6 near zero.
struct Scaled {
  double d, f1, f2, f3, e;
};

Scaled scaled_products(double x) {
  Scaled s{};
  if (x < 1.0) {
    // cos x cosh x = Σ (−4)^k x^{4k}/(4k)!, sin x sinh x = Σ (−1)^k 2^{2k+1} x^{4k+2}/(4k+2)!
    double D = 0.0, F1 = 0.0, F2 = 0.0, F3 = 0.0;
    // term_n = x^n / n!, built incrementally.
    double term = 1.0;  // x^0/0!
    std::array<double, 40> t{};
    t[0] = 1.0;
    for (int n = 1; n < 40; ++n) {
      term *= x / n;
      t[n] = term;
    }
    double sign4 = 1.0;  // (−4)^k
    double sign2 = 1.0;  // (−1)^k 2^{2k+1} / 2
    for (int k = 0; 4 * k + 2 < 40; ++k) {
      if (k >= 1) {
        D -= sign4 * t[4 * k];
        F2 -= sign4 * t[4 * k - 1];
      }
      F3 += 2.0 * sign2 * t[4 * k + 2];
      F1 += 2.0 * sign2 * t[4 * k + 1];
      sign4 *= -4.0;
      sign2 *= -4.0;
    }
    double ch = std::cosh(x);
    s.d = D / ch;
    s.f1 = F1 / ch;
    s.f2 = F2 / ch;
    s.f3 = F3 / ch;
    s.e = 1.0 / ch;
  } else {
    double c = std::cos(x), sn = std::sin(x), t = std::tanh(x);
    double em = std::exp(-x);
    double e = 2.0 * em / (1.0 + em * em);
    s.d = e - c;
    s.f1 = sn + c * t;
    s.f2 = sn - c * t;
    s.f3 = sn * t;
    s.e = e;
  }
  return s;
}

double equation_from(const Scaled& s, double x, double mu, double eta) {
  double x3 = x * x * x;
  return 2.0 * s.e - s.d - mu * x * s.f2 - eta * x3 * s.f1 + mu * eta * x3 * x * s.d;
}

// Size of the terms of the scaled equation, used to make it O(1) for Brent.
double equation_scale(double x, double mu, double eta) {
  double x3 = x * x * x;
  return 1.0 + mu * x + eta * x3 + mu * eta * x3 * x;
}

void check_ratios(double mu, double eta) {
  require_non_negative("mass_ratio", mu);
  require_non_negative("inertia_ratio", eta);
}

// Brent's method (Brent 1973, "Algorithms for minimization without
// derivatives", ch. 4) on [a, b] with f(a) f(b) <= 0.
template <class F>
double brent(F&& f, double a, double b, double fa, double fb) {
  if (fa == 0.0) return a;
  if (fb == 0.0) return b;
  double c = a, fc = fa, d = b - a, e = d;
  const double eps = std::numeric_limits<double>::epsilon();
  for (int iter = 0; iter < 200; ++iter) {
    if ((fb > 0) == (fc > 0)) {
      c = a;
      fc = fa;
      d = e = b - a;
    }
    if (std::fabs(fc) < std::fabs(fb)) {
      a = b; b = c; c = a;
      fa = fb; fb = fc; fc = fa;
    }
    double tol = 2.0 * eps * std::fabs(b) + 1e-300;
    double m = 0.5 * (c - b);
    if (std::fabs(m) <= tol || fb == 0.0) return b;
    if (std::fabs(e) >= tol && std::fabs(fa) > std::fabs(fb)) {
      double s = fb / fa, p, q;
      if (a == c) {
        p = 2.0 * m * s;
        q = 1.0 - s;
      } else {
        double qq = fa / fc, r = fb / fc;
        p = s * (2.0 * m * qq * (qq - r) - (b - a) * (r - 1.0));
        q = (qq - 1.0) * (r - 1.0) * (s - 1.0);
      }
      if (p > 0) q = -q; else p = -p;
      if (2.0 * p < std::fmin(3.0 * m * q - std::fabs(tol * q), std::fabs(e * q))) {
        e = d;
        d = p / q;
      } else {
        d = m;
        e = m;
      }
    } else {
      d = m;
      e = m;
    }
    a = b;
    fa = fb;
    b += (std::fabs(d) > tol) ? d : (m > 0 ? tol : -tol);
    fb = f(b);
  }
  return b;
}

// Gauss–Legendre rule of order n on [-1, 1] by Newton iteration on P_n.
struct GaussRule {
  static constexpr int n = 20;
  std::array<double, n> x{}, w{};
  GaussRule() {
    for (int i = 0; i < (n + 1) / 2; ++i) {
      double z = std::cos(pi * (i + 0.75) / (n + 0.5)), pp = 0.0;
      for (int it = 0; it < 100; ++it) {
        double p1 = 1.0, p2 = 0.0;
        for (int j = 1; j <= n; ++j) {
          double p3 = p2;
          p2 = p1;
          p1 = ((2.0 * j - 1.0) * z * p2 - (j - 1.0) * p3) / j;
        }
        pp = n * (z * p1 - p2) / (z * z - 1.0);
        double z1 = z;
        z = z1 - p1 / pp;
        if (std::fabs(z - z1) < 1e-16) break;
      }
      x[i] = -z;
      x[n - 1 - i] = z;
      w[i] = w[n - 1 - i] = 2.0 / ((1.0 - z * z) * pp * pp);
    }
  }
};

const GaussRule& gauss_rule() {
  static const GaussRule rule;
  return rule;
}

// Derivative `n` (in u = βx) of the basis (cos u, sin u, e^{−u}, e^{u−λ}).
inline Eigen::Vector4d basis(double u, double lambda, int n) {
  double c = std::cos(u), s = std::sin(u);
  double em = std::exp(-u), ep = std::exp(u - lambda);
  switch (n & 3) {
    case 0: return {c, s, em, ep};
    case 1: return {-s, c, -em, ep};
    case 2: return {-c, -s, em, ep};
    default: return {s, -c, -em, ep};
  }
}

}  // namespace

double frequency_equation(double lambda, double mass_ratio, double inertia_ratio) {
  require_non_negative("lambda", lambda);
  check_ratios(mass_ratio, inertia_ratio);
  return equation_from(scaled_products(lambda), lambda, mass_ratio, inertia_ratio);
}

int count_roots_below(double x, double mu, double eta) {
  require_non_negative("lambda", x);
  check_ratios(mu, eta);
  if (x == 0.0) return 0;
  Scaled s = scaled_products(x);
  // Clamped–clamped roots (cos x cosh x = 1) below x: one in each interval
  // (kπ, (k+1)π), k >= 1; past it, cos x − sech x = −d has the sign opposite
  // to cos(kπ) = (−1)^k.
  int k = static_cast<int>(std::floor(x / pi));
  int j0 = 0;
  if (k >= 1) {
    double fcc = -s.d;
    double start_sign = (k % 2 == 0) ? 1.0 : -1.0;
    j0 = (k - 1) + ((fcc * start_sign <= 0.0) ? 1 : 0);
  }
  // Tip dynamic stiffness (dimensionless, congruent to the physical one):
  //   [x³f1/d − μx⁴, −x²f3/d; −x²f3/d, x f2/d − ηx⁴], det = x⁴ f / d.
  double x2 = x * x, x4 = x2 * x2;
  double a11 = x2 * x * s.f1 / s.d - mu * x4;
  double a22 = x * s.f2 / s.d - eta * x4;
  double det_sign = equation_from(s, x, mu, eta) / s.d;
  int negative;
  if (det_sign < 0.0)
    negative = 1;
  else if (det_sign > 0.0)
    negative = (a11 + a22 < 0.0) ? 2 : 0;
  else
    negative = (a11 + a22 < 0.0) ? 1 : 0;
  return j0 + negative;
}

Eigen::VectorXd frequency_roots(int count, double mu, double eta) {
  require_count("count", count, 0, 1000);
  check_ratios(mu, eta);
  Eigen::VectorXd roots(count);
  auto f = [&](double x) { return equation_from(scaled_products(x), x, mu, eta) / equation_scale(x, mu, eta); };
  double a = 0.0;  // count_roots_below(a) == k (number of roots already found)
  for (int k = 0; k < count; ++k) {
    // Adding tip mass or inertia only lowers the roots (Rayleigh), so the
    // clamped–free root (k + 1/2)π + O(e^{−kπ}) bounds root k from above.
    double b = (k + 0.5) * pi + 0.5;
    while (count_roots_below(b, mu, eta) < k + 1) b += pi;
    int iterations = 0;
    while (count_roots_below(b, mu, eta) != k + 1) {
      double mid = 0.5 * (a + b);
      if (count_roots_below(mid, mu, eta) <= k)
        a = mid;
      else
        b = mid;
      if (++iterations > 2000)
        throw std::domain_error("frequency_roots: could not isolate root " + std::to_string(k + 1) +
                                " for mass_ratio = " + detail::format_value(mu) +
                                ", inertia_ratio = " + detail::format_value(eta) +
                                " (tip mass / link mass and tip inertia / (link mass l²) that far from 1 leave "
                                "the roots beyond double precision; check the link's length, ρ and tip loads)");
    }
    double lo = (a > 0.0) ? a : std::fmin(1e-3, 0.5 * b);
    double flo = f(lo), fb = f(b);
    if (a == 0.0) {
      // No root lies in (0, b) below the first one; the scaled equation is
      // positive at 0 (value 2) so any small lo works.
      while (flo * fb > 0.0 && lo > 1e-12) {
        lo *= 0.5;
        flo = f(lo);
      }
    }
    roots[k] = brent(f, lo, b, flo, fb);
    a = b;
  }
  return roots;
}

// Long by design: the steps of docs/theory.md §5 and §8 in order (roots, boundary
// null vectors, quadrature, normalisation, shortening integrals), each a
// commented block over the same quadrature nodes and shape values.
LinkModes::LinkModes(const Link& link, double tip_mass, double tip_inertia, bool with_shortening) {
  link.validate("link");
  require_non_negative("tip_mass", tip_mass);
  require_non_negative("tip_inertia", tip_inertia);
  length_ = link.length;
  rho_ = link.mass_per_length;
  ei_ = link.flexural_rigidity;
  tip_mass_ = tip_mass;
  tip_inertia_ = tip_inertia;
  const int m = link.modes;
  const double l = length_;
  const double mu = tip_mass / (rho_ * l), eta = tip_inertia / (rho_ * l * l * l);
  lambda_ = frequency_roots(m, mu, eta);
  beta_ = lambda_ / l;
  omega_ = lambda_.array().square() * std::sqrt(ei_ / (rho_ * l * l * l * l));
  coefficients_.resize(4, m);

  // Null vector of the 4×4 boundary system (rows scaled to O(1)).
  for (int j = 0; j < m; ++j) {
    const double x = lambda_[j], E = std::exp(-x), C = std::cos(x), S = std::sin(x);
    const double ht = eta * x * x * x, mt = mu * x;
    Eigen::Matrix4d A;
    A.row(0) << 1.0, 0.0, 1.0, E;
    A.row(1) << 0.0, 1.0, -1.0, E;
    A.row(2) << -C + ht * S, -S - ht * C, E + ht * E, 1.0 - ht;
    A.row(3) << S + mt * C, -C + mt * S, -E + mt * E, 1.0 + mt;
    A.row(2) /= 1.0 + ht;
    A.row(3) /= 1.0 + mt;
    Eigen::JacobiSVD<Eigen::Matrix4d> svd(A, Eigen::ComputeFullV);
    coefficients_.col(j) = svd.matrixV().col(3);
  }

  // Composite Gauss–Legendre quadrature on [0, l]: panels of at most 2 in
  // u = βx for the highest mode, 20 points each — exact to round-off for these
  // entire functions and their products.
  const GaussRule& g = gauss_rule();
  const double lambda_max = (m > 0) ? lambda_[m - 1] : 1.0;
  const int panels = std::max(2, static_cast<int>(std::ceil(lambda_max / 2.0)));
  const int q = panels * GaussRule::n;
  Eigen::VectorXd xq(q), wq(q);
  const double h = l / panels;
  for (int p = 0; p < panels; ++p)
    for (int i = 0; i < GaussRule::n; ++i) {
      xq[p * GaussRule::n + i] = h * (p + 0.5 * (g.x[i] + 1.0));
      wq[p * GaussRule::n + i] = 0.5 * h * g.w[i];
    }

  // Normalise: unit modal mass with the tip body, φ(l) > 0 (docs/theory.md §5).
  for (int j = 0; j < m; ++j) {
    double mass = 0.0;
    for (int k = 0; k < q; ++k) {
      double v = shape(j, xq[k], 0);
      mass += wq[k] * rho_ * v * v;
    }
    double tv = shape(j, l, 0), ts = shape(j, l, 1);
    mass += tip_mass_ * tv * tv + tip_inertia_ * ts * ts;
    double sign = (tv != 0.0) ? (tv > 0 ? 1.0 : -1.0) : (ts >= 0 ? 1.0 : -1.0);
    coefficients_.col(j) *= sign / std::sqrt(mass);
  }

  Eigen::MatrixXd phi = shapes(xq, 0), phi2 = shapes(xq, 2);
  mass_integral_ = rho_ * (phi * wq);
  first_moment_ = rho_ * (phi * (wq.array() * xq.array()).matrix());
  beam_mass_ = rho_ * phi * wq.asDiagonal() * phi.transpose();
  beam_stiffness_ = ei_ * phi2 * wq.asDiagonal() * phi2.transpose();
  tip_value_.resize(m);
  tip_slope_.resize(m);
  for (int j = 0; j < m; ++j) {
    tip_value_[j] = shape(j, l, 0);
    tip_slope_[j] = shape(j, l, 1);
  }

  // Shortening H(x) = ∫_0^x φ'φ'ᵀ at the panel edges, always (cheap: it serves
  // shortening_matrix at any x); the modal integrals of docs/theory.md §8 on request.
  panels_ = panels;
  panel_H_.assign(panels + 1, Eigen::MatrixXd::Zero(m, m));
  for (int p = 0; p < panels; ++p) {
    panel_H_[p + 1] = panel_H_[p];
    add_shortening(p * h, (p + 1) * h, panel_H_[p + 1]);
  }
  tip_H_ = panel_H_[panels];
  const int P = m * (m + 1) / 2;
  pair_j_.resize(P);
  pair_k_.resize(P);
  pair_index_.resize(m, m);
  for (int j = 0, p = 0; j < m; ++j)
    for (int k = j; k < m; ++k, ++p) {
      pair_j_[p] = j;
      pair_k_[p] = k;
      pair_index_(j, k) = pair_index_(k, j) = p;
    }
  if (!with_shortening) return;
  has_shortening_ = true;
  // H at every quadrature node: from its panel's left edge by a Gauss rule on [edge, x].
  Eigen::MatrixXd packed(P, q);  // packed H_jk(x_q), j <= k
  H_mass_ = Eigen::MatrixXd::Zero(m, m);
  H_first_ = Eigen::MatrixXd::Zero(m, m);
  H_coupling_ = Eigen::MatrixXd::Zero(m, m * m);
  Eigen::MatrixXd Hx(m, m);
  for (int node = 0; node < q; ++node) {
    const int p = node / GaussRule::n;
    Hx = panel_H_[p];
    add_shortening(p * h, xq[node], Hx);
    const double w = rho_ * wq[node];
    H_mass_ += w * Hx;
    H_first_ += (w * xq[node]) * Hx;
    for (int r = 0; r < m; ++r)
      H_coupling_.row(r) += (w * phi(r, node)) * Eigen::Map<const Eigen::RowVectorXd>(Hx.data(), m * m);
    for (int pp = 0; pp < P; ++pp) packed(pp, node) = Hx(pair_j_[pp], pair_k_[pp]);
  }
  H_inertia_ = packed * (rho_ * wq).asDiagonal() * packed.transpose();
  factor_shortening(packed, wq, phi);
}

void LinkModes::add_shortening(double a, double b, Eigen::MatrixXd& H) const {
  const GaussRule& g = gauss_rule();
  const int m = count();
  Eigen::VectorXd slope(m);
  for (int i = 0; i < GaussRule::n; ++i) {
    const double x = a + 0.5 * (b - a) * (g.x[i] + 1.0);
    shapes_at(x, 1, slope);
    H.noalias() += (0.5 * (b - a) * g.w[i]) * slope * slope.transpose();
  }
}

Eigen::MatrixXd LinkModes::shortening_matrix(double x) const {
  require_finite("x", x);
  if (x < -1e-12 * length_ || x > length_ * (1.0 + 1e-12))
    invalid("x", detail::format_value(x), "a distance along the link from 0 to its length " +
                                              detail::format_value(length_));
  x = std::min(std::max(x, 0.0), length_);
  const double h = length_ / panels_;
  const int p = std::min(panels_ - 1, static_cast<int>(std::floor(x / h)));
  Eigen::MatrixXd H = panel_H_[p];
  add_shortening(p * h, x, H);
  return H;
}

double LinkModes::shortening_inertia(int j, int k, int r, int s) const {
  return H_inertia_(pair_index_(j, k), pair_index_(r, s));
}

Eigen::VectorXd LinkModes::frequency_hz() const { return omega_ / (2.0 * pi); }

double LinkModes::shape(int j, double x, int derivative) const {
  if (j < 0 || j >= count()) invalid("mode", std::to_string(j), "0 <= mode < " + std::to_string(count()));
  require_count("derivative", derivative, 0, 3);
  // Inside the link only: beyond it the hyperbolic terms extrapolate (3e18 at 80 link lengths).
  if (!(x >= -1e-12 * length_ && x <= length_ * (1.0 + 1e-12)))  // NaN too
    invalid("x", detail::format_value(x),
            "a distance along the link from 0 to its length " + detail::format_value(length_));
  const double b = beta_[j];
  return std::pow(b, derivative) * coefficients_.col(j).dot(basis(b * x, lambda_[j], derivative));
}

void LinkModes::shapes_at(double x, int derivative, Eigen::Ref<Eigen::VectorXd> out) const {
  for (int j = 0; j < count(); ++j) {
    const double b = beta_[j];
    double scale = 1.0;
    for (int n = 0; n < derivative; ++n) scale *= b;
    out[j] = scale * coefficients_.col(j).dot(basis(b * x, lambda_[j], derivative));
  }
}

Eigen::MatrixXd LinkModes::shapes(const Eigen::Ref<const Eigen::VectorXd>& x, int derivative) const {
  require_count("derivative", derivative, 0, 3);
  Eigen::MatrixXd out(count(), x.size());
  for (Eigen::Index k = 0; k < x.size(); ++k) {
    require_finite("x[" + std::to_string(k) + "]", x[k]);
    shapes_at(x[k], derivative, out.col(k));
  }
  return out;
}

Eigen::Vector2d LinkModes::tip_condition_residual(int j) const {
  const double l = length_, w2 = omega_[j] * omega_[j], b = beta_[j];
  const double p0 = shape(j, l, 0), p1 = shape(j, l, 1), p2 = shape(j, l, 2), p3 = shape(j, l, 3);
  // Size of the terms that make up the second and third derivatives at l in the bounded basis.
  const double terms = coefficients_.col(j).cwiseAbs().sum();
  const double m1 = ei_ * p2, m2 = w2 * tip_inertia_ * p1;
  const double s1 = ei_ * p3, s2 = w2 * tip_mass_ * p0;
  // Backward error: each residual over the magnitudes of the basis terms that
  // make up the condition, (EI β² + ω² J_L β) Σ|coef| and (EI β³ + ω² M_L) Σ|coef|.
  return {std::fabs(m1 - m2) / ((ei_ * b * b + w2 * tip_inertia_ * b) * terms),
          std::fabs(s1 + s2) / ((ei_ * b * b * b + w2 * tip_mass_) * terms)};
}

}  // namespace flexarm
