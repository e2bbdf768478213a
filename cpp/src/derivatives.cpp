// Exact derivatives of the dynamics by forward-mode automatic differentiation
// (docs/theory.md §14): the recursive pass (recursive_pass.hpp) evaluated
// with dual numbers of kDirections directions, seeded with the unit
// directions of q and q̇ in chunks, gives ∂f/∂q and ∂f/∂q̇ of the inverse
// dynamics in ceil(2N / kDirections) passes; the forward-dynamics, step and
// rollout derivatives follow by linear algebra and the chain rule.
#include "flexarm/derivatives.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "cholesky.hpp"
#include "joint_pass.hpp"
#include "dual.hpp"
#include "exact_curvature.hpp"
#include "flexarm/dynamics.hpp"
#include "flexarm/validation.hpp"
#include "mass_matrix_pass.hpp"
#include "recursive_pass.hpp"

namespace flexarm {

namespace {
// Directions per dual pass, chosen by measurement (bench/README.md): 12
// directions cover the 2N = 12 directions of the 2-link 2-mode arm in one
// pass (a dual of 13 doubles).
constexpr int kDirections = 12;
using D = detail::Dual<kDirections>;

std::vector<int> mode_counts(const Arm& arm) {
  std::vector<int> m(arm.n_links());
  for (int i = 0; i < arm.n_links(); ++i) m[i] = arm.mode_count(i);
  return m;
}
}  // namespace

struct DerivativeWorkspace::Impl {
  explicit Impl(const Arm& arm)
      : N(arm.dof()),
        n(arm.n_links()),
        modes(mode_counts(arm)),
        ws(arm),
        xq(N),
        xqd(N),
        xqdd(N),
        out(N),
        side(N),
        L(N, N),
        Jq(N, N),
        Jqd(N, N),
        qdd(N),
        rhs(N),
        zero(Eigen::VectorXd::Zero(N)),
        xs(2 * N),
        x_next(2 * N),
        kq(N),
        Ax(N, 2 * N + n),
        S(2 * N, 2 * N + n),
        T(2 * N, 2 * N + n) {
    res.resize(arm);
    for (auto& k : kstage) k.resize(2 * N);
    for (auto& k : Kstage) k.resize(2 * N, 2 * N + n);
  }
  int N, n;
  std::vector<int> modes;
  Workspace ws;
  detail::PassResult<D> res;
  std::vector<D> xq, xqd, xqdd, out, side;
  Eigen::MatrixXd L, Jq, Jqd;  // Cholesky factor of M (lower triangle); ∂f/∂q, ∂f/∂q̇
  Eigen::VectorXd qdd, rhs, zero;
  // Step scratch: stage state and derivative k = (q̇, q̈) of each stage with
  // their Jacobians with respect to (x, u) of the step.
  // Ax = [∂q̈/∂q, ∂q̈/∂q̇, ∂q̈/∂u] (one block, solved with M in one pass over its columns).
  Eigen::VectorXd xs, x_next, kq;
  Eigen::VectorXd kstage[4];
  Eigen::MatrixXd Ax, S, T;
  Eigen::MatrixXd Kstage[4];
};

DerivativeWorkspace::DerivativeWorkspace(const Arm& arm) : impl_(std::make_unique<Impl>(arm)) {}
DerivativeWorkspace::~DerivativeWorkspace() = default;
DerivativeWorkspace::DerivativeWorkspace(DerivativeWorkspace&&) noexcept = default;
DerivativeWorkspace& DerivativeWorkspace::operator=(DerivativeWorkspace&&) noexcept = default;
int DerivativeWorkspace::dof() const { return impl_->N; }
// The coordinates too: an elastic joint adds a motor coordinate with the same mode counts.
bool DerivativeWorkspace::fits(const Arm& arm) const {
  return impl_->N == arm.dof() && impl_->modes == mode_counts(arm) && impl_->ws.fits(arm);
}
int DerivativeWorkspace::directions_per_pass() { return kDirections; }

namespace {

using Impl = DerivativeWorkspace::Impl;

void check_workspace(const Arm& arm, const DerivativeWorkspace& dws) {
  if (!dws.fits(arm))
    invalid("workspace", "a DerivativeWorkspace for " + std::to_string(dws.dof()) + " coordinates",
            "DerivativeWorkspace(arm) of this arm (" + std::to_string(arm.dof()) + " coordinates, same modes per link)");
}

// ∂f/∂q, ∂f/∂q̇ into im.Jq, im.Jqd (inputs checked by the caller).
void idd_unchecked(const Arm& arm, Impl& im, const VectorRef& q, const VectorRef& qd, const VectorRef& qdd) {
  const int N = im.N;
  for (int j = 0; j < N; ++j) im.xqdd[j] = D(qdd[j]);
  const auto& K = arm.stiffness_diagonal();
  const auto& Dm = arm.damping_diagonal();
  for (int first = 0; first < 2 * N; first += kDirections) {
    for (int j = 0; j < N; ++j) {
      im.xq[j] = D(q[j]);
      im.xqd[j] = D(qd[j]);
    }
    const int count = std::min(kDirections, 2 * N - first);
    for (int c = 0; c < count; ++c) {
      const int dir = first + c;
      if (dir < N)
        im.xq[dir].d[c] = 1.0;
      else
        im.xqd[dir - N].d[c] = 1.0;
    }
    detail::recursive_pass(arm, im.res, im.xq.data(), im.xqd.data(), im.xqdd.data(), true, im.out.data());
    // Exact level: the exact-curvature force, whose dual parts are its Hessian columns.
    if (arm.exact_geometry() && first < N)
      for (int i = 0; i < arm.n_links(); ++i) {
        const int k0 = arm.mode_index(i);
        if (arm.mode_count(i) > 0)
          detail::add_curvature_force(arm.curvature(i), i, im.xq.data() + k0, im.out.data() + k0);
      }
    for (int c = 0; c < count; ++c) {
      const int dir = first + c;
      Eigen::Ref<Eigen::MatrixXd> J = dir < N ? Eigen::Ref<Eigen::MatrixXd>(im.Jq) : Eigen::Ref<Eigen::MatrixXd>(im.Jqd);
      const int col = dir < N ? dir : dir - N;
      for (int r = 0; r < N; ++r) J(r, col) = im.out[r].d[c];
      J(col, col) += dir < N ? K[col] : Dm[col];
    }
  }
  // Elastic joints (docs/theory.md §21): the constant spring and damper blocks.
  const ArmParameters<double>& par = arm.parameters();
  for (int i : arm.elastic_joints()) {
    const int m = arm.motor_index(i);
    detail::add_joint_coupling(im.Jq, i, m, par.joint_stiffness(i));
    detail::add_joint_coupling(im.Jqd, i, m, par.joint_damping(i));
    im.Jqd(m, m) += par.motor_friction(i);
  }
}

// S = ∂f/∂q + c_qd ∂f/∂q̇ + c_qdd M (inputs checked by the caller): column j
// is the dual part of f along (e_j, c_qd e_j, c_qdd e_j), the inertial forces
// of the recursive pass plus the stiffness, damping and joint forces.
void tangent_unchecked(const Arm& arm, Impl& im, const VectorRef& q, const VectorRef& qd, const VectorRef& qdd,
                       double c_qd, double c_qdd, Eigen::Ref<Eigen::MatrixXd> S) {
  const int N = im.N;
  for (int first = 0; first < N; first += kDirections) {
    for (int j = 0; j < N; ++j) {
      im.xq[j] = D(q[j]);
      im.xqd[j] = D(qd[j]);
      im.xqdd[j] = D(qdd[j]);
    }
    const int count = std::min(kDirections, N - first);
    for (int c = 0; c < count; ++c) {
      im.xq[first + c].d[c] = 1.0;
      im.xqd[first + c].d[c] = c_qd;
      im.xqdd[first + c].d[c] = c_qdd;
    }
    detail::recursive_pass(arm, im.res, im.xq.data(), im.xqd.data(), im.xqdd.data(), true, im.out.data());
    detail::stiffness_damping_forces(arm, arm.parameters(), im.xq.data(), im.xqd.data(), im.side.data());
    for (int c = 0; c < count; ++c)
      for (int r = 0; r < N; ++r) S(r, first + c) = im.out[r].d[c] + im.side[r].d[c];
  }
}

// q̈ into im.qdd, M's factor into im.L (inputs checked by the caller).
void fd_unchecked(const Arm& arm, Impl& im, const VectorRef& q, const VectorRef& qd, const VectorRef& tau) {
  // The production forward dynamics (frames shared by M and the pass) leaves
  // the Cholesky factor of M in the lower triangle of ws.mass.
  unchecked::forward_dynamics(arm, im.ws, q, qd, tau, im.qdd);
  im.L = im.ws.mass;
}

// q̈ and its derivatives into im.qdd, im.Ax = [∂q̈/∂q, ∂q̈/∂q̇, ∂q̈/∂u].
void fdd_unchecked(const Arm& arm, Impl& im, const VectorRef& q, const VectorRef& qd, const VectorRef& tau) {
  fd_unchecked(arm, im, q, qd, tau);
  idd_unchecked(arm, im, q, qd, im.qdd);
  const int N = im.N;
  im.Ax.leftCols(N) = -im.Jq;
  im.Ax.middleCols(N, N) = -im.Jqd;
  auto Au = im.Ax.rightCols(im.n);
  Au.setZero();
  for (int i = 0; i < im.n; ++i) Au(arm.input_index(i), i) = 1.0;
  detail::cholesky_solve(im.L, im.Ax);
}

void check_state(const Arm& arm, const DerivativeWorkspace& dws, const VectorRef& q, const VectorRef& qd) {
  check_workspace(arm, dws);
  require_vector("q", q, arm.dof());
  require_vector("qd", qd, arm.dof());
}

}  // namespace

void require_step_map_method(Method method) {
  if (method != Method::rk4 && method != Method::semi_implicit_euler)
    invalid("method", "'" + method_name(method) + "'",
            "'rk4' or 'semi_implicit_euler' (a fixed-step map with exact derivatives)");
}

namespace {

void check_step_inputs(const Arm& arm, const DerivativeWorkspace& dws, const VectorRef& x, const VectorRef& u,
                       double dt, Method method, bool check_stability) {
  check_workspace(arm, dws);
  require_vector("x", x, 2 * arm.dof());
  require_vector("u", u, arm.n_links());
  require_positive("dt", dt);
  require_step_map_method(method);
  if (check_stability) {
    const double limit = stable_step_limit(method, arm.max_angular_frequency());
    if (dt > limit)
      invalid("dt", detail::format_value(dt),
              "at most " + detail::format_value(limit) + " s: " + method_name(method) + " is unstable above " +
                  detail::format_value(method == Method::rk4 ? rk4_stability_factor
                                                             : semi_implicit_euler_stability_factor) +
                  "/omega_max (omega_max = " + detail::format_value(arm.max_angular_frequency()) +
                  " rad/s); use a smaller dt, more substeps, or check_stability=False");
  }
}

// f(x) = (q̇, q̈(q, q̇, u)) into k; with_jac: its Jacobian with respect to
// (x, u) of the step, given S = ∂x_stage/∂(x, u) (identity_stage: S = [I 0]).
void stage(const Arm& arm, Impl& im, const Eigen::VectorXd& xs, const VectorRef& u, Eigen::VectorXd& k,
           bool with_jac, bool identity_stage, Eigen::MatrixXd* Kjac) {
  const int N = im.N, n = im.n;
  const auto q = xs.head(N), v = xs.tail(N);
  if (with_jac)
    fdd_unchecked(arm, im, q, v, u);
  else
    fd_unchecked(arm, im, q, v, u);
  k.head(N) = v;
  k.tail(N) = im.qdd;
  if (!with_jac) return;
  Eigen::MatrixXd& J = *Kjac;
  if (identity_stage) {
    J.topRows(N).setZero();
    J.block(0, N, N, N).setIdentity();
    J.bottomRows(N) = im.Ax;
    return;
  }
  // ∂q̈/∂(x, u) = [Aq Av] S + [0 0 Au]: a coefficient-wise product (these
  // small sizes are several times faster without the blocked GEMM kernel).
  J.topRows(N) = im.S.bottomRows(N);
  J.bottomRows(N).noalias() = im.Ax.leftCols(2 * N).lazyProduct(im.S);
  J.block(N, 2 * N, N, n) += im.Ax.rightCols(n);
}

// One step into im.x_next; with_jac: T = ∂x⁺/∂(x, u) into im.T.
void step_unchecked(const Arm& arm, Impl& im, const VectorRef& x, const VectorRef& u, double dt, Method method,
                    bool with_jac) {
  const int N = im.N, n = im.n;
  if (method == Method::semi_implicit_euler) {
    if (with_jac)
      fdd_unchecked(arm, im, x.head(N), x.tail(N), u);
    else
      fd_unchecked(arm, im, x.head(N), x.tail(N), u);
    im.x_next.tail(N) = x.tail(N) + dt * im.qdd;
    im.x_next.head(N) = x.head(N) + dt * im.x_next.tail(N);
    if (!with_jac) return;
    // ∂q̇⁺ = [dt Aq, I + dt Av, dt Au]; ∂q⁺ = [I, 0, 0] + dt ∂q̇⁺.
    auto Tv = im.T.bottomRows(N);
    Tv = dt * im.Ax;
    Tv.middleCols(N, N).diagonal().array() += 1.0;
    auto Tq = im.T.topRows(N);
    Tq = dt * Tv;
    Tq.leftCols(N).diagonal().array() += 1.0;
    return;
  }
  // Classic RK4: k1 = f(x), k2 = f(x + dt/2 k1), k3 = f(x + dt/2 k2), k4 = f(x + dt k3).
  const double c[4] = {0.0, 0.5 * dt, 0.5 * dt, dt};
  for (int s = 0; s < 4; ++s) {
    if (s == 0) {
      im.xs = x;
    } else {
      im.xs = x + c[s] * im.kstage[s - 1];
      if (with_jac) {
        im.S = c[s] * im.Kstage[s - 1];
        im.S.leftCols(2 * N).diagonal().array() += 1.0;
      }
    }
    stage(arm, im, im.xs, u, im.kstage[s], with_jac, s == 0, &im.Kstage[s]);
  }
  im.x_next = x + (dt / 6.0) * (im.kstage[0] + 2.0 * im.kstage[1] + 2.0 * im.kstage[2] + im.kstage[3]);
  if (!with_jac) return;
  im.T = (dt / 6.0) * (im.Kstage[0] + 2.0 * im.Kstage[1] + 2.0 * im.Kstage[2] + im.Kstage[3]);
  im.T.leftCols(2 * N).diagonal().array() += 1.0;
  (void)n;
}

}  // namespace

void inverse_dynamics_derivatives(const Arm& arm, DerivativeWorkspace& dws, const VectorRef& q, const VectorRef& qd,
                                  const VectorRef& qdd, Eigen::Ref<Eigen::MatrixXd> df_dq,
                                  Eigen::Ref<Eigen::MatrixXd> df_dqd) {
  check_state(arm, dws, q, qd);
  require_vector("qdd", qdd, arm.dof());
  const int N = arm.dof();
  require_output("df_dq", df_dq.rows(), df_dq.cols(), N, N);
  require_output("df_dqd", df_dqd.rows(), df_dqd.cols(), N, N);
  Impl& im = dws.impl();
  idd_unchecked(arm, im, q, qd, qdd);
  df_dq = im.Jq;
  df_dqd = im.Jqd;
}

void inverse_dynamics_tangent(const Arm& arm, DerivativeWorkspace& dws, const VectorRef& q, const VectorRef& qd,
                              const VectorRef& qdd, double c_qd, double c_qdd, Eigen::Ref<Eigen::MatrixXd> S) {
  check_state(arm, dws, q, qd);
  require_vector("qdd", qdd, arm.dof());
  if (!std::isfinite(c_qd)) invalid("c_qd", detail::format_value(c_qd), "a finite coefficient of the velocity derivative");
  if (!std::isfinite(c_qdd))
    invalid("c_qdd", detail::format_value(c_qdd), "a finite coefficient of the mass matrix");
  require_output("S", S.rows(), S.cols(), arm.dof(), arm.dof());
  tangent_unchecked(arm, dws.impl(), q, qd, qdd, c_qd, c_qdd, S);
}

namespace unchecked {
void inverse_dynamics_tangent(const Arm& arm, DerivativeWorkspace& dws, const VectorRef& q, const VectorRef& qd,
                              const VectorRef& qdd, double c_qd, double c_qdd, Eigen::Ref<Eigen::MatrixXd> S) {
  tangent_unchecked(arm, dws.impl(), q, qd, qdd, c_qd, c_qdd, S);
}
}  // namespace unchecked

void inverse_dynamics_derivatives(const Arm& arm, Workspace& ws, const VectorRef& q, const VectorRef& qd,
                                  const VectorRef& qdd, Eigen::Ref<Eigen::MatrixXd> df_dq,
                                  Eigen::Ref<Eigen::MatrixXd> df_dqd) {
  if (!ws.fits(arm)) invalid("workspace", "a workspace of another arm", "Workspace(arm) of this arm");
  DerivativeWorkspace dws(arm);
  inverse_dynamics_derivatives(arm, dws, q, qd, qdd, df_dq, df_dqd);
}

void forward_dynamics_derivatives(const Arm& arm, DerivativeWorkspace& dws, const VectorRef& q, const VectorRef& qd,
                                  const VectorRef& tau, Eigen::Ref<Eigen::VectorXd> qdd,
                                  Eigen::Ref<Eigen::MatrixXd> dqdd_dq, Eigen::Ref<Eigen::MatrixXd> dqdd_dqd,
                                  Eigen::Ref<Eigen::MatrixXd> dqdd_dtau) {
  check_state(arm, dws, q, qd);
  require_vector("tau", tau, arm.n_links());
  const int N = arm.dof(), n = arm.n_links();
  if (qdd.size() != N) invalid("qdd", "an output of length " + std::to_string(qdd.size()), "length " + std::to_string(N));
  require_output("dqdd_dq", dqdd_dq.rows(), dqdd_dq.cols(), N, N);
  require_output("dqdd_dqd", dqdd_dqd.rows(), dqdd_dqd.cols(), N, N);
  require_output("dqdd_dtau", dqdd_dtau.rows(), dqdd_dtau.cols(), N, n);
  Impl& im = dws.impl();
  fdd_unchecked(arm, im, q, qd, tau);
  qdd = im.qdd;
  dqdd_dq = im.Ax.leftCols(N);
  dqdd_dqd = im.Ax.middleCols(N, N);
  dqdd_dtau = im.Ax.rightCols(n);
}

void forward_dynamics_derivatives(const Arm& arm, DerivativeWorkspace& dws, const VectorRef& q, const VectorRef& qd,
                                  const VectorRef& tau, Eigen::Ref<Eigen::MatrixXd> dqdd_dq,
                                  Eigen::Ref<Eigen::MatrixXd> dqdd_dqd, Eigen::Ref<Eigen::MatrixXd> dqdd_dtau) {
  check_workspace(arm, dws);
  forward_dynamics_derivatives(arm, dws, q, qd, tau, dws.impl().kq, dqdd_dq, dqdd_dqd, dqdd_dtau);
}

void step(const Arm& arm, DerivativeWorkspace& dws, const VectorRef& x, const VectorRef& u, double dt, Method method,
          Eigen::Ref<Eigen::VectorXd> x_next, bool check_stability) {
  check_step_inputs(arm, dws, x, u, dt, method, check_stability);
  if (x_next.size() != 2 * arm.dof())
    invalid("x_next", "an output of length " + std::to_string(x_next.size()), "length " + std::to_string(2 * arm.dof()));
  Impl& im = dws.impl();
  step_unchecked(arm, im, x, u, dt, method, false);
  x_next = im.x_next;
}

void step_derivatives(const Arm& arm, DerivativeWorkspace& dws, const VectorRef& x, const VectorRef& u, double dt,
                      Method method, Eigen::Ref<Eigen::VectorXd> x_next, Eigen::Ref<Eigen::MatrixXd> A_d,
                      Eigen::Ref<Eigen::MatrixXd> B_d, bool check_stability) {
  check_step_inputs(arm, dws, x, u, dt, method, check_stability);
  const int N = arm.dof(), n = arm.n_links();
  if (x_next.size() != 2 * N)
    invalid("x_next", "an output of length " + std::to_string(x_next.size()), "length " + std::to_string(2 * N));
  require_output("A_d", A_d.rows(), A_d.cols(), 2 * N, 2 * N);
  require_output("B_d", B_d.rows(), B_d.cols(), 2 * N, n);
  Impl& im = dws.impl();
  step_unchecked(arm, im, x, u, dt, method, true);
  x_next = im.x_next;
  A_d = im.T.leftCols(2 * N);
  B_d = im.T.rightCols(n);
}

Rollout rollout(const Arm& arm, const VectorRef& x0, const MatrixRef& U, double dt, Method method, int substeps,
                bool with_sensitivities, bool check_stability) {
  const int N = arm.dof(), n = arm.n_links();
  require_vector("x0", x0, 2 * N);
  if (U.cols() != n || U.rows() < 1)
    invalid("U", "a matrix of shape " + std::to_string(U.rows()) + "x" + std::to_string(U.cols()),
            "shape K x " + std::to_string(n) + " (one row of joint torques per interval, K >= 1)");
  for (Eigen::Index k = 0; k < U.rows(); ++k)
    for (Eigen::Index j = 0; j < n; ++j)
      if (!std::isfinite(U(k, j)))
        invalid("U[" + std::to_string(k) + ", " + std::to_string(j) + "]", detail::format_value(U(k, j)),
                "a finite number");
  require_positive("dt", dt);
  if (substeps < 0) invalid("substeps", std::to_string(substeps), "a whole number >= 0 (0: automatic)");
  require_step_map_method(method);
  if (substeps == 0) {
    const double limit = stable_step_limit(method, arm.max_angular_frequency());
    const double need = std::ceil(dt / limit);
    substeps = std::isfinite(need) ? std::max(1, static_cast<int>(need)) : 1;
  }
  const double h = dt / substeps;
  const int K = static_cast<int>(U.rows());
  DerivativeWorkspace dws(arm);
  Impl& im = dws.impl();
  // Validates h (stability) and the workspace once; the loop below is unchecked.
  check_step_inputs(arm, dws, x0, U.row(0).transpose(), h, method, check_stability);

  Rollout r;
  r.substeps = substeps;
  r.states.resize(K + 1, 2 * N);
  r.states.row(0) = x0.transpose();
  std::vector<Eigen::MatrixXd> A_int, B_int;  // Jacobians of each interval's map
  Eigen::MatrixXd Acc, Bcc, tmpA, tmpB;
  if (with_sensitivities) {
    A_int.assign(K, Eigen::MatrixXd(2 * N, 2 * N));
    B_int.assign(K, Eigen::MatrixXd(2 * N, n));
    tmpA.resize(2 * N, 2 * N);
    tmpB.resize(2 * N, n);
  }
  Eigen::VectorXd x = x0, u(n);
  for (int k = 0; k < K; ++k) {
    u = U.row(k).transpose();
    for (int s = 0; s < substeps; ++s) {
      step_unchecked(arm, im, x, u, h, method, with_sensitivities);
      if (!x.allFinite() || !im.x_next.allFinite())
        throw std::domain_error("the rollout diverged in interval " + std::to_string(k) +
                                " (non-finite state): use smaller steps (substeps) or smaller torques");
      x = im.x_next;
      if (!with_sensitivities) continue;
      const auto Ts = im.T.leftCols(2 * N);
      const auto Ts_u = im.T.rightCols(n);
      if (s == 0) {
        A_int[k] = Ts;
        B_int[k] = Ts_u;
      } else {
        tmpA.noalias() = Ts * A_int[k];
        tmpB.noalias() = Ts * B_int[k];
        A_int[k] = tmpA;
        B_int[k] = tmpB + Ts_u;
      }
    }
    r.states.row(k + 1) = x.transpose();
  }
  if (!with_sensitivities) return r;
  // Backward sweep: Λ = ∂x_K/∂x_{k+1}; ∂x_K/∂u_k = Λ B_k; Λ ← Λ A_k.
  r.dxK_dU.resize(2 * N, static_cast<Eigen::Index>(K) * n);
  Eigen::MatrixXd Lambda = Eigen::MatrixXd::Identity(2 * N, 2 * N);
  for (int k = K - 1; k >= 0; --k) {
    r.dxK_dU.middleCols(static_cast<Eigen::Index>(k) * n, n).noalias() = Lambda * B_int[k];
    tmpA.noalias() = Lambda * A_int[k];
    Lambda = tmpA;
  }
  r.dxK_dx0 = Lambda;
  return r;
}

}  // namespace flexarm
