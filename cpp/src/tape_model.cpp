// Records the model on the operation tape (tape_model.hpp). Every quantity
// goes through the templated recursive pass of arm.forward_dynamics and
// arm.inverse_dynamics (recursive_pass.hpp); M is assembled from its columns
// M e_k = pass(q, 0, e_k) (constant folding keeps only what e_k touches,
// hash-consing shares the frames between the columns), and q̈ comes from an
// unrolled Cholesky solve in the same operation order as dynamics.cpp.
#include "tape_model.hpp"

#include <Eigen/Core>
#include <stdexcept>
#include <string>
#include <vector>

#include "flexarm/validation.hpp"
#include "recursive_pass.hpp"

namespace flexarm::detail {
namespace {

using Vec = std::vector<Rec>;

Vec inputs(int count) {
  Vec v(count);
  for (auto& r : v) r = Rec::input();
  return v;
}

// The coefficients at the edge of the pass: gravity, K and D diagonals.
struct Edge {
  bool gravity_input = false;
  Rec gx, gy;
  Vec k, d;  // diagonals of K and D
};

Edge make_edge(const Arm& arm, bool with_parameters) {
  const int N = arm.dof(), n = arm.n_links();
  Edge e;
  e.k.resize(N);
  e.d.resize(N);
  const auto& K = arm.stiffness_diagonal();
  const auto& D = arm.damping_diagonal();
  if (!with_parameters) {
    for (int j = 0; j < N; ++j) {
      e.k[j] = Rec(K[j]);
      e.d[j] = Rec(D[j]);
    }
    return e;
  }
  e.gravity_input = true;
  e.gx = Rec::input();
  e.gy = Rec::input();
  Vec friction = inputs(n), modal = inputs(N - n), scale = inputs(n);
  for (int i = 0; i < n; ++i) {
    e.d[i] = friction[i];
    e.k[i] = Rec(K[i]);  // zero: the joints have no spring
    for (int j = 0; j < arm.mode_count(i); ++j) {
      const int a = arm.mode_index(i) + j;
      e.d[a] = modal[a - n];
      e.k[a] = scale[i] * K[a];
    }
  }
  return e;
}

// The pass out = M q̈ + h (+ G): with a gravity input, G = g_x G(e_x) + g_y G(e_y)
// (the pass is linear in the base acceleration −g).
struct Pass {
  const Arm& arm;
  const Edge& edge;
  Arm arm_x, arm_y;  // the arm under unit gravity along x and y
  PassResult<Rec> res;
  Pass(const Arm& a, const Edge& e)
      : arm(a),
        edge(e),
        arm_x(e.gravity_input ? a.with_gravity({1.0, 0.0}) : a),
        arm_y(e.gravity_input ? a.with_gravity({0.0, 1.0}) : a) {}

