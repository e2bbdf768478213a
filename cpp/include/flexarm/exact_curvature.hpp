// The bending energy of the exact curvature (docs/theory.md §19):
//   U_b = ½ ∫_0^l EI w''² / (1 − w'²) dx,   κ = w''/√(1 − w'²),
// written as U_b = ½ δᵀKδ + U_c with the correction
//   U_c = ½ ∫_0^l EI w''² w'² / (1 − w'²) dx
// so that at δ = 0 the stiffness is exactly the modal K = diag(ω²) and the
// quadrature error enters only the correction (of fourth order in δ).
//
// Quadrature: composite Gauss–Legendre on the link, max(2, ⌈λ_max/2⌉) equal
// panels (λ_max = β l of the highest mode) of kCurvaturePointsPerPanel
// points. Measured against a rule with four times the panels and 40 points
// each, for 1–12 modes and random deflections: the error in U_c is below
// 1e-16 of U_b at max |w'| = 0.3 and below 5e-14 at max |w'| = 0.5; it grows
// as |w'| approaches 1, where the integrand has a pole (docs/theory.md §19).
#pragma once

#include <Eigen/Core>
#include <stdexcept>
#include <string>

#include "flexarm/modes.hpp"

namespace flexarm {

constexpr int kCurvaturePointsPerPanel = 16;

// Thrown when |w'(x)| >= 1 at a quadrature point of a link (the exact
// geometry is undefined there): names the link, the slope and where.
class SlopeError : public std::domain_error {
 public:
  SlopeError(int link, double slope, double x);
  int link() const { return link_; }
  double slope() const { return slope_; }
  double position() const { return x_; }

 private:
  int link_;
  double slope_, x_;
};

// The quadrature of one link's curvature correction: nodes, EI-weighted
// weights and the mode slopes and curvatures at the nodes.
class CurvatureQuadrature {
 public:
  CurvatureQuadrature() = default;
  explicit CurvatureQuadrature(const LinkModes& lm);
  int points() const { return static_cast<int>(nodes_.size()); }
  int modes() const { return static_cast<int>(slope_.cols()); }
  const Eigen::VectorXd& nodes() const { return nodes_; }      // x_q [m]
  const Eigen::VectorXd& weights() const { return weights_; }  // EI × Gauss weight
  // Row q: φ_j'(x_q) and φ_j''(x_q) for every mode j (points × modes, row-major).
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>& slopes() const { return slope_; }
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>& curvatures() const { return curv_; }

  // U_c at the modal coordinates delta (checks |w'| < 1; link: for the message).
  double correction_energy(const Eigen::Ref<const Eigen::VectorXd>& delta, int link) const;
  // out += ∂U_c/∂δ.
  void add_correction_force(const Eigen::Ref<const Eigen::VectorXd>& delta, int link,
                            Eigen::Ref<Eigen::VectorXd> out) const;
  // The same without allocation, vectorised over the nodes: scratch holds at
  // least 4 × points() entries.
  void add_correction_force(const Eigen::Ref<const Eigen::VectorXd>& delta, int link, Eigen::Ref<Eigen::VectorXd> out,
                            Eigen::Ref<Eigen::VectorXd> scratch) const;
  // out += ∂²U_c/∂δ² (m × m).
  void add_correction_hessian(const Eigen::Ref<const Eigen::VectorXd>& delta, int link,
                              Eigen::Ref<Eigen::MatrixXd> out) const;
  // Largest |w'(x_q)| over the nodes.
  double max_abs_slope(const Eigen::Ref<const Eigen::VectorXd>& delta) const;
  // Throws SlopeError when |w'| >= 1 between the nodes: where the nodes' largest
  // |w'| (node_max) is at least dense_check_slope, w' at the points of a grid of
  // spacing l/(8 λ_max) (its peaks to 0.2 %), delta the m modal coordinates.
  void check_between_nodes(const double* delta, int link, double node_max) const;
  static constexpr double dense_check_slope = 0.5;

 private:
  Eigen::VectorXd nodes_, weights_;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> slope_, curv_;
  Eigen::MatrixXd slope_cols_, curv_cols_;  // the same, column-major (node-contiguous)
  Eigen::VectorXd dense_x_;                 // the grid of check_between_nodes [m]
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> dense_slope_;  // φ_j' there
};

}  // namespace flexarm
