// Natural frequencies and mode shapes of one link: a beam clamped at x = 0
// carrying a tip mass M_L and tip rotary inertia J_L at x = l (docs/theory.md §5).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "flexarm/link.hpp"

namespace flexarm {

// Dimensionless frequency equation of docs/theory.md §5 divided by cosh(lambda), so
// that it stays finite for every lambda:
//   f(λ) = [1 + cos λ cosh λ − μλ(sin λ cosh λ − cos λ sinh λ)
//           − ηλ³(sin λ cosh λ + cos λ sinh λ) + μηλ⁴(1 − cos λ cosh λ)] / cosh λ
// with μ = M_L/(rho l), η = J_L/(rho l³).
double frequency_equation(double lambda, double mass_ratio, double inertia_ratio);

// Number of roots of the frequency equation strictly below lambda, exactly,
// by the Wittrick–Williams count: clamped–clamped beam eigenvalues below
// lambda plus the negative eigenvalues of the 2×2 tip dynamic stiffness.
int count_roots_below(double lambda, double mass_ratio, double inertia_ratio);

// The first `count` roots λ_1 < λ_2 < … of the frequency equation. Each root
// is isolated by bisection on count_roots_below (so none is skipped or found
// twice), then refined by Brent's method to full precision.
// count in [0, 1000]; mass_ratio, inertia_ratio finite and >= 0.
Eigen::VectorXd frequency_roots(int count, double mass_ratio = 0.0, double inertia_ratio = 0.0);

// The solved modes of one link with a given tip body.
//
// Shapes are stored in the bounded basis
//   φ_j(x) = a cos βx + b sin βx + c e^{−βx} + d e^{−β(l−x)}
// (equal to A(cos − cosh) + B(sin − sinh), without its cancellation), with
// (a, b, c, d) the null vector of the 4×4 boundary system and the
// normalisation of docs/theory.md §5:
//   ∫ rho φ_j φ_k dx + M_L φ_j(l) φ_k(l) + J_L φ_j'(l) φ_k'(l) = δ_jk, φ_j(l) > 0.
class LinkModes {
 public:
  LinkModes() = default;
  // with_shortening: also compute the integrals of the axial shortening that
  // geometric stiffening needs (docs/theory.md §8); an arm with stiffening on
  // asks for them.
  LinkModes(const Link& link, double tip_mass, double tip_inertia, bool with_shortening = false);

  int count() const { return static_cast<int>(lambda_.size()); }
  double length() const { return length_; }
  double mass_per_length() const { return rho_; }
  double flexural_rigidity() const { return ei_; }
  double tip_mass() const { return tip_mass_; }
  double tip_inertia() const { return tip_inertia_; }

  const Eigen::VectorXd& lambda() const { return lambda_; }  // β_j l [-]
  const Eigen::VectorXd& beta() const { return beta_; }      // β_j [1/m]
  const Eigen::VectorXd& omega() const { return omega_; }    // ω_j [rad/s]
  Eigen::VectorXd frequency_hz() const;                      // ω_j / 2π [Hz]

  // d^derivative φ_j / dx^derivative at x (derivative 0..3), mode j 0-based.
  double shape(int j, double x, int derivative = 0) const;
  // All modes at many points: out(j, k) = φ_j^(derivative)(x_k).
  Eigen::MatrixXd shapes(const Eigen::Ref<const Eigen::VectorXd>& x, int derivative = 0) const;
  // φ_j(x_k) for all j into a preallocated vector (no allocation).
  void shapes_at(double x, int derivative, Eigen::Ref<Eigen::VectorXd> out) const;

  // Modal integrals used by the dynamics (computed once, to round-off):
  const Eigen::VectorXd& mass_integral() const { return mass_integral_; }          // ∫ρφ_j dx
  const Eigen::VectorXd& first_moment_integral() const { return first_moment_; }   // ∫ρxφ_j dx
  const Eigen::MatrixXd& beam_mass_matrix() const { return beam_mass_; }           // ∫ρφ_jφ_k dx
  const Eigen::MatrixXd& beam_stiffness_matrix() const { return beam_stiffness_; } // ∫EIφ_j''φ_k'' dx
  const Eigen::VectorXd& tip_value() const { return tip_value_; }                  // φ_j(l)
  const Eigen::VectorXd& tip_slope() const { return tip_slope_; }                  // φ_j'(l)

