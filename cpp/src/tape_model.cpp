// Records the model on the operation tape (tape_model.hpp). Every quantity
// goes through the library's templated implementation, the one behind
// arm.forward_dynamics (dynamics.cpp): position kinematics, the
// composite-inertia mass matrix, the recursive pass and K q + D q̇, with the
// parameters π read as the recording scalar; q̈ comes from a Cholesky
// factorisation and two triangular solves unrolled in the operation order of
// cholesky.hpp (which is double-only).
#include "tape_model.hpp"

#include <Eigen/Core>
#include <stdexcept>
#include <string>
#include <vector>

#include "flexarm/validation.hpp"
#include "mass_matrix_pass.hpp"
#include "recursive_pass.hpp"

namespace flexarm::detail {
namespace {

using Vec = std::vector<Rec>;

Vec inputs(int count) {
  Vec v(count);
  for (auto& r : v) r = Rec::input();
  return v;
}

// The parameters: π (the arm's own as constants, or every entry a tape input)
// and gravity (a constant, or two inputs).
struct Params {
  ArmParameters<Rec> pi;
  bool gravity_input = false;
  Rec gx, gy;
};

Params make_params(const Arm& arm, bool with_parameters) {
  Params p;
  p.pi = arm.parameters().cast<Rec>();
  if (!with_parameters) return p;
  p.gravity_input = true;
  p.gx = Rec::input();
  p.gy = Rec::input();
  for (int k = 0; k < p.pi.size(); ++k) p.pi[k] = Rec::input();
  return p;
}

// The templated passes of the library on the recording scalar, with π read
// from Params. With a gravity input, G = g_x G(e_x) + g_y G(e_y) (the pass is
// linear in the base acceleration −g).
struct Pass {
  const Arm& arm;
  const Params& par;
  Arm arm_x, arm_y;  // the arm under unit gravity along x and y
  PassResult<Rec> res;
  Pass(const Arm& a, const Params& p)
      : arm(a),
        par(p),
        arm_x(p.gravity_input ? a.with_gravity({1.0, 0.0}) : a),
        arm_y(p.gravity_input ? a.with_gravity({0.0, 1.0}) : a) {}

