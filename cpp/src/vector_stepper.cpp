#include "flexarm/vector_stepper.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "flexarm/batch.hpp"
#include "flexarm/dynamics.hpp"
#include "flexarm/torque_inputs.hpp"
#include "flexarm/validation.hpp"
#include "recursive_state.hpp"

namespace flexarm {

namespace {

// q̈ of the arm under a torque held constant (the hold value of the current
// interval), inputs checked once at reset. A forward-dynamics failure (M(q)
// not factorisable once the state has blown up) gives NaN, so that the
// divergence check stops the copy with the reason kept.
class HeldTorqueSystem final : public SecondOrderSystem {
 public:
  HeldTorqueSystem(const Arm& arm, Workspace& ws, const Eigen::VectorXd& tau) : arm_(arm), ws_(ws), tau_(tau) {}
  int dof() const override { return arm_.dof(); }
  void acceleration(double /*t*/, const VectorRef& q, const VectorRef& qd, Eigen::Ref<Eigen::VectorXd> qdd) override {
    ++evaluations;
    try {
      unchecked::forward_dynamics(arm_, ws_, q, qd, tau_, qdd);
    } catch (const std::domain_error& e) {
      if (failure.empty()) failure = e.what();
      qdd.setConstant(std::numeric_limits<double>::quiet_NaN());
    }
  }
  long evaluations = 0;
  std::string failure;

