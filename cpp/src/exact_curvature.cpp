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
  slope_cols_ = slope_;
  curv_cols_ = curv_;
  // The check grid: w' of the highest mode turns at about λ_max/l, so a spacing
  // of l/(8 λ_max) samples every peak of w' to within 1 − cos(1/16) (0.2 %).
  const int D = m > 0 ? std::max(64, static_cast<int>(std::ceil(8.0 * lambda_max))) + 1 : 0;
  dense_x_.resize(D);
  dense_slope_.resize(D, m);
  for (int r = 0; r < D; ++r) {
    dense_x_[r] = l * r / (D - 1);
    lm.shapes_at(dense_x_[r], 1, v);
    dense_slope_.row(r) = v.transpose();
  }
}

void CurvatureQuadrature::check_between_nodes(const double* delta, int link, double node_max) const {
  if (!(node_max >= dense_check_slope)) return;  // a NaN slope is the node checks' (they throw)
  const int m = modes();
  for (Eigen::Index r = 0; r < dense_slope_.rows(); ++r) {
    double b = 0.0;
    for (int j = 0; j < m; ++j) b += dense_slope_(r, j) * delta[j];
    if (!(std::abs(b) < 1.0)) throw SlopeError(link, b, dense_x_[r]);
  }
}

namespace {
// The force for m = Fixed modes in one pass over the nodes (column-major tables
// P1, P2 of Q rows, Q a multiple of 4): four nodes at a time in Eigen's
// fixed-size packets, each lane with its own accumulators (a plain loop's sums
// over the nodes are not vectorised without reassociation). Adds to out and
// returns max |b| over the nodes; a NaN slope makes the force NaN (the caller
// checks both).
using Lanes = Eigen::Array4d;
using LanesIn = Eigen::Map<const Lanes, Eigen::Unaligned>;
static_assert(kCurvaturePointsPerPanel % 4 == 0, "the node loop takes four nodes at a time");

template <int Fixed>
double curvature_force_fixed(const double* P1, const double* P2, const double* W, int Q, const double* d,
                             double* out) {
  Lanes acc[Fixed], bmax = Lanes::Zero();
  for (int j = 0; j < Fixed; ++j) acc[j].setZero();
  for (int q0 = 0; q0 < Q; q0 += 4) {
    Lanes b = LanesIn(P1 + q0) * d[0], a = LanesIn(P2 + q0) * d[0];
    for (int j = 1; j < Fixed; ++j) {
      b += LanesIn(P1 + j * Q + q0) * d[j];
      a += LanesIn(P2 + j * Q + q0) * d[j];
    }
    // g = 1/(1 − b²): c2 = W a (g − 1) = W a b² g, c1 = W a² b g².
    const Lanes bb = b.square(), g = (1.0 - bb).inverse(), wa = LanesIn(W + q0) * a;
    const Lanes c2 = wa * bb * g, c1 = wa * a * b * g.square();
    bmax = bmax.max(b.abs());
    for (int j = 0; j < Fixed; ++j) acc[j] += c2 * LanesIn(P2 + j * Q + q0) + c1 * LanesIn(P1 + j * Q + q0);
  }
  for (int j = 0; j < Fixed; ++j) out[j] += acc[j].sum();
  return bmax.maxCoeff();
}
}  // namespace

void CurvatureQuadrature::add_correction_force(const Eigen::Ref<const Eigen::VectorXd>& delta, int link,
                                               Eigen::Ref<Eigen::VectorXd> out,
                                               Eigen::Ref<Eigen::VectorXd> scratch) const {
  const int Q = points(), m = modes();
  if (Q == 0) return;
  auto b = scratch.segment(0, Q), a = scratch.segment(Q, Q), c1 = scratch.segment(2 * Q, Q),
       c2 = scratch.segment(3 * Q, Q);
  if (m <= 4) {
    // Compute first, check after: the out-of-range slopes are refused below,
    // before out is used (out is only added to once the check passed).
    Eigen::Vector4d force = Eigen::Vector4d::Zero();
    const double *P1 = slope_cols_.data(), *P2 = curv_cols_.data(), *W = weights_.data();
    double bmax;
    switch (m) {
      case 1: bmax = curvature_force_fixed<1>(P1, P2, W, Q, delta.data(), force.data()); break;
      case 2: bmax = curvature_force_fixed<2>(P1, P2, W, Q, delta.data(), force.data()); break;
      case 3: bmax = curvature_force_fixed<3>(P1, P2, W, Q, delta.data(), force.data()); break;
      default: bmax = curvature_force_fixed<4>(P1, P2, W, Q, delta.data(), force.data());
    }
    if (!(bmax < 1.0) || !force.allFinite()) {
      b.noalias() = slope_cols_ * delta;
      Eigen::Index worst = 0;  // the largest |b|, or the first NaN
      for (Eigen::Index q = 0; q < Q && !std::isnan(b[worst]); ++q)
        if (std::isnan(b[q]) || std::abs(b[q]) > std::abs(b[worst])) worst = q;
      throw SlopeError(link, b[worst], nodes_[worst]);
    }
    check_between_nodes(delta.data(), link, bmax);
    out += force.head(m);
    return;
  }
  b.noalias() = slope_cols_ * delta;
  a.noalias() = curv_cols_ * delta;
  Eigen::Index worst = 0;
  const double bmax = b.cwiseAbs().maxCoeff(&worst);
  if (!(bmax < 1.0)) throw SlopeError(link, b[worst], nodes_[worst]);
  check_between_nodes(delta.data(), link, bmax);
  // g = 1/(1 − b²): c2 = W a (g − 1) = W a b² g, c1 = W a² b g².
  c1.array() = 1.0 / (1.0 - b.array().square());
  c2.array() = weights_.array() * a.array() * b.array().square() * c1.array();
  c1.array() = weights_.array() * a.array().square() * b.array() * c1.array().square();  // coefficient-wise: no aliasing
  out.noalias() += curv_cols_.transpose() * c2;
  out.noalias() += slope_cols_.transpose() * c1;
}

double CurvatureQuadrature::max_abs_slope(const Eigen::Ref<const Eigen::VectorXd>& delta) const {
  if (points() == 0) return 0.0;
  return (slope_ * delta).cwiseAbs().maxCoeff();
}

double CurvatureQuadrature::correction_energy(const Eigen::Ref<const Eigen::VectorXd>& delta, int link) const {
  double e = 0.0, bmax = 0.0;
  for (int q = 0; q < points(); ++q) {
    const double b = slope_.row(q).dot(delta), a = curv_.row(q).dot(delta);
    if (!(std::abs(b) < 1.0)) throw SlopeError(link, b, nodes_[q]);
    bmax = std::max(bmax, std::abs(b));
    e += 0.5 * weights_[q] * a * a * b * b / (1.0 - b * b);
  }
  check_between_nodes(delta.data(), link, bmax);  // a Ref<const VectorXd>: contiguous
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
  check_between_nodes(delta.data(), link, max_abs_slope(delta));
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
