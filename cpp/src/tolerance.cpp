#include "flexarm/tolerance.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "flexarm/validation.hpp"

namespace flexarm {

double default_output_spacing(double t_end) { return t_end < 0.1 ? t_end / 100.0 : 1e-3; }

double output_spacing(double t_end, double output_dt) {
  require_positive("t_end", t_end);
  if (!(output_dt >= 0.0) || !std::isfinite(output_dt))
    invalid("output_dt", detail::format_value(output_dt), "an output spacing > 0 [s] (or none for the default)");
  const double h = output_dt > 0.0 ? output_dt : default_output_spacing(t_end);
  if (h > t_end)
    invalid("output_dt", detail::format_value(output_dt), "an output spacing <= t_end = " + detail::format_value(t_end));
  // The largest spacing <= h that divides t_end; a spacing within 1e-5 of one that divides it
  // is that one (0.0333333 over 0.1 s is 1/30, not 1/40).
  const double ratio = t_end / h, nearest = std::round(ratio);
  if (nearest >= 1.0 && std::abs(ratio - nearest) <= 1e-5 * nearest) return t_end / nearest;
  return t_end / static_cast<double>(step_count(t_end, h));
}

std::vector<std::string> error_signal_names(int n) {
  std::vector<std::string> names;
  for (int i = 0; i < n; ++i) names.push_back("theta[" + std::to_string(i) + "]");
  for (int i = 0; i < n; ++i) names.push_back("tip_deflection[" + std::to_string(i) + "]");
  names.emplace_back("end_effector_x");
  names.emplace_back("end_effector_y");
  for (int i = 0; i < n; ++i) names.push_back("tau[" + std::to_string(i) + "]");
  return names;
}

RowMatrix error_signals(const Trajectory& tr) {
  const auto n = tr.tau.cols(), K = tr.t.size();
  RowMatrix y(K, 3 * n + 2);
  y.leftCols(n) = tr.q.leftCols(n);
  y.middleCols(n, n) = tr.tip_deflections;
  y.middleCols(2 * n, 2) = tr.end_effector;
  y.rightCols(n) = tr.tau;
  return y;
}

Eigen::VectorXd error_signal_floors(int n, const SimulationOptions& o) {
  Eigen::VectorXd f(3 * n + 2);
  f.head(n).setConstant(o.angle_floor);
  f.segment(n, n + 2).setConstant(o.length_floor);
  f.tail(n).setConstant(o.torque_floor);
  return f;
}

std::vector<std::string> error_signal_names(const Arm& arm) {
  std::vector<std::string> names = error_signal_names(arm.n_links());
  for (int i : arm.elastic_joints()) names.push_back("q_m[" + std::to_string(i) + "]");
  for (int i : arm.elastic_joints()) names.push_back("torsion[" + std::to_string(i) + "]");
  return names;
}

RowMatrix error_signals(const Arm& arm, const Trajectory& tr) {
  const RowMatrix rigid = error_signals(tr);
  const auto& joints = arm.elastic_joints();
  const auto e = static_cast<Eigen::Index>(joints.size());
  if (e == 0) return rigid;
  RowMatrix y(rigid.rows(), rigid.cols() + 2 * e);
  y.leftCols(rigid.cols()) = rigid;
  for (Eigen::Index c = 0; c < e; ++c) {
    const int i = joints[static_cast<std::size_t>(c)], m = arm.motor_index(i);
    y.col(rigid.cols() + c) = tr.q.col(m);
    y.col(rigid.cols() + e + c) = arm.elastic_joint(i).stiffness * (tr.q.col(m) - tr.q.col(i));
  }
  return y;
}

Eigen::VectorXd error_signal_floors(const Arm& arm, const SimulationOptions& o) {
  const Eigen::VectorXd rigid = error_signal_floors(arm.n_links(), o);
  const auto e = static_cast<Eigen::Index>(arm.elastic_joints().size());
  Eigen::VectorXd f(rigid.size() + 2 * e);
  f.head(rigid.size()) = rigid;
  f.segment(rigid.size(), e).setConstant(o.angle_floor);
  f.tail(e).setConstant(o.torque_floor);
  return f;
}

namespace {

int method_order(Method m) {
  switch (m) {
    case Method::rk4: return 4;
    case Method::rk8: return 8;
    case Method::generalized_alpha: return 2;
    case Method::semi_implicit_euler: return 1;
    case Method::exponential_rosenbrock: return 3;
    default: return 0;
  }
}

// Richardson's estimate of the finest run's global error from the last three
// runs cc, c, f (k_cc < k_c < k_f), signal by signal: with e(k) ≈ C k^−p,
//   D_1 = max|y_c − y_cc| ≈ C (k_cc^−p − k_c^−p),  D_2 = max|y_f − y_c| ≈ C (k_c^−p − k_f^−p);
// the observed order p_obs solves D_1/D_2 = (k_cc^−p − k_c^−p)/(k_c^−p − k_f^−p) and the
// estimate is D_2 / ((k_f/k_c)^p_e − 1) with p_e = p_obs clamped to [0.5, p]: a
// run still outside the asymptotic range (slower convergence than the method's
// order, e.g. a fast mode whose damping by the method saturates) gives a larger,
// conservative estimate and a smaller predicted step.
double difference_ratio(double p, double kcc, double kc, double kf) {
  return (std::pow(kcc, -p) - std::pow(kc, -p)) / (std::pow(kc, -p) - std::pow(kf, -p));
}

// p_e of one signal (see above); p when D_2 is at round-off level.
double effective_order(double d1, double d2, double scale, int p, double kcc, double kc, double kf) {
  if (!(d2 > 1e-13 * scale)) return p;
  const double observed = d1 / d2;
  if (!(observed > difference_ratio(0.5, kcc, kc, kf))) return 0.5;
  if (observed >= difference_ratio(p, kcc, kc, kf)) return p;
  double lo = 0.5, hi = p;  // the ratio rises with the order
  for (int i = 0; i < 40; ++i) {
    const double mid = 0.5 * (lo + hi);
    (difference_ratio(mid, kcc, kc, kf) < observed ? lo : hi) = mid;
  }
  return lo;
}

ClimbEstimate estimate(const ClimbRun& cc, const ClimbRun& c, const ClimbRun& f, int p, const Eigen::VectorXd& floors) {
  const double kcc = static_cast<double>(cc.k), kc = static_cast<double>(c.k), kf = static_cast<double>(f.k);
  const auto S = f.y.cols();
  ClimbEstimate e;
  e.relative.resize(S);
  e.time.resize(S);
  e.scale.resize(S);
  e.order.resize(S);
  e.excess = Eigen::VectorXd::Zero(S);
  for (Eigen::Index s = 0; s < S; ++s) {
    const auto col = f.y.col(s);
    e.scale[s] = std::max(col.maxCoeff() - col.minCoeff(), floors[s]);
    Eigen::Index at = 0;
    const double d2 = (f.y.col(s) - c.y.col(s)).cwiseAbs().maxCoeff(&at);
    const double d1 = (c.y.col(s) - cc.y.col(s)).cwiseAbs().maxCoeff();
    e.order[s] = effective_order(d1, d2, e.scale[s], p, kcc, kc, kf);
    e.relative[s] = d2 / (std::pow(kf / kc, e.order[s]) - 1.0) / e.scale[s];
    if (d2 > 1e-13 * e.scale[s]) e.excess[s] = (d1 / d2) / difference_ratio(p, kcc, kc, kf);
    e.time[s] = f.t[at];
    e.coarse = std::max(e.coarse, d2 / e.scale[s]);
    if (!(e.relative[s] <= e.worst)) e.worst = e.relative[s], e.signal = s, e.order_used = e.order[s];  // NaN: worst
  }
  return e;
}

long grow(long k, double by) { return std::max(k + 1, static_cast<long>(std::ceil(by * static_cast<double>(k)))); }

}  // namespace

void ClimbProblem::check_budget(long k, const ClimbEstimate* last, long last_k) const {
  if (static_cast<double>(k) * static_cast<double>(intervals) <= static_cast<double>(max_steps)) return;
  std::ostringstream s;
  s.precision(4);
  s << "tolerance = " << tolerance << " cannot be reached with " << what << ": ";
  if (last != nullptr)
    s << "the error estimate of " << names[static_cast<std::size_t>(last->signal)] << " is " << last->worst
      << " of its range at t = " << last->time[last->signal] << " s with dt = " << output_dt / static_cast<double>(last_k)
      << " s, and ";
  s << "the step needed, about " << output_dt / static_cast<double>(k) << " s, would take more than " << max_steps
    << " steps. Use a larger tolerance, a shorter t_end, or a fixed dt";
  if (note) {
    const std::string extra = note();
    if (!extra.empty()) s << " (" << extra << ")";
  }
  throw std::domain_error(s.str());
}

// The climb (docs/theory.md §11.1): k doubles from k0 until the last three
// runs give a trusted estimate; once the observed order is near the
// method's, the next run jumps to the k predicted to meet half the
// tolerance (at most 4x). A triple that meets the tolerance while its
// worst signal still converges more than one order slower than the method
// (outside the asymptotic range: the estimate is then conservative, up to
// 4x too large) gets one more run between its two finest, k_m = √(k_c k_f),
// and the asymptotic triple (k_c, k_m, k_f) gives the sharp estimate,
// unless the estimate is at most 0.3 of the tolerance: then it is at most
// 3x any error of at least 0.1 tol, the errors the promise is about (the
// rule that spares RK8, whose finest run is often 100x inside the target,
// a run). For a method of order >= 6 a triple that is not trusted or not
// asymptotic, but whose last pair would put the finest run inside the
// tolerance at the method's order, gets the run k_m = √(k_c k_f) before k
// doubles (once per finest run): its coarsest run is often a step near the
// stability limit, far from the asymptotic range, while one halving of an
// order-8 method divides the error by 256. With min_runs = 4 (torques whose
// derivative jumps at times no method knows; RK4 starting where the fastest
// mode's phase is lost) the estimate comes from a second triple.
ClimbOutcome climb_to_tolerance(const ClimbProblem& pb) {
  const int p = pb.order;
  ClimbOutcome out;
  bool have_estimate = false;  // the budget's message names the last estimate once there is one
  const auto run = [&](long k) {
    pb.check_budget(k, have_estimate ? &out.estimate : nullptr, out.ks.empty() ? 0 : out.ks.back());
    ClimbRun r = pb.run(k);
    out.ks.push_back(r.k);
    return r;
  };
  ClimbRun cc = run(std::max(1L, pb.k0));
  ClimbRun coarse = run(grow(cc.k, 2.0));
  ClimbRun fine = run(grow(coarse.k, 2.0));
  bool verified = false, second_triple_taken = false;
  long bridged = 0;  // the finest k a bridging run was made for
  // A run between the two finest, k_m = √(k_c k_f), replaces the coarsest:
  // the triple (k_c, k_m, k_f) estimates the same finest run. False when no
  // whole k lies between them.
  const auto run_between = [&] {
    const auto mid = static_cast<long>(std::lround(std::sqrt(static_cast<double>(coarse.k * fine.k))));
    if (!(mid > coarse.k && mid < fine.k)) return false;
    pb.check_budget(mid, &out.estimate, fine.k);
    cc = std::move(coarse);
    coarse = run(mid);
    return true;
  };
  for (;;) {
    out.estimate = estimate(cc, coarse, fine, p, pb.floors);
    have_estimate = true;
    const ClimbEstimate& last = out.estimate;
    const bool trusted = last.coarse <= 0.05;  // a pair more than 5 % apart is not trusted
    long target = 0;
    // Order 3 (exprb32) whose coarsest run is far worse than the order predicts (D_1/D_2 above
    // twice the order's ratio on a signal whose estimate matters): that run is in another regime,
    // and the triple cannot vouch for the two finer ones (exprb32 on a damped stiff arm: an
    // estimate 7.9x below the true error). Once per climb, a second triple. Not for
    // generalized-α, whose triples held on every reference and in the searches for failures, and
    // whose damped 12-mode climbs the rule made 1.2-1.6x dearer.
    bool far_off = false;
    if (p == 3 && !second_triple_taken)
      for (Eigen::Index s = 0; s < last.relative.size(); ++s)
        if (last.excess[s] > 2.0 && last.relative[s] > 0.01 * pb.tolerance) far_off = true;
    if (trusted && last.worst <= pb.tolerance &&
        (static_cast<int>(out.ks.size()) < pb.min_runs || far_off)) {
      // Errors that fall erratically with the step: one triple can look asymptotic by chance.
      second_triple_taken = second_triple_taken || far_off;
      target = grow(fine.k, 2.0);
    } else if (trusted && last.worst <= pb.tolerance) {
      // An estimate at most sharp_estimate_fraction of the tolerance is
      // within 3x of every error that matters (>= 0.1 tol) already.
      if (verified || last.order_used >= p - 1.0 || last.worst <= sharp_estimate_fraction * pb.tolerance) break;
      // A run between the last two replaces the pre-asymptotic coarsest.
      verified = true;
      if (run_between()) continue;
      target = grow(fine.k, 1.25);
    } else if (trusted && std::isfinite(last.worst) && last.order_used >= 0.75 * p) {
      // The k that meets half the tolerance at the observed order.
      target = std::max(fine.k + 1, static_cast<long>(std::ceil(
                                        static_cast<double>(fine.k) *
                                        std::pow(last.worst / (0.5 * pb.tolerance), 1.0 / last.order_used))));
      target = std::min(target, 4 * fine.k);
    } else if (p >= 6 && bridged != fine.k && std::isfinite(last.coarse) &&
               last.coarse / (std::pow(static_cast<double>(fine.k) / static_cast<double>(coarse.k), p) - 1.0) <=
                   pb.tolerance) {
      // High order (rk8): the last pair would put the finest run within
      // the tolerance if it converged at the method's order, but the
      // coarsest run is pre-asymptotic (a step near the stability limit).
      // A run between the two finest, instead of doubling, gives a triple
      // (k_c, k_m, k_f) that can confirm the finest run.
      bridged = fine.k;
      if (run_between()) continue;
      target = grow(fine.k, 2.0);
    } else {
      target = grow(fine.k, 2.0);
    }
    cc = std::move(coarse);
    coarse = std::move(fine);
    fine = run(target);
  }
  out.k = fine.k;
  return out;
}

namespace {

class Driver {
 public:
  Driver(const Arm& arm, Workspace& ws, const JointTorques& torques, const SimulationOptions& o, Method m, double H)
      : arm_(arm), ws_(ws), torques_(torques), o_(o), method_(m), H_(H),
        intervals_(step_count(o.t_end, H)), names_(error_signal_names(arm)),
        floors_(error_signal_floors(arm, o)) {}