  Vec run(const Vec& q, const Vec& qd, const Vec& qdd, bool with_gravity) {
    Vec out(arm.dof());
    recursive_pass(arm, res, q.data(), qd.data(), qdd.data(), with_gravity && !edge.gravity_input, out.data());
    if (with_gravity && edge.gravity_input) {
      const Vec zero(arm.dof(), Rec(0.0));
      Vec gx(arm.dof()), gy(arm.dof());
      PassResult<Rec> scratch;
      recursive_pass(arm_x, scratch, q.data(), zero.data(), zero.data(), true, gx.data());
      recursive_pass(arm_y, scratch, q.data(), zero.data(), zero.data(), true, gy.data());
      for (int j = 0; j < arm.dof(); ++j) out[j] = out[j] + (edge.gx * gx[j] + edge.gy * gy[j]);
    }
    return out;
  }
  // M from its columns, lower triangle mirrored (exactly symmetric).
  std::vector<Vec> mass_matrix(const Vec& q) {
    const int N = arm.dof();
    const Vec zero(N, Rec(0.0));
    std::vector<Vec> M(N, Vec(N));
    for (int k = 0; k < N; ++k) {
      Vec e = zero;
      e[k] = Rec(1.0);
      const Vec col = run(q, zero, e, false);
      for (int i = k; i < N; ++i) M[i][k] = M[k][i] = col[i];
    }
    return M;
  }
  // The elastic force K q, added to f (a geometric level with a nonlinear
  // bending energy adds its correction force here, recorded the same way).
  void add_elastic_force(const Vec& q, Vec& f) const {
    for (int j = 0; j < arm.dof(); ++j) f[j] += edge.k[j] * q[j];
  }
  // Inverse dynamics M q̈ + h + K q + D q̇ + G.
  Vec generalized_force(const Vec& q, const Vec& qd, const Vec& qdd) {
    Vec f = run(q, qd, qdd, true);
    Vec e(arm.dof(), Rec(0.0));
    add_elastic_force(q, e);
    for (int j = 0; j < arm.dof(); ++j) f[j] = f[j] + (e[j] + edge.d[j] * qd[j]);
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
  const Vec bias = pass.run(q, qd, zero, true);
  Vec elastic(N, Rec(0.0));
  pass.add_elastic_force(q, elastic);
  Vec rhs(N);
  for (int j = 0; j < N; ++j) rhs[j] = -bias[j] - elastic[j] - pass.edge.d[j] * qd[j];
  for (int i = 0; i < n; ++i) rhs[i] += tau[i];
  cholesky_solve(M, rhs);
  return rhs;
}

// (kinetic, potential): T = ½ q̇ᵀ (M q̇) with M q̇ = pass(q, 0, q̇); the
// potential as energy() in dynamics.cpp, from the pass's frames.
Vec energy(Pass& pass, const Vec& q, const Vec& qd) {
  const Arm& arm = pass.arm;
  const int N = arm.dof();
  const Vec zero(N, Rec(0.0));
  const Vec Mqd = pass.run(q, zero, qd, false);
  Rec kinetic = Rec(0.0);
  for (int j = 0; j < N; ++j) kinetic += qd[j] * Mqd[j];
  kinetic = 0.5 * kinetic;
  Rec elastic = Rec(0.0);
  for (int j = 0; j < N; ++j) elastic += q[j] * (pass.edge.k[j] * q[j]);
  elastic = 0.5 * elastic;
  const auto& res = pass.res;  // frames of the pass just run
  const double mp = arm.payload().mass;
  Rec fx = mp * res.tip.r.x, fy = mp * res.tip.r.y;
  for (int i = 0; i < arm.n_links(); ++i) {
    const LinkModes& lm = arm.modes(i);
    const auto& st = res.links[i];
    const double rho = lm.mass_per_length(), l = lm.length(), mh = arm.hub(i).mass;
    const Rec ux = 0.5 * rho * l * l - st.sx, uy = st.cw;
    fx += rho * l * st.r.x + (st.c * ux - st.s * uy) + mh * st.r.x;
    fy += rho * l * st.r.y + (st.s * ux + st.c * uy) + mh * st.r.y;
  }
  const Rec gx = pass.edge.gravity_input ? pass.edge.gx : Rec(arm.gravity().x());
  const Rec gy = pass.edge.gravity_input ? pass.edge.gy : Rec(arm.gravity().y());
  return {kinetic, elastic - (gx * fx + gy * fy)};
}

// Position of the point x of `link`: r + R [x − ½ δᵀH(x)δ, φ(x)ᵀδ] (kinematics.cpp).
Vec point(Pass& pass, const Vec& q, int link, double x) {
  const Arm& arm = pass.arm;
  const Vec zero(arm.dof(), Rec(0.0));
  pass.run(q, zero, zero, false);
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
  const Edge edge = make_edge(arm, with_parameters && !kinematic);
  Pass pass(arm, edge);
  if (what == "forward_dynamics") {
    output(tape, forward_dynamics(pass, q, qd, tau));
  } else if (what == "inverse_dynamics") {
    output(tape, pass.generalized_force(q, qd, qdd));
  } else if (what == "implicit_dynamics") {
    const Vec acc(xdot.begin() + N, xdot.end());
    Vec f = pass.generalized_force(q, qd, acc);
    for (int i = 0; i < n; ++i) f[i] -= tau[i];
    Vec r(2 * N);
    for (int j = 0; j < N; ++j) {
      r[j] = xdot[j] - qd[j];
      r[N + j] = f[j];
    }
    output(tape, r);
  } else if (what == "mass_matrix") {
    for (const Vec& row : pass.mass_matrix(q)) output(tape, row);
  } else if (what == "kinematics") {
    const Vec zero(N, Rec(0.0));
    pass.run(q, zero, zero, false);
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
