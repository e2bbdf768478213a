#include "flexarm/vector_stepper.hpp"

#include <atomic>
#include <cmath>
#include <condition_variable>
#include <functional>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "flexarm/batch.hpp"  // batch_threads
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

// The held torque as the torques of ArmResidual (generalized_alpha): a
// constant, so its state derivatives are zero, as those of simulate()'s
// zero-order-hold table.
JointTorques held_torques(int n, const Eigen::VectorXd* tau) {
  return JointTorques(n, [tau](double, const VectorRef&, const VectorRef&, Eigen::Ref<Eigen::VectorXd> out) {
    out = *tau;
  });
}

// RK4 over the substeps [K dt, (K+1) dt) of one control interval under the
// held torque: the arithmetic of Rk4::step (integrators.cpp), operation for
// operation, so the result is simulate()'s, but on fixed-size vectors of
// D = 2N entries (N <= 12; Eigen::Dynamic beyond) and with forward dynamics
// called directly. A forward-dynamics failure gives NaN, as HeldTorqueSystem.
template <int D>
void rk4_interval(const Arm& arm, Workspace& ws, const Eigen::VectorXd& tau, long first, int substeps, double dt,
                  Eigen::VectorXd& state, long& evaluations, std::string& failure) {
  using V = Eigen::Matrix<double, D, 1>;
  const Eigen::Index N = state.size() / 2;
  V x = state, xs(state.size()), k1(state.size()), k2(state.size()), k3(state.size()), k4(state.size());
  auto f = [&](const V& s, V& k) {
    k.head(N) = s.tail(N);
    try {
      unchecked::forward_dynamics(arm, ws, s.head(N), s.tail(N), tau, k.tail(N));
    } catch (const std::domain_error& e) {
      if (failure.empty()) failure = e.what();
      k.tail(N).setConstant(std::numeric_limits<double>::quiet_NaN());
    }
  };
  for (long K = first; K < first + substeps; ++K) {
    const double h = static_cast<double>(K + 1) * dt - static_cast<double>(K) * dt;
    xs = x;
    f(xs, k1);
    xs = x + (0.5 * h) * k1;
    f(xs, k2);
    xs = x + (0.5 * h) * k2;
    f(xs, k3);
    xs = x + h * k3;
    f(xs, k4);
    x += (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4);
  }
  evaluations += 4L * substeps;
  state = x;
}

using Rk4Interval = void (*)(const Arm&, Workspace&, const Eigen::VectorXd&, long, int, double, Eigen::VectorXd&,
                             long&, std::string&);

Rk4Interval rk4_interval_for(int dof) {
  switch (dof) {
    case 1: return rk4_interval<2>;
    case 2: return rk4_interval<4>;
    case 3: return rk4_interval<6>;
    case 4: return rk4_interval<8>;
    case 5: return rk4_interval<10>;
    case 6: return rk4_interval<12>;
    case 7: return rk4_interval<14>;
    case 8: return rk4_interval<16>;
    case 9: return rk4_interval<18>;
    case 10: return rk4_interval<20>;
    case 11: return rk4_interval<22>;
    case 12: return rk4_interval<24>;
    default: return rk4_interval<Eigen::Dynamic>;
  }
}

bool same_shape(const Arm& a, const std::vector<int>& modes) {
  if (a.n_links() != static_cast<int>(modes.size())) return false;
  for (int i = 0; i < a.n_links(); ++i)
    if (a.mode_count(i) != modes[i]) return false;
  return true;
}

}  // namespace

// generalized_alpha of one copy: its integrator, and the residual of its arm
// under the held torque (a function reading Copy::tau, whose address stays
// fixed: the copies are sized once, in the constructor).
struct VectorStepper::Implicit {
  Implicit(const Arm& arm, Workspace& ws, const Eigen::VectorXd* tau, const GeneralizedAlphaSettings& s,
           NewtonTangent tangent)
      : torques(held_torques(arm.n_links(), tau)), residual(arm, ws, torques, tangent), integrator(arm.dof(), s) {}
  JointTorques torques;
  ArmResidual residual;
  GeneralizedAlpha integrator;
};