  // M q̈ + h (+ G); frames_ready: res holds the frames of mass_matrix at this q.
  Vec run(const Vec& q, const Vec& qd, const Vec& qdd, bool with_gravity, bool frames_ready = false) {
    Vec out(arm.dof());
    recursive_pass(arm, par.pi, res, q.data(), qd.data(), qdd.data(), with_gravity && !par.gravity_input, out.data(),
                   frames_ready);
    if (with_gravity && par.gravity_input) {
      const Vec zero(arm.dof(), Rec(0.0));
      Vec gx(arm.dof()), gy(arm.dof());
      PassResult<Rec> scratch;
      recursive_pass(arm_x, par.pi, scratch, q.data(), zero.data(), zero.data(), true, gx.data());
      recursive_pass(arm_y, par.pi, scratch, q.data(), zero.data(), zero.data(), true, gy.data());
      for (int j = 0; j < arm.dof(); ++j) out[j] = out[j] + (par.gx * gx[j] + par.gy * gy[j]);
    }
    return out;
  }
  // M(q) from the library's templated composite-inertia routine (fills res's frames).
  std::vector<Vec> mass_matrix(const Vec& q) {
    const int N = arm.dof();
    struct Matrix {
      std::vector<Vec>& m;
      Rec& operator()(int i, int j) { return m[i][j]; }
    };
    std::vector<Vec> M(N, Vec(N));
    Matrix view{M};
    detail::mass_matrix(arm, par.pi, res, q.data(), view);
    return M;
  }
  // The elastic and dissipative forces K q + D q̇ (a geometric level with a
  // nonlinear bending energy adds its correction force here, recorded the same way).
  Vec stiffness_damping(const Vec& q, const Vec& qd) const {
    Vec out(arm.dof());
    stiffness_damping_forces(arm, par.pi, q.data(), qd.data(), out.data());
    return out;
  }
  // Inverse dynamics M q̈ + h + K q + D q̇ + G (the order of dynamics.cpp).
  Vec generalized_force(const Vec& q, const Vec& qd, const Vec& qdd) {
    Vec f = run(q, qd, qdd, true);
    const Vec kd = stiffness_damping(q, qd);
    for (int j = 0; j < arm.dof(); ++j) f[j] += kd[j];
    return f;
  }
};

// M x = b by Cholesky (lower factor), the operation order of dynamics.cpp.
void cholesky_solve(std::vector<Vec>& M, Vec& b) {
  const int N = static_cast<int>(M.size());
  for (int j = 0; j < N; ++j) {
    Rec d = M[j][j];
    for (int k = 0; k < j; ++k) d -= M[j][k] * M[j][k];
    const Rec ljj = sqrt(d);
    M[j][j] = ljj;
    for (int i = j + 1; i < N; ++i) {
      Rec v = M[i][j];
      for (int k = 0; k < j; ++k) v -= M[i][k] * M[j][k];
      M[i][j] = v / ljj;
    }
  }
  for (int i = 0; i < N; ++i) {
    Rec v = b[i];
    for (int k = 0; k < i; ++k) v -= M[i][k] * b[k];
    b[i] = v / M[i][i];
  }
  for (int i = N - 1; i >= 0; --i) {
    Rec v = b[i];
    for (int k = i + 1; k < N; ++k) v -= M[k][i] * b[k];
    b[i] = v / M[i][i];
  }
}

void output(Tape& tape, const Vec& v) {
  for (const Rec& r : v) tape.outputs.push_back(r.node());
}

Vec forward_dynamics(Pass& pass, const Vec& q, const Vec& qd, const Vec& tau) {
  const int N = pass.arm.dof(), n = pass.arm.n_links();
  std::vector<Vec> M = pass.mass_matrix(q);
  const Vec zero(N, Rec(0.0));
  const Vec bias = pass.run(q, qd, zero, true, true);  // the frames of M
  const Vec kd = pass.stiffness_damping(q, qd);
  Vec rhs(N);
  for (int j = 0; j < N; ++j) rhs[j] = -bias[j] - kd[j];
  for (int i = 0; i < n; ++i) rhs[pass.arm.input_index(i)] += tau[i];
  cholesky_solve(M, rhs);
  return rhs;
}

// The exact level's bending energy beyond ½ qᵀ K q (docs/theory.md §19):
// U_c = Σ_i s_EI,i Σ_q ½ W_q a² b² / (1 − b²) (a = w'', b = w' at the Gauss
// nodes, the quadrature of CurvatureQuadrature::correction_energy). kq holds
// K q plus the correction force, so ½ qᵀ kq counted ½ qᵀ F_c, removed here.
Rec exact_curvature_correction(const Arm& arm, const ArmParameters<Rec>& par, const Vec& q, const Vec& kq) {
  Rec e = Rec(0.0);
  for (int i = 0; i < arm.n_links(); ++i) {
    const int m = arm.mode_count(i), k0 = arm.mode_index(i);
    if (m == 0) continue;
    const CurvatureQuadrature& cq = arm.curvature(i);
    const double* P1 = cq.slopes().data();
    const double* P2 = cq.curvatures().data();
    const double* W = cq.weights().data();
    Rec link_energy = Rec(0.0), force_work = Rec(0.0);
    for (int p = 0; p < cq.points(); ++p) {
      Rec b = Rec(0.0), a = Rec(0.0);
      for (int j = 0; j < m; ++j) {
        b += P1[static_cast<std::ptrdiff_t>(p) * m + j] * q[k0 + j];
        a += P2[static_cast<std::ptrdiff_t>(p) * m + j] * q[k0 + j];
      }
      const Rec bb = b * b;
      link_energy += (0.5 * W[p]) * (a * a * bb / (1.0 - bb));
    }
    const auto& K = arm.stiffness_diagonal();
    for (int j = 0; j < m; ++j) force_work += q[k0 + j] * (kq[k0 + j] - par.rigidity_scale(i) * (K[k0 + j] * q[k0 + j]));
    e += par.rigidity_scale(i) * link_energy - 0.5 * force_work;
  }
  return e;
}

// (kinetic, potential) as energy() in dynamics.cpp: T = ½ q̇ᵀ M q̇, the
// elastic ½ qᵀ K q and the gravity potential from the frames of M.
Vec energy(Pass& pass, const Vec& q, const Vec& qd) {
  const Arm& arm = pass.arm;
  const auto& par = pass.par.pi;
  const int N = arm.dof();
  const std::vector<Vec> M = pass.mass_matrix(q);
  Rec kinetic = Rec(0.0);
  for (int i = 0; i < N; ++i) {
    Rec row = Rec(0.0);
    for (int j = 0; j < N; ++j) row += M[i][j] * qd[j];
    kinetic += qd[i] * row;
  }
  kinetic = 0.5 * kinetic;
  const Vec zero(N, Rec(0.0));
  const Vec kq = pass.stiffness_damping(q, zero);
  Rec elastic = Rec(0.0);
  for (int j = 0; j < N; ++j) elastic += q[j] * kq[j];
  elastic = 0.5 * elastic;
  if (arm.exact_geometry()) elastic += exact_curvature_correction(arm, par, q, kq);
  const auto& res = pass.res;
  Rec fx = par.payload_mass() * res.tip.r.x, fy = par.payload_mass() * res.tip.r.y;
  for (int i = 0; i < arm.n_links(); ++i) {
    const LinkModes& lm = arm.modes(i);
    const auto& st = res.links[i];
    const Rec mass = par.density_scale(i) * (lm.mass_per_length() * lm.length());
    const Rec S1 = par.density_scale(i) * (0.5 * lm.mass_per_length() * lm.length() * lm.length());
    const V2<Rec> own = rotate(st.c, st.s, V2<Rec>{S1 - st.sx, st.cw});
    fx += mass * st.r.x + own.x + par.hub_mass(i) * st.r.x;
    fy += mass * st.r.y + own.y + par.hub_mass(i) * st.r.y;
  }
  const Rec gx = pass.par.gravity_input ? pass.par.gx : Rec(arm.gravity().x());
  const Rec gy = pass.par.gravity_input ? pass.par.gy : Rec(arm.gravity().y());
  return {kinetic, elastic - (gx * fx + gy * fy)};
}

// Position of the point x of `link`: r + R [x − ½ δᵀH(x)δ, φ(x)ᵀδ] (kinematics.cpp).
Vec point(Pass& pass, const Vec& q, int link, double x) {
  const Arm& arm = pass.arm;
  position_kinematics(arm, pass.par.pi, pass.res, q.data());
  const auto& st = pass.res.links[link];
  const LinkModes& lm = arm.modes(link);
  const int m = lm.count(), k0 = arm.mode_index(link);
  Eigen::VectorXd phi(m);
  lm.shapes_at(x, 0, phi);
  Rec ax = Rec(x), w = Rec(0.0);
  for (int j = 0; j < m; ++j) w += phi[j] * q[k0 + j];
  if (arm.geometric_stiffening() && m > 0) {
    const Eigen::MatrixXd H = lm.shortening_matrix(x);
    ax = ax - 0.5 * quad(H, q.data() + k0, q.data() + k0, m);
  }
  return {st.r.x + (st.c * ax - st.s * w), st.r.y + (st.s * ax + st.c * w)};
}

}  // namespace

Tape record_model(const Arm& arm, const std::string& what, bool with_parameters, int link, double x) {
  Tape tape;
  TapeScope scope(tape);
  const int N = arm.dof(), n = arm.n_links();
  const bool kinematic = what == "kinematics" || what == "point";
  if (what == "point") {
    if (link < 0 || link >= n)
      invalid("link", std::to_string(link), "a link index from 0 to " + std::to_string(n - 1));
    const double l = arm.link(link).length;
    if (!std::isfinite(x) || x < 0.0 || x > l)
      invalid("x", detail::format_value(x),
              "a distance along link " + std::to_string(link) + " from 0 to its length " + detail::format_value(l));
  }
  // State inputs first, then the parameters (if any).
  const Vec q = inputs(N);
  Vec qd, qdd, tau, xdot;
  if (what == "forward_dynamics") {
    qd = inputs(N);
    tau = inputs(n);
  } else if (what == "inverse_dynamics") {
    qd = inputs(N);
    qdd = inputs(N);
  } else if (what == "implicit_dynamics") {
    qd = inputs(N);
    xdot = inputs(2 * N);
    tau = inputs(n);
  } else if (what == "energy") {
    qd = inputs(N);
  } else if (!kinematic && what != "mass_matrix") {
    invalid("what", "'" + what + "'",
            "one of forward_dynamics, inverse_dynamics, implicit_dynamics, mass_matrix, kinematics, point, energy");
  }
  const Params par = make_params(arm, with_parameters && !kinematic);
  Pass pass(arm, par);
  if (what == "forward_dynamics") {
    output(tape, forward_dynamics(pass, q, qd, tau));
  } else if (what == "inverse_dynamics") {
    output(tape, pass.generalized_force(q, qd, qdd));
  } else if (what == "implicit_dynamics") {
    const Vec acc(xdot.begin() + N, xdot.end());
    Vec f = pass.generalized_force(q, qd, acc);
    for (int i = 0; i < n; ++i) f[arm.input_index(i)] -= tau[i];
    Vec r(2 * N);
    for (int j = 0; j < N; ++j) {
      r[j] = xdot[j] - qd[j];
      r[N + j] = f[j];
    }
    output(tape, r);
  } else if (what == "mass_matrix") {
    for (const Vec& row : pass.mass_matrix(q)) output(tape, row);
  } else if (what == "kinematics") {
    position_kinematics(arm, par.pi, pass.res, q.data());
    Vec out{pass.res.tip.r.x, pass.res.tip.r.y};
    for (int i = 0; i < n; ++i) out.push_back(pass.res.links[i].wl);
    output(tape, out);
  } else if (what == "point") {
    output(tape, point(pass, q, link, x));
  } else {
    output(tape, energy(pass, q, qd));
  }
  tape.prune();
  return tape;
}

}  // namespace flexarm::detail
