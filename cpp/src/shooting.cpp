// Linearisation of a multiple-shooting horizon (shooting.hpp): every interval
// integrated from its own node state with the public step / step_derivatives
// of derivatives.hpp, the interval Jacobians accumulated through the substeps
// in the same order as rollout() does, so that both agree to round-off.
#include "flexarm/shooting.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "flexarm/batch.hpp"
#include "flexarm/derivatives.hpp"
#include "flexarm/validation.hpp"

namespace flexarm {

namespace {

void check_inputs(const Arm& arm, const Eigen::Ref<const Eigen::MatrixXd>& X,
                  const Eigen::Ref<const Eigen::MatrixXd>& U, double dt, const std::vector<bool>& sensitivities,
                  const HorizonOptions& o) {
  const int N = arm.dof(), n = arm.n_links();
  const Eigen::Index K = X.rows();
  if (K < 1 || X.cols() != 2 * N)
    invalid("X", "a matrix of shape " + std::to_string(X.rows()) + "x" + std::to_string(X.cols()),
            "shape K x " + std::to_string(2 * N) + " (one node state (q, qd) per interval, K >= 1)");
  if (U.rows() != K || U.cols() != n)
    invalid("U", "a matrix of shape " + std::to_string(U.rows()) + "x" + std::to_string(U.cols()),
            "shape " + std::to_string(K) + " x " + std::to_string(n) + " (one row of joint torques per interval of X)");
  for (Eigen::Index k = 0; k < K; ++k) {
    for (Eigen::Index j = 0; j < X.cols(); ++j)
      if (!std::isfinite(X(k, j)))
        invalid("X[" + std::to_string(k) + ", " + std::to_string(j) + "]", detail::format_value(X(k, j)),
                "a finite number");
    for (Eigen::Index j = 0; j < n; ++j)
      if (!std::isfinite(U(k, j)))
        invalid("U[" + std::to_string(k) + ", " + std::to_string(j) + "]", detail::format_value(U(k, j)),
                "a finite number");
  }
  require_positive("dt", dt);
  if (!sensitivities.empty() && static_cast<Eigen::Index>(sensitivities.size()) != K)
    invalid("sensitivities", std::to_string(sensitivities.size()) + " flags",
            "none (every interval) or one flag per interval (" + std::to_string(K) + ")");
  if (o.substeps < 0) invalid("substeps", std::to_string(o.substeps), "a whole number >= 0 (0: automatic)");
  if (o.threads < 0) invalid("threads", std::to_string(o.threads), "a whole number >= 1, or 0 for one per hardware thread");
  require_step_map_method(o.method);
}

// One interval's substeps from x (updated to the end state); with sens, its Jacobians into A, B.
void integrate_interval(const Arm& arm, DerivativeWorkspace& dws, Eigen::VectorXd& x, const Eigen::VectorXd& u,
                        double h, int substeps, Method method, bool sens, Eigen::VectorXd& xn, Eigen::MatrixXd& A,
                        Eigen::MatrixXd& B, Eigen::MatrixXd& Ts, Eigen::MatrixXd& Ts_u, Eigen::MatrixXd& tmpA,
                        Eigen::MatrixXd& tmpB);

// Intervals [begin, end) with one workspace; the caller has checked the inputs.
void linearize_block(const Arm& arm, const Eigen::Ref<const Eigen::MatrixXd>& X,
                     const Eigen::Ref<const Eigen::MatrixXd>& U, double h, int substeps,
                     const std::vector<bool>& sensitivities, Method method, Eigen::Index begin, Eigen::Index end,
                     HorizonLinearization& r) {
  const int N = arm.dof(), n = arm.n_links();
  DerivativeWorkspace dws(arm);
  Eigen::VectorXd x(2 * N), xn(2 * N), u(n);
  Eigen::MatrixXd Ts(2 * N, 2 * N), Ts_u(2 * N, n), tmpA(2 * N, 2 * N), tmpB(2 * N, n);
  for (Eigen::Index k = begin; k < end; ++k) {
    const bool sens = sensitivities.empty() || sensitivities[static_cast<std::size_t>(k)];
    Eigen::MatrixXd& A = r.A[static_cast<std::size_t>(k)];
    Eigen::MatrixXd& B = r.B[static_cast<std::size_t>(k)];
    if (sens) {
      A.resize(2 * N, 2 * N);
      B.resize(2 * N, n);
    }
    x = X.row(k).transpose();
    u = U.row(k).transpose();
    try {
      integrate_interval(arm, dws, x, u, h, substeps, method, sens, xn, A, B, Ts, Ts_u, tmpA, tmpB);
    } catch (const std::exception& e) {  // e.g. M not positive definite at a state gone non-finite
      throw std::domain_error("the horizon diverged in interval " + std::to_string(k) + ": " + e.what() +
                              " (use smaller steps (substeps) or smaller torques)");
    }
    r.end_states.row(k) = x.transpose();
  }
}

void integrate_interval(const Arm& arm, DerivativeWorkspace& dws, Eigen::VectorXd& x, const Eigen::VectorXd& u,
                        double h, int substeps, Method method, bool sens, Eigen::VectorXd& xn, Eigen::MatrixXd& A,
                        Eigen::MatrixXd& B, Eigen::MatrixXd& Ts, Eigen::MatrixXd& Ts_u, Eigen::MatrixXd& tmpA,
                        Eigen::MatrixXd& tmpB) {
  for (int s = 0; s < substeps; ++s) {
    if (!sens) {
      step(arm, dws, x, u, h, method, xn, false);
    } else if (s == 0) {
      step_derivatives(arm, dws, x, u, h, method, xn, A, B, false);
    } else {
      step_derivatives(arm, dws, x, u, h, method, xn, Ts, Ts_u, false);
      tmpA.noalias() = Ts * A;
      tmpB.noalias() = Ts * B;
      A = tmpA;
      B = tmpB + Ts_u;
    }
    if (!xn.allFinite()) throw std::domain_error("a non-finite state");
    x = xn;
  }
}

}  // namespace

HorizonLinearization linearize_horizon(const Arm& arm, const Eigen::Ref<const Eigen::MatrixXd>& X,
                                       const Eigen::Ref<const Eigen::MatrixXd>& U, double dt,
                                       const std::vector<bool>& sensitivities, const HorizonOptions& options) {
  check_inputs(arm, X, U, dt, sensitivities, options);
  const Method method = options.method;
  int substeps = options.substeps;
  const double limit = stable_step_limit(method, arm.max_angular_frequency());
  if (substeps == 0) {
    const double need = std::ceil(dt / limit);
    substeps = std::isfinite(need) ? std::max(1, static_cast<int>(need)) : 1;
  }
  const double h = dt / substeps;
  if (options.check_stability && h > limit)
    invalid("dt", detail::format_value(dt),
            "dt / substeps at most " + detail::format_value(limit) + " s: " + method_name(method) +
                " is unstable above that step (omega_max = " + detail::format_value(arm.max_angular_frequency()) +
                " rad/s); use more substeps, a smaller dt, or check_stability=False");
  const Eigen::Index K = X.rows();
  HorizonLinearization r;
  r.substeps = substeps;
  r.end_states.resize(K, X.cols());
  r.A.assign(static_cast<std::size_t>(K), Eigen::MatrixXd());
  r.B.assign(static_cast<std::size_t>(K), Eigen::MatrixXd());
  const int workers = batch_threads(options.threads, static_cast<std::size_t>(K));
  if (workers == 1) {
    linearize_block(arm, X, U, h, substeps, sensitivities, method, 0, K, r);
    return r;
  }
  // Contiguous blocks: every interval written by exactly one worker.
  BatchOptions bo;
  bo.threads = workers;
  const auto errors = run_cases(
      static_cast<std::size_t>(workers),
      [&](std::size_t w, int, const std::atomic<bool>&) {
        const Eigen::Index begin = K * static_cast<Eigen::Index>(w) / workers;
        const Eigen::Index end = K * static_cast<Eigen::Index>(w + 1) / workers;
        linearize_block(arm, X, U, h, substeps, sensitivities, method, begin, end, r);
      },
      bo);
  for (const auto& e : errors)
    if (!e.empty()) throw std::domain_error(e);
  return r;
}

CondensedHorizon condense_horizon(const std::vector<Eigen::MatrixXd>& A, const std::vector<Eigen::MatrixXd>& B,
                                  const Eigen::Ref<const Eigen::MatrixXd>& d, const Eigen::Ref<const Eigen::VectorXd>& dx0,
                                  const std::vector<Eigen::MatrixXd>& W, const Eigen::Ref<const Eigen::MatrixXd>& R,
                                  const Eigen::Ref<const Eigen::MatrixXd>& e, const Eigen::Ref<const Eigen::MatrixXd>& r) {
  const Eigen::Index K = static_cast<Eigen::Index>(A.size());
  if (K < 1) invalid("A", "0 matrices", "one 2N x 2N matrix per interval (K >= 1)");
  const Eigen::Index nx = A[0].rows(), n = R.rows();
  auto shape = [](const Eigen::MatrixXd& M) { return std::to_string(M.rows()) + "x" + std::to_string(M.cols()); };
  if (R.cols() != n || n < 1) invalid("R", "a matrix of shape " + std::to_string(R.rows()) + "x" + std::to_string(R.cols()), "a square n x n matrix");
  if (static_cast<Eigen::Index>(B.size()) != K || static_cast<Eigen::Index>(W.size()) != K)
    invalid("B, W", std::to_string(B.size()) + ", " + std::to_string(W.size()) + " matrices",
            std::to_string(K) + " each (one per interval, as A)");
  for (Eigen::Index k = 0; k < K; ++k) {
    const auto i = static_cast<std::size_t>(k);
    const std::string at = "[" + std::to_string(k) + "]";
    if (A[i].rows() != nx || A[i].cols() != nx) invalid("A" + at, "a matrix of shape " + shape(A[i]), "2N x 2N as A[0]");
    if (B[i].rows() != nx || B[i].cols() != n) invalid("B" + at, "a matrix of shape " + shape(B[i]), "2N x n (n = R's size)");
    if (W[i].rows() != nx || W[i].cols() != nx) invalid("W" + at, "a matrix of shape " + shape(W[i]), "2N x 2N as A[0]");
  }
  if (d.rows() != K || d.cols() != nx) invalid("d", "a matrix of shape " + std::to_string(d.rows()) + "x" + std::to_string(d.cols()), "K x 2N");
  if (e.rows() != K || e.cols() != nx) invalid("e", "a matrix of shape " + std::to_string(e.rows()) + "x" + std::to_string(e.cols()), "K x 2N");
  if (r.rows() != K || r.cols() != n) invalid("r", "a matrix of shape " + std::to_string(r.rows()) + "x" + std::to_string(r.cols()), "K x n");
  require_vector("dx0", dx0, nx);

  CondensedHorizon out;
  out.G.setZero(K * nx, K * n);
  out.c.resize(K, nx);
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(nx, K * n), tmp(nx, K * n);
  Eigen::VectorXd dx = dx0, t(nx);
  for (Eigen::Index k = 0; k < K; ++k) {
    const auto& Ak = A[static_cast<std::size_t>(k)];
    t.noalias() = Ak * dx;
    dx = t + d.row(k).transpose();
    const Eigen::Index w = k * n;
    if (w > 0) {
      tmp.leftCols(w).noalias() = Ak * P.leftCols(w);
      P.leftCols(w) = tmp.leftCols(w);
    }
    P.middleCols(w, n) = B[static_cast<std::size_t>(k)];
    out.G.block(k * nx, 0, nx, w + n) = P.leftCols(w + n);
    out.c.row(k) = dx.transpose();
  }
  // Backward: S_k, λ_k; the lower block triangle of H row block by row block.
  out.H.setZero(K * n, K * n);
  out.g.resize(K * n);
  Eigen::MatrixXd S = W.back(), S_next(nx, nx), AS(nx, nx), BS(n, nx);
  Eigen::VectorXd E = e.row(K - 1).transpose() + out.c.row(K - 1).transpose();
  Eigen::VectorXd lam = W.back() * E, lam_next(nx);
  for (Eigen::Index i = K - 1; i >= 0; --i) {
    const auto& Bi = B[static_cast<std::size_t>(i)];
    BS.noalias() = Bi.transpose() * S;
    const Eigen::Index w = (i + 1) * n;
    out.H.block(i * n, 0, n, w).noalias() = BS * out.G.block(i * nx, 0, nx, w);
    out.g.segment(i * n, n).noalias() = Bi.transpose() * lam;
    out.g.segment(i * n, n).noalias() += R * r.row(i).transpose();
    if (i == 0) break;
    const auto& Ai = A[static_cast<std::size_t>(i)];
    const auto& Wp = W[static_cast<std::size_t>(i - 1)];
    AS.noalias() = Ai.transpose() * S;
    S_next = Wp;
    S_next.noalias() += AS * Ai;
    S = S_next;
    E = e.row(i - 1).transpose() + out.c.row(i - 1).transpose();
    lam_next.noalias() = Wp * E;
    lam_next.noalias() += Ai.transpose() * lam;
    lam = lam_next;
  }
  for (Eigen::Index k = 0; k < K; ++k) out.H.block(k * n, k * n, n, n) += R;
  // The upper triangle as the mirror of the lower one: H exactly symmetric.
  for (Eigen::Index j = 1; j < K * n; ++j)
    for (Eigen::Index i = 0; i < j; ++i) out.H(i, j) = out.H(j, i);
  return out;
}

}  // namespace flexarm