  // A fixed-step run at h = H/k; a run that fails (divergence, the stability
  // monitor, Newton, a callable's closed loop) is repeated at 1.5 k, up to eight
  // times (a failed run stops early and costs little; eight cover 25x). The trajectory
  // is kept (the last three: the climb returns one of its last two runs).
  ClimbRun run(long k) {
    for (int attempt = 0;; ++attempt) {
      if (attempt > 0) problem_.check_budget(k, nullptr, 0);
      const SimulationOptions o = run_options(k);
      try {
        Trajectory traj = prefetched_or_simulate(k, o);
        exact_output_times(traj);
        ClimbRun r{k, error_signals(arm_, traj), traj.t};
        steps_.push_back(o.dt);
        total_steps_ += traj.steps;
        total_evaluations_ += traj.evaluations;
        kept_.emplace_back(k, std::move(traj));
        if (kept_.size() > 3) kept_.erase(kept_.begin());
        return r;
      } catch (const std::domain_error& e) {
        if (attempt == 7) throw;
        failed_ = e.what();
        k = static_cast<long>(std::ceil(1.5 * static_cast<double>(k)));
      }
    }
  }

  // RK4 at h = H/k: the fastest mode's accumulated phase error ω t_end (ωh)⁴/120 above 0.3 rad
  // (ω from RK4's stable step `limit`, ω = rk4_stability_factor / limit).
  bool phase_lost_at(long k, double limit) const {
    if (method_ != Method::rk4 || !std::isfinite(limit)) return false;
    const double omega = rk4_stability_factor / limit, wh = omega * H_ / static_cast<double>(k);
    return omega * o_.t_end * std::pow(wh, 4) / 120.0 > 0.3;
  }