  // Geometric stiffening (docs/theory.md §8). A point at x on the bent link
  // shortens axially by s(x) = ½ δᵀ H(x) δ with H_jk(x) = ∫_0^x φ_j' φ_k' ds.
  // The integrals below exist only when has_shortening() (else they are empty).
  bool has_shortening() const { return has_shortening_; }
  // H(x), m × m, for 0 <= x <= l (Gauss–Legendre on the panels of [0, x]); valid
  // with or without has_shortening().
  Eigen::MatrixXd shortening_matrix(double x) const;
  const Eigen::MatrixXd& tip_shortening() const { return tip_H_; }             // H(l)
  const Eigen::MatrixXd& shortening_mass() const { return H_mass_; }           // ∫ρ H dx
  const Eigen::MatrixXd& shortening_first_moment() const { return H_first_; }  // ∫ρ x H dx
  // ∫ρ φ_l H_jk dx as an m × m² matrix: entry (l, j·m + k).
  const Eigen::MatrixXd& shortening_coupling() const { return H_coupling_; }
  // ∫ρ H_jk H_rs dx over the packed index pairs p = (j ≤ k): P × P, P = m(m+1)/2,
  // pair p is (pair_first()[p], pair_second()[p]).
  const Eigen::MatrixXd& shortening_inertia() const { return H_inertia_; }
  const Eigen::VectorXi& pair_first() const { return pair_j_; }
  const Eigen::VectorXi& pair_second() const { return pair_k_; }
  // Packed index of the pair (j, k), either order: m × m.
  const Eigen::MatrixXi& pair_index() const { return pair_index_; }
  // The same integral unpacked: ∫ρ H_jk H_rs dx.
  double shortening_inertia(int j, int k, int r, int s) const;

  // The shortening field in a basis of R functions (docs/theory.md §8.9): the
  // truncated singular value decomposition of the packed H_p(x) at the nodes,
  // H_jk(x) = Σ_r U_r,jk ψ_r(x) to round-off, with ψ_r orthonormal under ρ. Then
  // ∫ρ H_jk H_rs dx = Σ_t U_t,jk U_t,rs and ∫ρ φ_l H_jk dx = Σ_t U_t,jk ∫ρ φ_l ψ_t dx,
  // which the dynamics use for links of many modes (O(R m²) per call, R ≈ 3m).
  // Computed for links of 5 modes and more with has_shortening() (else rank 0).
  int shortening_rank() const { return static_cast<int>(shortening_factors_packed_.rows()); }
  // U_r,jk as an (R·m) × m matrix: entry (j·R + r, k) (the R factors of mode j in a row).
  const Eigen::MatrixXd& shortening_factors() const { return shortening_factors_; }
  // U_r,p over the packed pairs p = (j <= k): R × P.
  const Eigen::MatrixXd& shortening_factors_packed() const { return shortening_factors_packed_; }
  // ∫ρ φ_j ψ_r dx: m × R, and its transpose (R × m).
  const Eigen::MatrixXd& shortening_projection() const { return shortening_projection_; }
  const Eigen::MatrixXd& shortening_projection_transpose() const { return shortening_projection_t_; }

  // Backward error of the two tip conditions of mode j: the residuals of
  // EI phi2(l) = w^2 J_L phi1(l) and EI phi3(l) = -w^2 M_L phi(l), each divided by
  // the sum of the magnitudes of the basis terms that make it up.
  Eigen::Vector2d tip_condition_residual(int j) const;

  // Basis coefficients (a, b, c, d) of mode j, for inspection.
  Eigen::Vector4d coefficients(int j) const { return coefficients_.col(j); }

 private:
  double length_ = 0, rho_ = 0, ei_ = 0, tip_mass_ = 0, tip_inertia_ = 0;
  Eigen::VectorXd lambda_, beta_, omega_;
  Eigen::Matrix4Xd coefficients_;
  Eigen::VectorXd mass_integral_, first_moment_, tip_value_, tip_slope_;
  Eigen::MatrixXd beam_mass_, beam_stiffness_;
  // Shortening: H at the panel edges of the quadrature (panels_ + 1 of them).
  bool has_shortening_ = false;
  int panels_ = 0;
  std::vector<Eigen::MatrixXd> panel_H_;
  Eigen::MatrixXd tip_H_, H_mass_, H_first_, H_coupling_, H_inertia_;
  Eigen::VectorXi pair_j_, pair_k_;
  Eigen::MatrixXi pair_index_;
  Eigen::MatrixXd shortening_factors_, shortening_factors_packed_, shortening_projection_, shortening_projection_t_;
  // The factors above from the packed H_p(x_q) (P × q), the quadrature weights and φ(x_q) (m × q).
  void factor_shortening(const Eigen::MatrixXd& packed, const Eigen::VectorXd& weights, const Eigen::MatrixXd& phi);
  // Adds ∫_a^b φ'φ'ᵀ ds to H.
  void add_shortening(double a, double b, Eigen::MatrixXd& H) const;
};

}  // namespace flexarm