VectorStepper::Copy::Copy() = default;
VectorStepper::Copy::~Copy() = default;
VectorStepper::Copy::Copy(Copy&&) noexcept = default;

// Worker threads kept over the steps. run(count, job) calls job(i) for
// every i < count, each once, on the caller and the workers, and returns when
// all calls have returned. Participant t (the caller 0, worker w) owns the
// contiguous block t·count/T … (t+1)·count/T − 1 of the indices and takes
// them in order; a participant whose block is done takes the remaining
// indices of the others' blocks. So a copy is advanced by the same thread
// step after step (its arm, workspace and state stay in that core's cache,
// and two threads write the same cache line only at a block's edge), and a
// worker that the system has not scheduled yet costs no wall time: the
// others do its block. A worker that wakes after the work is gone takes none.
class VectorStepper::Pool {
 public:
  explicit Pool(int threads) : blocks_(static_cast<std::size_t>(threads)) {
    for (int w = 1; w < threads; ++w) workers_.emplace_back([this, w] { loop(w); });
  }
  ~Pool() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    for (auto& t : workers_) t.join();
  }
  int threads() const { return static_cast<int>(blocks_.size()); }
  void run(std::size_t count, const std::function<void(std::size_t)>& job) {
    const std::size_t T = blocks_.size();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (std::size_t t = 0; t < T; ++t) {
        blocks_[t].next.store(t * count / T, std::memory_order_relaxed);
        blocks_[t].end = (t + 1) * count / T;
      }
      job_ = &job;
      ++generation_;
    }
    wake_.notify_all();
    work(job, 0);
    std::unique_lock<std::mutex> lock(mutex_);
    done_.wait(lock, [this] { return in_flight_ == 0; });
    job_ = nullptr;
  }

 private:
  // The indices of a block still to take (padded: each block's counter on its own cache line).
  struct alignas(64) Block {
    std::atomic<std::size_t> next{0};
    std::size_t end = 0;
  };
  void work(const std::function<void(std::size_t)>& job, std::size_t self) {
    const std::size_t T = blocks_.size();
    for (std::size_t b = 0; b < T; ++b) {  // its own block first, then the others'
      Block& block = blocks_[(self + b) % T];
      for (std::size_t i; (i = block.next.fetch_add(1, std::memory_order_relaxed)) < block.end;) job(i);
    }
  }
  void loop(int self) {
    long seen = 0;
    for (;;) {
      const std::function<void(std::size_t)>* job;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
        if (stop_) return;
        seen = generation_;
        if (!job_) continue;  // that step is over already
        job = job_;
        ++in_flight_;
      }
      work(*job, static_cast<std::size_t>(self));
      {
        std::lock_guard<std::mutex> lock(mutex_);
        --in_flight_;
      }
      done_.notify_one();
    }
  }

  std::vector<Block> blocks_;
  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  const std::function<void(std::size_t)>* job_ = nullptr;
  long generation_ = 0;
  int in_flight_ = 0;
  bool stop_ = false;
};

VectorStepper::~VectorStepper() = default;
VectorStepper::VectorStepper(VectorStepper&&) noexcept = default;
VectorStepper& VectorStepper::operator=(VectorStepper&&) noexcept = default;

