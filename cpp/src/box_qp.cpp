// The primal–dual active-set method for box-constrained QPs (box_qp.hpp).
#include "flexarm/box_qp.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "flexarm/validation.hpp"

namespace flexarm {

BoxQPResult box_qp(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& g,
                   const Eigen::Ref<const Eigen::VectorXd>& lb, const Eigen::Ref<const Eigen::VectorXd>& ub,
                   const Eigen::Ref<const Eigen::VectorXi>& active, int max_iter) {
  const Eigen::Index nv = g.size();
  if (H.rows() != nv || H.cols() != nv)
    invalid("H", "a matrix of shape " + std::to_string(H.rows()) + "x" + std::to_string(H.cols()),
            "shape " + std::to_string(nv) + "x" + std::to_string(nv) + " (as g)");
  if (!H.allFinite()) invalid("H", "a matrix with non-finite entries", "finite entries");
  require_vector("g", g, nv);
  if (lb.size() != nv || ub.size() != nv)
    invalid("lb, ub", "vectors of lengths " + std::to_string(lb.size()) + ", " + std::to_string(ub.size()),
            "length " + std::to_string(nv) + " each (as g)");
  for (Eigen::Index i = 0; i < nv; ++i)
    if (std::isnan(lb[i]) || std::isnan(ub[i]) || lb[i] > ub[i])
      invalid("lb[" + std::to_string(i) + "], ub[" + std::to_string(i) + "]",
              detail::format_value(lb[i]) + ", " + detail::format_value(ub[i]), "lb <= ub (no NaN)");
  if (max_iter < 1) invalid("max_iter", std::to_string(max_iter), "a whole number >= 1");

  Eigen::VectorXi s = active.size() == nv ? Eigen::VectorXi(active.cwiseMax(-1).cwiseMin(1)) : Eigen::VectorXi::Zero(nv);
  Eigen::VectorXd scale(nv);
  for (Eigen::Index i = 0; i < nv; ++i) scale[i] = std::max(std::abs(H(i, i)), 1e-300);
  Eigen::VectorXd u(nv), mu(nv);
  Eigen::VectorXi s_new(nv);
  std::vector<Eigen::Index> free, fixed;
  Eigen::MatrixXd Hf;
  Eigen::VectorXd rhs;
  Eigen::LLT<Eigen::MatrixXd> llt;
  BoxQPResult r;
  for (int it = 1; it <= max_iter; ++it) {
    r.iterations = it;
    free.clear();
    fixed.clear();
    for (Eigen::Index i = 0; i < nv; ++i) {
      u[i] = s[i] < 0 ? lb[i] : (s[i] > 0 ? ub[i] : 0.0);
      (s[i] == 0 ? free : fixed).push_back(i);
    }
    const auto nf = static_cast<Eigen::Index>(free.size());
    if (nf > 0) {
      Hf.resize(nf, nf);
      rhs.resize(nf);
      for (Eigen::Index a = 0; a < nf; ++a) {
        double acc = g[free[a]];
        for (Eigen::Index j : fixed) acc += H(free[a], j) * u[j];
        rhs[a] = -acc;
        for (Eigen::Index b = 0; b < nf; ++b) Hf(a, b) = H(free[a], free[b]);
      }
      llt.compute(Hf);
      if (llt.info() != Eigen::Success) return BoxQPResult{{}, {}, it, false};
      rhs = llt.solve(rhs);
      for (Eigen::Index a = 0; a < nf; ++a) u[free[a]] = rhs[a];
    }
    mu.noalias() = H * u;
    mu += g;
    for (Eigen::Index i = 0; i < nv; ++i) {
      const double trial = u[i] - (s[i] == 0 ? 0.0 : mu[i]) / scale[i];
      s_new[i] = trial < lb[i] ? -1 : (trial > ub[i] ? 1 : 0);
    }
    if (s_new == s) {
      r.u = u;
      r.active = s;
      r.converged = true;
      return r;
    }
    s = s_new;
  }
  r.converged = false;
  return r;
}

}  // namespace flexarm
