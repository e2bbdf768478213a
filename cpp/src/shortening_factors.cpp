// The shortening field of a link in a basis of few functions (docs/theory.md §8.9).
//
// The P = m(m+1)/2 functions H_p(x) = ∫_0^x φ_j'φ_k' (p = (j <= k)) are nearly
// linearly dependent: φ_j'φ_k' oscillates at β_j ± β_k, and for the clamped modes
// these sums and differences fall close to the same few multiples of π/l. With the
// quadrature nodes x_q and weights w_q of the modal integrals, the q × P matrix
// X_qp = √(ρ w_q) H_p(x_q) has a truncated singular value decomposition
// X = Y Σ Vᵀ of rank R ≈ 3m at round-off; ψ_r(x_q) = Y_qr / √(ρ w_q) are then
// orthonormal under ρ and H_p(x) = Σ_r U_r,p ψ_r(x) with U_r,p = σ_r V_pr. Every
// integral of the stiffened model that is quadratic in H (∫ρ H H, m⁴ entries) or
// involves H and φ (∫ρ φ H, m³) follows from U and ∫ρ φ ψ exactly as the same
// quadrature gives it, up to the discarded singular values.
#include <Eigen/SVD>
#include <cmath>

#include "flexarm/modes.hpp"

namespace flexarm {
namespace {
// Singular values below this fraction of the largest are discarded: the
// representation of H is then exact to about this relative size (the round-off
// floor of X is near 1e-16 of the largest).
constexpr double shortening_rank_tolerance = 1e-15;
}  // namespace

void LinkModes::factor_shortening(const Eigen::MatrixXd& packed, const Eigen::VectorXd& weights,
                                  const Eigen::MatrixXd& phi) {
  const int m = count(), P = static_cast<int>(packed.rows());
  shortening_factors_.resize(0, m);
  shortening_factors_packed_.resize(0, P);
  shortening_projection_.resize(m, 0);
  shortening_projection_t_.resize(0, m);
  if (m < 5) return;  // links of fewer modes keep the tensors (shortening_terms.hpp)
  const Eigen::VectorXd root = (rho_ * weights).cwiseSqrt();
  const Eigen::MatrixXd X = root.asDiagonal() * packed.transpose();  // q × P
  Eigen::BDCSVD<Eigen::MatrixXd> svd(X, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd& sv = svd.singularValues();
  int R = 0;
  while (R < sv.size() && sv[R] > shortening_rank_tolerance * sv[0]) ++R;
  shortening_factors_packed_ = sv.head(R).asDiagonal() * svd.matrixV().leftCols(R).transpose();  // R × P
  shortening_projection_ = phi * root.asDiagonal() * svd.matrixU().leftCols(R);                  // m × R
  shortening_projection_t_ = shortening_projection_.transpose();
  shortening_factors_.resize(R * m, m);
  for (int r = 0; r < R; ++r)
    for (int j = 0; j < m; ++j)
      for (int k = 0; k < m; ++k) shortening_factors_(j * R + r, k) = shortening_factors_packed_(r, pair_index_(j, k));
}

}  // namespace flexarm