 private:
  const Arm& arm_;
  Workspace& ws_;
  const Eigen::VectorXd& tau_;
};

bool same_shape(const Arm& a, const std::vector<int>& modes) {
  if (a.n_links() != static_cast<int>(modes.size())) return false;
  for (int i = 0; i < a.n_links(); ++i)
    if (a.mode_count(i) != modes[i]) return false;
  return true;
}

}  // namespace

VectorStepper::VectorStepper(const Arm& shape, int copies, VectorStepperOptions options)
    : options_(std::move(options)), n_(shape.n_links()), dof_(shape.dof()) {
  require_positive("control_dt", options_.control_dt);
  if (copies < 1) invalid("num_envs", std::to_string(copies), "a whole number >= 1");
  if (options_.method == Method::generalized_alpha)
    invalid("method", "'generalized_alpha'", "'rk4', 'semi_implicit_euler' or 'dopri5'");
  if (!(options_.safety > 0.0 && options_.safety <= 1.0))
    invalid("substep_safety", detail::format_value(options_.safety), "a factor in (0, 1] of the stable step");
  if (options_.method == Method::dopri5) {
    require_positive("rtol", options_.rtol);
    require_positive("atol", options_.atol);
  }
  batch_threads(options_.threads, 1);  // checks threads >= 0
  for (std::size_t s = 0; s < options_.strain.size(); ++s) {
    const StrainPoint& p = options_.strain[s];
    const std::string name = "strain[" + std::to_string(s) + "]";
    if (p.link < 0 || p.link >= n_)
      invalid(name + ".link", std::to_string(p.link), "a link index from 0 to " + std::to_string(n_ - 1));
    const double l = shape.link(p.link).length;
    if (!(p.x >= 0.0 && p.x <= l))
      invalid(name + ".x", detail::format_value(p.x), "a point on the link, 0 <= x <= " + detail::format_value(l) + " m");
    require_positive(name + ".depth", p.depth);
  }
  for (int i = 0; i < n_; ++i) mode_counts_.push_back(shape.mode_count(i));
  copies_.resize(static_cast<std::size_t>(copies));
  outputs_ = RowMatrix::Zero(copies, width());
}

const Arm& VectorStepper::arm(int k) const {
  const Copy& c = copies_.at(k);
  if (!c.arm) invalid("copy", std::to_string(k), "a copy that has been reset");
  return *c.arm;
}

void VectorStepper::reset(int k, std::shared_ptr<const Arm> arm, const VectorRef& q, const VectorRef& qd,
                          int substeps) {
  if (k < 0 || k >= copies()) invalid("copy", std::to_string(k), "an index from 0 to " + std::to_string(copies() - 1));
  if (!arm) invalid("arm", "nothing", "an Arm");
  if (!same_shape(*arm, mode_counts_))
    invalid("arm", "an arm of " + std::to_string(arm->n_links()) + " links and " + std::to_string(arm->dof()) +
                       " coordinates",
            "the shape of the environment's model (" + std::to_string(n_) + " links, " + std::to_string(dof_) +
                " coordinates): randomise parameters, not the number of links or modes");
  require_vector("q", q, dof_);
  require_vector("qd", qd, dof_);
  if (substeps < 0) invalid("substeps", std::to_string(substeps), "a whole number >= 1, or 0 to choose it");
  Copy& c = copies_[static_cast<std::size_t>(k)];
  if (substeps == 0) {
    if (options_.method == Method::dopri5) {
      substeps = 1;
    } else {
      const double limit =
          options_.safety * stable_step(*arm, JointTorques(std::vector<TorqueInput>(n_, Constant{})), options_.method);
      const double m = std::isfinite(limit) ? std::ceil(options_.control_dt / limit * (1.0 - 1e-12)) : 1.0;
      if (!(m <= 1e6))
        invalid("control_dt", detail::format_value(options_.control_dt),
                "a control step of at most 1e6 stable substeps (" + detail::format_value(limit) + " s each)");
      substeps = std::max(1, static_cast<int>(m));
    }
  }
  if (!c.ws || !c.ws->fits(*arm)) c.ws = std::make_unique<Workspace>(*arm);
  c.arm = std::move(arm);
  c.x.resize(2 * dof_);
  c.x.head(dof_) = q;
  c.x.tail(dof_) = qd;
  c.tau = Eigen::VectorXd::Zero(n_);
  c.qdd.resize(dof_);
  c.substeps = substeps;
  c.control_steps = 0;
  c.evaluations = 0;
  c.status = ok;
  c.error.clear();
  if (options_.method == Method::dopri5) {
    AdaptiveSettings s;
    s.rtol = options_.rtol;
    s.atol = options_.atol;
    c.adaptive = std::make_unique<DormandPrince54>(dof_, s);
  } else if (options_.method == Method::rk4) {
    if (!c.rk4) c.rk4 = std::make_unique<Rk4>(dof_);
  } else if (!c.euler) {
    c.euler = std::make_unique<SemiImplicitEuler>(dof_);
  }
  // Strain rows: ε_s = (depth_s/2) Σ_j φ_j''(x_s) δ_j of the copy's own modes.
  const auto S = static_cast<Eigen::Index>(options_.strain.size());
  c.strain_rows = Eigen::MatrixXd::Zero(S, dof_);
  for (Eigen::Index s = 0; s < S; ++s) {
    const StrainPoint& p = options_.strain[static_cast<std::size_t>(s)];
    const int m = c.arm->mode_count(p.link);
    if (m == 0) continue;
    Eigen::VectorXd curvature(m);
    c.arm->modes(p.link).shapes_at(p.x, 2, curvature);
    c.strain_rows.row(s).segment(c.arm->mode_index(p.link), m) = 0.5 * p.depth * curvature.transpose();
  }
  if (!c.x.allFinite()) invalid("q", "a non-finite state", "finite q and qd");
  record(c, k);
}

void VectorStepper::advance(Copy& c, const Eigen::Ref<const Eigen::RowVectorXd>& tau) {
  const Arm& arm = *c.arm;
  c.tau = tau.transpose();
  if (options_.clip_torques) {
    const Eigen::VectorXd limit = arm.torque_limits();
    c.tau = c.tau.cwiseMax(-limit).cwiseMin(limit);
  }
  HeldTorqueSystem system(arm, *c.ws, c.tau);
  const double h = options_.control_dt;
  if (options_.method == Method::dopri5) {
    double t = static_cast<double>(c.control_steps) * h;
    const double target = static_cast<double>(c.control_steps + 1) * h;
    // The torque switches at every control time: a breakpoint for the pair.
    c.adaptive->advance(system, t, target, c.x, true);
  } else {
    // The global grid t_K = K (h/m) of simulate(dt = h/m): same step sizes.
    const double dt = h / c.substeps;
    const long first = c.control_steps * c.substeps;
    for (long K = first; K < first + c.substeps; ++K) {
      const double ta = static_cast<double>(K) * dt, tb = static_cast<double>(K + 1) * dt;
      if (options_.method == Method::rk4)
        c.rk4->step(system, ta, tb - ta, c.x, K + 1 == first + c.substeps);
      else
        c.euler->step(system, ta, tb - ta, c.x, K + 1 == first + c.substeps);
    }
  }
  c.evaluations += system.evaluations;
  ++c.control_steps;
  const bool finite = c.x.allFinite();
  if (!finite || c.x.cwiseAbs().maxCoeff() > options_.divergence_bound) {
    c.status = diverged;
    std::string reason = std::string(finite ? "the state left |q|, |qd| <= " + detail::format_value(options_.divergence_bound)
                                            : std::string("the state became non-finite (NaN or inf)")) +
                         " during the control step ending at t = " +
                         detail::format_value(static_cast<double>(c.control_steps) * h) + " s with method " +
                         method_name(options_.method);
    if (options_.method != Method::dopri5)
      reason += " and substep " + detail::format_value(h / c.substeps) + " s";
    reason += ": the integration diverged (a smaller substep_safety, method='dopri5', or smaller torques)";
    if (!system.failure.empty()) reason += " (forward dynamics: " + system.failure + ")";
    c.error = reason;
  }
}

void VectorStepper::record(Copy& c, Eigen::Index row) {
  const Arm& arm = *c.arm;
  const int N = dof_, n = n_;
  auto out = outputs_.row(row);
  out.segment(0, 2 * N) = c.x.transpose();
  out.segment(2 * N, n) = c.tau.transpose();
  if (c.status == diverged || !c.x.allFinite()) {
    out.tail(width() - 2 * N - n).setConstant(std::numeric_limits<double>::quiet_NaN());
    return;
  }
  const auto q = c.x.head(N), qd = c.x.tail(N);
  unchecked::position_kinematics(arm, *c.ws, q);
  Eigen::Index col = 2 * N + n;
  out[col] = c.ws->pass().tip.r.x;  // the position pass leaves the end effector here
  out[col + 1] = c.ws->pass().tip.r.y;
  col += 2;
  for (int i = 0; i < n; ++i) {
    const int m = arm.mode_count(i), j0 = arm.mode_index(i);
    const auto& phi = arm.modes(i).tip_value();
    out[col + i] = m ? phi.dot(q.segment(j0, m)) : 0.0;
    out[col + n + i] = m ? phi.dot(qd.segment(j0, m)) : 0.0;
  }
  col += 2 * n;
  if (c.strain_rows.rows() > 0) out.segment(col, c.strain_rows.rows()) = (c.strain_rows * q).transpose();
}

void VectorStepper::step(const Eigen::Ref<const RowMatrix>& tau, const std::vector<char>& active) {
  if (tau.rows() != copies() || tau.cols() != n_)
    invalid("tau", "an array of shape (" + std::to_string(tau.rows()) + ", " + std::to_string(tau.cols()) + ")",
            "shape (" + std::to_string(copies()) + ", " + std::to_string(n_) + "): one torque per joint and copy");
  if (!active.empty() && active.size() != copies_.size())
    invalid("active", std::to_string(active.size()) + " flags", "one flag per copy (" + std::to_string(copies()) + ")");
  std::vector<int> todo;
  todo.reserve(copies_.size());
  for (int k = 0; k < copies(); ++k) {
    if (!active.empty() && !active[static_cast<std::size_t>(k)]) continue;
    if (copies_[static_cast<std::size_t>(k)].status != ok) continue;
    if (!tau.row(k).allFinite())
      invalid("tau[" + std::to_string(k) + "]", "a non-finite torque (NaN or inf)", "finite torques [N m]");
    todo.push_back(k);
  }
  // Each copy owns its arm, workspace and state, and writes only its own
  // output row. An integrator's own error (dopri5: step size underflow, too
  // many steps) stops that copy like a divergence.
  auto run = [&](std::size_t i) {
    const int k = todo[i];
    Copy& c = copies_[static_cast<std::size_t>(k)];
    try {
      advance(c, tau.row(k));
    } catch (const std::exception& e) {
      c.status = diverged;
      c.error = std::string("the integration failed in the control step ending at t = ") +
                detail::format_value(static_cast<double>(c.control_steps + 1) * options_.control_dt) + " s: " + e.what();
      c.x.setConstant(std::numeric_limits<double>::quiet_NaN());
    }
    record(c, k);
  };
  BatchOptions pool;
  pool.threads = options_.threads;
  if (batch_threads(options_.threads, todo.size()) <= 1) {
    for (std::size_t i = 0; i < todo.size(); ++i) run(i);  // no thread to start for one worker
    return;
  }
  const std::vector<std::string> errors =
      run_cases(todo.size(), [&](std::size_t i, int, const std::atomic<bool>&) { run(i); }, pool);
  for (std::size_t i = 0; i < todo.size(); ++i)
    if (!errors[i].empty()) {
      Copy& c = copies_[static_cast<std::size_t>(todo[i])];
      c.status = diverged;
      c.error = errors[i];
    }
}

}  // namespace flexarm