VectorStepper::VectorStepper(const Arm& shape, int copies, VectorStepperOptions options)
    : options_(std::move(options)), n_(shape.n_links()), dof_(shape.dof()) {
  require_positive("control_dt", options_.control_dt);
  if (copies < 1) invalid("num_envs", std::to_string(copies), "a whole number >= 1");
  if (options_.method == Method::generalized_alpha) (void)GeneralizedAlphaParameters(options_.rho_inf);  // checks it
  if (options_.method == Method::exponential_rosenbrock || options_.method == Method::rk8)
    invalid("method", "'" + method_name(options_.method) + "'",
            "'rk4', 'semi_implicit_euler', 'generalized_alpha' or 'dopri5' for stepped environments (the exponential "
            "method and rk8 serve simulate()'s tolerance mode and long fixed-step runs)");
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
  // The choice depends on the arm alone (immutable): a copy restarted with the same arm keeps it.
  const bool chosen = substeps == 0;
  if (chosen && c.chosen_for == arm.get()) {
    substeps = c.substeps;
  } else if (chosen) {
    if (options_.method == Method::dopri5) {
      substeps = 1;
    } else {
      // generalized_alpha has no stability limit: the rk4 rule gives its substep (the same resolution).
      const Method rule = options_.method == Method::generalized_alpha ? Method::rk4 : options_.method;
      const double limit =
          options_.safety * stable_step(*arm, JointTorques(std::vector<TorqueInput>(n_, Constant{})), rule);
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
  c.chosen_for = chosen ? c.arm.get() : nullptr;
  c.control_steps = 0;
  c.evaluations = 0;
  c.status = ok;
  c.error.clear();
  if (options_.method == Method::dopri5) {
    AdaptiveSettings s;
    s.rtol = options_.rtol;
    s.atol = options_.atol;
    c.adaptive = std::make_unique<DormandPrince54>(dof_, s);
  } else if (options_.method == Method::generalized_alpha) {
    const SimulationOptions defaults;  // simulate()'s Newton settings
    GeneralizedAlphaSettings s;
    s.rho_inf = options_.rho_inf;
    s.tolerance = defaults.newton_tolerance;
    s.increment_tolerance = defaults.newton_increment_tolerance;
    s.jacobian_update = defaults.jacobian_update;
    c.implicit = std::make_unique<Implicit>(*c.arm, *c.ws, &c.tau, s, options_.tangent);
  } else if (options_.method == Method::semi_implicit_euler && !c.euler) {  // rk4: buffers on the stack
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
  const double h = options_.control_dt;
  if (options_.method == Method::generalized_alpha) {
    advance_implicit(c);
    return;
  }
  HeldTorqueSystem system(arm, *c.ws, c.tau);
  if (options_.method == Method::dopri5) {
    double t = static_cast<double>(c.control_steps) * h;
    const double target = static_cast<double>(c.control_steps + 1) * h;
    // The torque switches at every control time: a breakpoint for the pair.
    c.adaptive->advance(system, t, target, c.x, true);
  } else {
    // The global grid t_K = K (h/m) of simulate(dt = h/m): same step sizes.
    const double dt = h / c.substeps;
    const long first = c.control_steps * c.substeps;
    if (options_.method == Method::rk4) {
      rk4_interval_for(dof_)(arm, *c.ws, c.tau, first, c.substeps, dt, c.x, system.evaluations, system.failure);
    } else {
      for (long K = first; K < first + c.substeps; ++K) {
        const double ta = static_cast<double>(K) * dt, tb = static_cast<double>(K + 1) * dt;
        c.euler->step(system, ta, tb - ta, c.x, K + 1 == first + c.substeps);
      }
    }
  }
  c.evaluations += system.evaluations;
  ++c.control_steps;
  check_divergence(c, system.failure);
}

// generalized_alpha over one control interval: restarted at its start with
// the new held torque (simulate() restarts at every breakpoint), m steps on
// the global grid, the last one ending on the breakpoint.
void VectorStepper::advance_implicit(Copy& c) {
  Implicit& im = *c.implicit;
  const double h = options_.control_dt, dt = h / c.substeps;
  const long first = c.control_steps * c.substeps;
  const long before = im.residual.evaluations;
  im.integrator.initialize(im.residual, static_cast<double>(first) * dt, c.x.head(dof_), c.x.tail(dof_));
  for (long K = first; K < first + c.substeps; ++K) {
    const double ta = static_cast<double>(K) * dt, tb = static_cast<double>(K + 1) * dt;
    im.integrator.step(im.residual, ta, tb - ta, K + 1 == first + c.substeps);
  }
  c.x.head(dof_) = im.integrator.q();
  c.x.tail(dof_) = im.integrator.qd();
  c.evaluations += im.residual.evaluations - before;
  ++c.control_steps;
  check_divergence(c, "");
}

void VectorStepper::check_divergence(Copy& c, const std::string& failure) {
  const double h = options_.control_dt;
  const bool finite = c.x.allFinite();
  if (finite && c.x.cwiseAbs().maxCoeff() <= options_.divergence_bound) return;
  c.status = diverged;
  std::string reason = std::string(finite ? "the state left |q|, |qd| <= " + detail::format_value(options_.divergence_bound)
                                          : std::string("the state became non-finite (NaN or inf)")) +
                       " during the control step ending at t = " +
                       detail::format_value(static_cast<double>(c.control_steps) * h) + " s with method " +
                       method_name(options_.method);
  if (options_.method != Method::dopri5) reason += " and substep " + detail::format_value(h / c.substeps) + " s";
  reason += ": the integration diverged (a smaller substep_safety, method='dopri5', or smaller torques)";
  if (!failure.empty()) reason += " (forward dynamics: " + failure + ")";
  c.error = reason;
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
  step(tau, active, nullptr);
}

void VectorStepper::step(const Eigen::Ref<const RowMatrix>& tau, const std::vector<char>& active,
                         const std::function<void(int)>& after) {
  if (tau.rows() != copies() || tau.cols() != n_)
    invalid("tau", "an array of shape (" + std::to_string(tau.rows()) + ", " + std::to_string(tau.cols()) + ")",
            "shape (" + std::to_string(copies()) + ", " + std::to_string(n_) + "): one torque per joint and copy");
  if (!active.empty() && active.size() != copies_.size())
    invalid("active", std::to_string(active.size()) + " flags", "one flag per copy (" + std::to_string(copies()) + ")");
  todo_.clear();  // keeps its capacity: no allocation after the first step
  for (int k = 0; k < copies(); ++k) {
    if (!active.empty() && !active[static_cast<std::size_t>(k)]) continue;
    if (copies_[static_cast<std::size_t>(k)].status != ok) continue;
    if (!tau.row(k).allFinite())
      invalid("tau[" + std::to_string(k) + "]", "a non-finite torque (NaN or inf)", "finite torques [N m]");
    todo_.push_back(k);
  }
  // Each copy owns its arm, workspace and state, and writes only its own
  // output row. An integrator's own error (dopri5: step size underflow, too
  // many steps; generalized_alpha: Newton failed) stops that copy like a divergence.
  const std::function<void(std::size_t)> run = [&](std::size_t i) {
    const int k = todo_[i];
    Copy& c = copies_[static_cast<std::size_t>(k)];
    try {
      advance(c, tau.row(k));
    } catch (const std::exception& e) {
      c.status = diverged;
      c.error = std::string("the integration failed in the control step ending at t = ") +
                detail::format_value(static_cast<double>(c.control_steps + 1) * options_.control_dt) + " s: " + e.what();
      c.x.setConstant(std::numeric_limits<double>::quiet_NaN());
    } catch (...) {
      c.status = diverged;
      c.error = "the integration failed (an exception that is not a std::exception)";
      c.x.setConstant(std::numeric_limits<double>::quiet_NaN());
    }
    try {
      record(c, k);
    } catch (const std::exception& e) {  // e.g. the exact geometry's |w'| >= 1 in the kinematics
      c.status = diverged;
      c.error = std::string("the outputs failed after the control step ending at t = ") +
                detail::format_value(static_cast<double>(c.control_steps) * options_.control_dt) + " s: " + e.what();
      record(c, k);  // NaN rows of a diverged copy: no kinematics
    }
    if (after) after(k);
  };
  if (batch_threads(options_.threads, todo_.size()) <= 1) {
    for (std::size_t i = 0; i < todo_.size(); ++i) run(i);  // no thread for one worker
    return;
  }
  if (!pool_) pool_ = std::make_unique<Pool>(batch_threads(options_.threads, copies_.size()));
  pool_->run(todo_.size(), run);
}

}  // namespace flexarm
