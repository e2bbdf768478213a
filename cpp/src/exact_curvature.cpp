// Exact curvature (docs/theory.md §19); see exact_curvature.hpp.
#include "flexarm/exact_curvature.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>

#include "exact_curvature.hpp"

namespace flexarm {
namespace {

constexpr double pi = 3.14159265358979323846;

// Gauss–Legendre nodes and weights on [−1, 1] by Newton on P_n.
struct Rule {
  std::array<double, kCurvaturePointsPerPanel> x{}, w{};
  Rule() {
    constexpr int n = kCurvaturePointsPerPanel;
    for (int i = 0; i < (n + 1) / 2; ++i) {
      double z = std::cos(pi * (i + 0.75) / (n + 0.5)), pp = 1.0;
      for (int it = 0; it < 100; ++it) {
        double p1 = 1.0, p2 = 0.0;
        for (int j = 1; j <= n; ++j) {
          const double p3 = p2;
          p2 = p1;
          p1 = ((2.0 * j - 1.0) * z * p2 - (j - 1.0) * p3) / j;
        }
        pp = n * (z * p1 - p2) / (z * z - 1.0);
        const double z1 = z;
        z = z1 - p1 / pp;
        if (std::abs(z - z1) < 1e-16) break;
      }
      x[i] = -z;
      x[n - 1 - i] = z;
      w[i] = w[n - 1 - i] = 2.0 / ((1.0 - z * z) * pp * pp);
    }
  }
};

const Rule& rule() {
  static const Rule r;
  return r;
}

}  // namespace

namespace {
std::string slope_message(int link, double slope, double x) {
  std::ostringstream s;
  s.precision(6);
  s << "link " << link << ": the slope w'(x) = " << slope << " at x = " << x
    << " m reaches |w'| >= 1, where the exact geometry (geometry = 'exact') is undefined; the state is "
       "outside the model (too large a deflection): check the initial state or the loads, or use a smaller dt";
  return s.str();
}
}  // namespace

SlopeError::SlopeError(int link, double slope, double x)
    : std::domain_error(slope_message(link, slope, x)), link_(link), slope_(slope), x_(x) {}

CurvatureQuadrature::CurvatureQuadrature(const LinkModes& lm) {
  const int m = lm.count();
  const Rule& g = rule();
  const double l = lm.length();
  const double lambda_max = m > 0 ? lm.lambda()[m - 1] : 1.0;
  const int panels = std::max(2, static_cast<int>(std::ceil(lambda_max / 2.0)));
  const int n = kCurvaturePointsPerPanel, Q = m > 0 ? panels * n : 0;
  nodes_.resize(Q);
  weights_.resize(Q);
  slope_.resize(Q, m);
  curv_.resize(Q, m);
  const double h = l / panels;
  Eigen::VectorXd v(m);
  for (int p = 0; p < panels && m > 0; ++p)
    for (int i = 0; i < n; ++i) {
      const int q = p * n + i;
      nodes_[q] = h * (p + 0.5 * (g.x[i] + 1.0));
      weights_[q] = lm.flexural_rigidity() * 0.5 * h * g.w[i];
      lm.shapes_at(nodes_[q], 1, v);
      slope_.row(q) = v.transpose();
      lm.shapes_at(nodes_[q], 2, v);
      curv_.row(q) = v.transpose();
    }
}

double CurvatureQuadrature::max_abs_slope(const Eigen::Ref<const Eigen::VectorXd>& delta) const {
  if (points() == 0) return 0.0;
  return (slope_ * delta).cwiseAbs().maxCoeff();
}

double CurvatureQuadrature::correction_energy(const Eigen::Ref<const Eigen::VectorXd>& delta, int link) const {
  double e = 0.0;
  for (int q = 0; q < points(); ++q) {
    const double b = slope_.row(q).dot(delta), a = curv_.row(q).dot(delta);
    if (!(std::abs(b) < 1.0)) throw SlopeError(link, b, nodes_[q]);
    e += 0.5 * weights_[q] * a * a * b * b / (1.0 - b * b);
  }
  return e;
}

void CurvatureQuadrature::add_correction_force(const Eigen::Ref<const Eigen::VectorXd>& delta, int link,
                                               Eigen::Ref<Eigen::VectorXd> out) const {
  detail::add_curvature_force(*this, link, delta.data(), out.data());
}

// ∂²U_c/∂δ² = Σ W [(g − 1) φ''φ''ᵀ + 2ab g² (φ''φ'ᵀ + φ'φ''ᵀ) + a² (g² + 4b²g³) φ'φ'ᵀ].
void CurvatureQuadrature::add_correction_hessian(const Eigen::Ref<const Eigen::VectorXd>& delta, int link,
                                                 Eigen::Ref<Eigen::MatrixXd> out) const {
  const int m = modes();
  for (int q = 0; q < points(); ++q) {
    const double b = slope_.row(q).dot(delta), a = curv_.row(q).dot(delta);
    if (!(std::abs(b) < 1.0)) throw SlopeError(link, b, nodes_[q]);
    const double gg = 1.0 / (1.0 - b * b), w = weights_[q];
    const double c22 = w * (gg - 1.0), c12 = w * 2.0 * a * b * gg * gg, c11 = w * a * a * (gg * gg + 4.0 * b * b * gg * gg * gg);
    for (int j = 0; j < m; ++j) {
      const double p1j = slope_(q, j), p2j = curv_(q, j);
      for (int k = 0; k < m; ++k) {
        const double p1k = slope_(q, k), p2k = curv_(q, k);
        out(j, k) += c22 * p2j * p2k + c12 * (p2j * p1k + p1j * p2k) + c11 * p1j * p1k;
      }
    }
  }
}

}  // namespace flexarm