  SimulationOptions run_options(long k) const {
    SimulationOptions o = o_;
    o.tolerance = 0.0;
    o.method = method_;
    o.dt = H_ / static_cast<double>(k);
    o.record_every = static_cast<int>(k);
    return o;
  }

  // The run at k from the prefetch (its trajectory, or its exception
  // rethrown: the caller then handles it as its own), else simulated here.
  Trajectory prefetched_or_simulate(long k, const SimulationOptions& o) {
    const auto it = prefetched_.find(k);
    if (it == prefetched_.end()) return simulate(arm_, ws_, torques_, o);
    Prefetched p = std::move(it->second);
    prefetched_.erase(it);
    if (p.error) std::rethrow_exception(p.error);
    return std::move(p.traj);
  }

  // The first three runs of every climb (k0, 2 k0, 4 k0) at once: the finest
  // on a second thread (its own workspace), the two coarser ones here, so
  // they take about the finest's time instead of 1.75x it (docs/theory.md
  // §11.1). run() then takes them in the climb's order, so the result, the
  // estimate and the bookkeeping are those of the runs made one after the
  // other. Not for a function source (a Python callable needs the GIL this
  // thread holds); a run the step budget refuses is left to the climb, which
  // refuses it with its own message.
  void prefetch_first_runs(const std::vector<long>& ks) {
    int threads = o_.threads;
    if (threads == 0) threads = std::thread::hardware_concurrency() >= 2 ? 2 : 1;
    if (threads < 2 || torques_.is_function()) return;
    for (long k : ks)
      if (!within_budget(k)) return;
    std::atomic<bool> stop{false};
    Prefetched finest;
    const long kf = ks.back();
    SimulationOptions of = run_options(kf);
    of.poll = [&stop, own = o_.poll] {
      if (stop.load(std::memory_order_relaxed)) throw std::runtime_error("tolerance mode: prefetch stopped");
      if (own) own();
    };
    std::thread worker([&] {
      try {
        Workspace ws(arm_);
        finest.traj = simulate(arm_, ws, torques_, of);
      } catch (...) {
        finest.error = std::current_exception();
      }
    });
    try {
      for (std::size_t i = 0; i + 1 < ks.size(); ++i) {
        Prefetched p;
        try {
          p.traj = simulate(arm_, ws_, torques_, run_options(ks[i]));
        } catch (const std::domain_error&) {  // handled by run() as if it had run here
          p.error = std::current_exception();
        }
        prefetched_[ks[i]] = std::move(p);
      }
    } catch (...) {  // e.g. Ctrl-C from the poll hook: stop the worker, then pass it on
      stop = true;
      worker.join();
      prefetched_.clear();
      throw;
    }
    worker.join();
    prefetched_[kf] = std::move(finest);
  }

  // The output times j H of every run are the same numbers (k·(H/k) rounds
  // differently for different k), and the torques are evaluated there: a
  // torque that jumps at an output time is then on the same side of the
  // jump in every run.
  void exact_output_times(Trajectory& tr) const {
    const int N = arm_.dof();
    Eigen::VectorXd tau(arm_.n_links());
    const auto K = tr.t.size();
    for (Eigen::Index j = 0; j < K; ++j) {
      const double t = j + 1 == K ? o_.t_end : static_cast<double>(j) * H_;
      tr.t[j] = t;
      const Eigen::VectorXd q = tr.q.row(j).transpose(), qd = tr.qd.row(j).transpose();
      torques_.evaluate(t, q.head(N), qd.head(N), tau);
      tr.tau.row(j) = tau.transpose();
    }
  }

  bool within_budget(long k) const {
    return static_cast<double>(k) * static_cast<double>(intervals_) <= static_cast<double>(o_.max_steps);
  }

  Trajectory solve() {
    long k0 = 1;
    double limit = std::numeric_limits<double>::infinity();
    if (is_explicit_fixed_step(method_)) {
      limit = stable_step(arm_, torques_, method_);
      if (std::isfinite(limit)) {
        const double steps = std::ceil(H_ / limit - 1e-9);  // may be far beyond a long (EI = 1e300)
        if (steps * static_cast<double>(intervals_) > static_cast<double>(o_.max_steps)) {
          std::ostringstream s;
          s.precision(4);
          s << "tolerance = " << o_.tolerance << " cannot be reached with " << method_name(method_)
            << ": its stable step for the arm's fastest mode is " << limit << " s, and "
            << steps * static_cast<double>(intervals_) << " steps would exceed max_steps = " << o_.max_steps
            << ". Model a link this stiff as rigid (modes = 0), use method='generalized_alpha' (no stability "
               "limit), or raise max_steps";
          throw std::domain_error(s.str());
        }
        k0 = std::max(1L, static_cast<long>(steps));
      }
    }
    problem_.run = [this](long k) { return run(k); };
    problem_.order = method_order(method_);
    problem_.k0 = k0;
    problem_.tolerance = o_.tolerance;
    problem_.floors = floors_;
    // A second triple (docs/theory.md §11.1) where one triple can look asymptotic by chance:
    // - torques with kinks at times no method knows (clipped to their limits, or a Python
    //   callable, which may saturate): errors that fall erratically with the step (a clipped
    //   PD: an estimate 4.7x below the true error);
    // - RK4 whose first two runs both lose the fastest mode's phase: its frequency error
    //   (ωh)⁴/120 accumulates over the run to more than 0.3 rad at the second run's step, so
    //   that two runs far outside the asymptotic range can differ by the order's ratio from
    //   the third (an arm whose stable step is just above the output spacing: an estimate
    //   13x below the true error).
    problem_.min_runs = o_.clip_torques || torques_.is_function() || phase_lost_at(grow(k0, 2.0), limit) ? 4 : 3;
    problem_.names = names_;
    problem_.output_dt = H_;
    problem_.intervals = intervals_;
    problem_.max_steps = o_.max_steps;
    problem_.what = method_name(method_);
    problem_.note = [this] { return failed_.empty() ? std::string() : "an earlier run failed: " + failed_; };
    prefetch_first_runs({k0, grow(k0, 2.0), grow(grow(k0, 2.0), 2.0)});
    ClimbOutcome out;
    try {
      out = climb_to_tolerance(problem_);
    } catch (...) {
      prefetched_.clear();
      throw;
    }
    prefetched_.clear();
    Trajectory tr;
    for (auto& [k, traj] : kept_)
      if (k == out.k) tr = std::move(traj);
    tr.tolerance = o_.tolerance;
    tr.output_dt = H_;
    tr.error_estimator = "richardson";
    tr.error_signals = names_;
    tr.error_estimate = out.estimate.relative;
    tr.error_time = out.estimate.time;
    tr.signal_scale = out.estimate.scale;
    tr.run_steps = steps_;
    tr.total_steps = total_steps_;
    tr.total_evaluations = total_evaluations_;
    return tr;
  }

 private:
  const Arm& arm_;
  Workspace& ws_;
  const JointTorques& torques_;
  const SimulationOptions& o_;
  Method method_;
  double H_;
  long intervals_;
  std::vector<std::string> names_;
  Eigen::VectorXd floors_;
  std::vector<double> steps_;
  long total_steps_ = 0, total_evaluations_ = 0;
  std::string failed_;
  ClimbProblem problem_;
  std::vector<std::pair<long, Trajectory>> kept_;  // the last runs' trajectories, by k
  struct Prefetched {
    Trajectory traj;
    std::exception_ptr error;
  };
  std::map<long, Prefetched> prefetched_;  // runs made ahead, by k
};

}  // namespace

bool damped_and_stiff(const Arm& arm, const JointTorques& torques, double H) {
  const double limit = stable_step(arm, torques, Method::rk4);
  if (!(std::isfinite(limit) && H >= stiff_steps_per_output * limit)) return false;
  // Every elastic joint damped, and its own mode (the rotor against the spring, ω ≈ √(k / J_m r²))
  // by a damping ratio of at least minimum_fast_damping when the output grid does not resolve it:
  // a damper of 1e-9 N m s/rad used to choose generalized-α, which then needed 27,007 steps per ms
  // on the undamped joint mode (63 s where RK8 takes 2.6 s).
  for (int j = 0; j < arm.n_links(); ++j) {
    if (!arm.is_elastic(j)) continue;
    const ElasticJoint& joint = arm.elastic_joint(j);
    if (!(joint.damping > 0.0)) return false;
    const double R = joint.reflected_inertia(), omega = std::sqrt(joint.stiffness / R);
    if (omega * H >= 1.0 && !(joint.damping >= 2.0 * minimum_fast_damping * std::sqrt(joint.stiffness * R)))
      return false;
  }
  const auto& k = arm.stiffness_diagonal();
  const auto& d = arm.damping_diagonal();
  for (int i = 0; i < arm.n_links(); ++i)
    for (int r = 0; r < arm.mode_count(i); ++r) {
      const int c = arm.mode_index(i) + r;
      const double omega = std::sqrt(std::max(k[c], 0.0));
      if (omega * H >= 1.0 && !(d[c] >= 2.0 * minimum_fast_damping * omega)) return false;
    }
  return true;
}

Trajectory simulate_to_tolerance(const Arm& arm, Workspace& ws, const JointTorques& torques,
                                 const SimulationOptions& o) {
  if (!(o.tolerance >= minimum_tolerance && o.tolerance < 1.0))
    invalid("tolerance", detail::format_value(o.tolerance),
            "a relative accuracy in [1e-8, 1), e.g. 1e-3 (0.1 % of each signal's range); below 1e-8 the "
            "round-off of a long run is as large as the target");
  o.check();  // the floors, max_steps, output_dt, ... (the settings object's own checks)
  // The sources before anything evaluates them (a JointPD's joint index, a StateFeedback's
  // size): the choice of method below linearises the torques.
  torques.validate(arm.n_links(), "torques", arm.dof());
  if (!torques.bound_to(arm))
    invalid("torques", "a JointPD on an elastic joint that still measures the link angle",
            "torques.bind(arm) first: a joint PD of an elastic joint measures its motor angle (docs/theory.md §21)");
  const double H = output_spacing(o.t_end, o.output_dt);
  Method m = Method::rk4;
  if (o.auto_method && damped_and_stiff(arm, torques, H)) {
    // generalized-α without numerical damping (docs/theory.md §11.3): the
    // fast modes RK4 pays for are physically damped.
    SimulationOptions g = o;
    g.rho_inf = 1.0;
    return Driver(arm, ws, torques, g, Method::generalized_alpha, H).solve();
  }
  if (o.auto_method && stable_step(arm, torques, Method::rk4) < H) m = Method::rk8;  // see tolerance.hpp
  if (!o.auto_method) {
    if (method_order(o.method) == 0)
      invalid("method", method_name(o.method) + " with a tolerance",
              "'rk4', 'rk8', 'exponential_rosenbrock', 'generalized_alpha' or 'semi_implicit_euler' (or none: "
              "chosen for the tolerance); "
              "dopri5 takes rtol and atol "
              "with a dt instead of a tolerance");
    m = o.method;
  }
  return Driver(arm, ws, torques, o, m, H).solve();
}

}  // namespace flexarm
