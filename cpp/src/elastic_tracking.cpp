// Tracking through elastic joints: the links' inverse dynamics on the arm with
// its joints made rigid, then the motor coordinate and torque of every elastic
// joint (tracking.hpp, docs/theory.md §21.7).
#include "elastic_tracking.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "flexarm/validation.hpp"

namespace flexarm::detail {

void difference_weights(const double* x, int count, double w[3][7]) {
  for (int k = 0; k < 3; ++k)
    for (int j = 0; j < 7; ++j) w[k][j] = 0.0;
  w[0][0] = 1.0;
  double c1 = 1.0, c4 = x[0];
  for (int i = 1; i < count; ++i) {
    const int mn = std::min(i, 2);
    double c2 = 1.0;
    const double c5 = c4;
    c4 = x[i];
    for (int j = 0; j < i; ++j) {
      const double c3 = x[i] - x[j];
      c2 *= c3;
      if (j == i - 1) {
        for (int k = mn; k >= 1; --k) w[k][i] = c1 * (k * w[k - 1][i - 1] - c5 * w[k][i - 1]) / c2;
        w[0][i] = -c1 * c5 * w[0][i - 1] / c2;
      }
      for (int k = mn; k >= 1; --k) w[k][j] = (c4 * w[k][j] - k * w[k - 1][j]) / c3;
      w[0][j] = c4 * w[0][j] / c3;
    }
    c1 = c2;
  }
}

namespace {

// The refusals: a trajectory that is not C⁴, a complete rotor model.
void check_elastic_request(const Arm& arm, const JointTrajectory& trajectory) {
  const int first = arm.elastic_joints().front();
  for (int j : arm.elastic_joints())
    if (arm.elastic_joint(j).rotor != RotorModel::reduced)
      invalid("hubs[" + std::to_string(j) + "].joint.rotor", "'complete'",
              "rotor='reduced' for tracking: inverse dynamics through the complete rotor model (the rotor "
              "coupled with its carrier's acceleration) is not built");
  if (trajectory.continuity() < 4)
    invalid("joint_trajectory",
            "a C" + std::to_string(trajectory.continuity()) + " ('" + interpolation_name(trajectory.interpolation()) +
                "') trajectory through the elastic joint " + std::to_string(first),
            "a C⁴ trajectory: the motor torque of an elastic joint needs θ⁗ (docs/theory.md §21.7); use the nonic "
            "time scaling (JointTrajectory.rest_to_rest(..., profile='nonic'), via_points(..., profile='nonic') "
            "or interpolation='nonic')");
}

Arm rigid_joint_arm(const Arm& arm) {
  std::vector<Hub> hubs = arm.hubs();
  for (Hub& h : hubs) h.joint.reset();
  return Arm(arm.links(), hubs, arm.payload(), arm.gravity(), arm.geometry());
}

// τ̇ and τ̈ of one signal sampled at times t (column c of `values`) at row i,
// from the 7 (or, for the estimate, 5) nearest samples.
void derivatives_at(const Eigen::VectorXd& t, const RowMatrix& values, Eigen::Index c, Eigen::Index i, int count,
                    double& d1, double& d2) {
  const Eigen::Index K = t.size();
  const Eigen::Index start = std::clamp<Eigen::Index>(i - count / 2, 0, K - count);
  double x[7], w[3][7];
  for (int j = 0; j < count; ++j) x[j] = t[start + j] - t[i];
  difference_weights(x, count, w);
  d1 = d2 = 0.0;
  for (int j = 0; j < count; ++j) {
    d1 += w[1][j] * values(start + j, c);
    d2 += w[2][j] * values(start + j, c);
  }
}

// e, ė, ë of one joint along the fine grid: d = 0: τ/k and its rates; d > 0:
// k e + d ė = τ by RK4 with τ between samples from its cubic Hermite interpolant.
void joint_offset(const ElasticJoint& joint, const Eigen::VectorXd& t, const Eigen::VectorXd& tau,
                  const Eigen::VectorXd& tau_dot, const Eigen::VectorXd& tau_ddot, Eigen::VectorXd& e,
                  Eigen::VectorXd& ed, Eigen::VectorXd& edd) {
  const double k = joint.stiffness, d = joint.damping;
  const Eigen::Index K = t.size();
  e.resize(K);
  ed.resize(K);
  edd.resize(K);
  if (d == 0.0) {
    e = tau / k;
    ed = tau_dot / k;
    edd = tau_ddot / k;
    return;
  }
  e[0] = tau[0] / k;
  auto rate = [&](double value, double torque) { return (torque - k * value) / d; };
  for (Eigen::Index i = 0; i + 1 < K; ++i) {
    const double h = t[i + 1] - t[i];
    const double mid = 0.5 * (tau[i] + tau[i + 1]) + 0.125 * h * (tau_dot[i] - tau_dot[i + 1]);
    const double k1 = rate(e[i], tau[i]), k2 = rate(e[i] + 0.5 * h * k1, mid), k3 = rate(e[i] + 0.5 * h * k2, mid),
                 k4 = rate(e[i] + h * k3, tau[i + 1]);
    e[i + 1] = e[i] + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
  for (Eigen::Index i = 0; i < K; ++i) {
    ed[i] = rate(e[i], tau[i]);
    edd[i] = (tau_dot[i] - k * ed[i]) / d;
  }
}

void check_steps(const Arm& arm, const TrackingOptions& options, Eigen::Index samples) {
  if (samples < 7)
    invalid("dt", detail::format_value(options.dt),
            "a step giving at least 6 steps over the trajectory: the motor torques of elastic joints are "
            "differentiated on the step grid");
  for (int j : arm.elastic_joints()) {
    const ElasticJoint& jt = arm.elastic_joint(j);
    if (jt.damping > 0.0 && options.dt * jt.stiffness / jt.damping > 2.78)
      invalid("dt", detail::format_value(options.dt),
              "dt <= 2.78 d/k = " + detail::format_value(2.78 * jt.damping / jt.stiffness) +
                  " s for the spring-damper of elastic joint " + std::to_string(j) + " (k e + d ė = τ_link by RK4)");
  }
}

// Row r of `out` from row i of the fine result (the links' part).
void copy_row(TrackingResult& out, Eigen::Index r, const TrackingResult& fine, Eigen::Index i, int link_dof) {
  out.t[r] = fine.t[i];
  out.q.row(r).head(link_dof) = fine.q.row(i);
  out.qd.row(r).head(link_dof) = fine.qd.row(i);
  out.qdd.row(r).head(link_dof) = fine.qdd.row(i);
  out.tau.row(r) = fine.tau.row(i);
  out.link_torques.row(r) = fine.tau.row(i);
  out.reaction_forces.row(r) = fine.reaction_forces.row(i);
  out.tip_deflections.row(r) = fine.tip_deflections.row(i);
  out.end_effector.row(r) = fine.end_effector.row(i);
  out.end_effector_velocity.row(r) = fine.end_effector_velocity.row(i);
  out.end_effector_acceleration.row(r) = fine.end_effector_acceleration.row(i);
  out.commanded_end_effector.row(r) = fine.commanded_end_effector.row(i);
  out.com_position.row(r) = fine.com_position.row(i);
  out.com_velocity.row(r) = fine.com_velocity.row(i);
  out.com_acceleration.row(r) = fine.com_acceleration.row(i);
}

TrackingResult recorded_rows(const TrackingResult& fine, int record_every, int N, int link_dof) {
  const Eigen::Index Kf = fine.t.size();
  std::vector<Eigen::Index> rows;
  for (Eigen::Index i = 0; i < Kf; i += record_every) rows.push_back(i);
  if (rows.back() != Kf - 1) rows.push_back(Kf - 1);
  const Eigen::Index K = static_cast<Eigen::Index>(rows.size());
  const Eigen::Index n = fine.tau.cols();
  TrackingResult out;
  out.t.resize(K);
  for (RowMatrix* m : {&out.q, &out.qd, &out.qdd}) m->resize(K, N);
  for (RowMatrix* m : {&out.tau, &out.link_torques, &out.tip_deflections}) m->resize(K, n);
  for (RowMatrix* m : {&out.reaction_forces, &out.com_position, &out.com_velocity, &out.com_acceleration})
    m->resize(K, 2 * n);
  for (RowMatrix* m : {&out.end_effector, &out.end_effector_velocity, &out.end_effector_acceleration,
                       &out.commanded_end_effector})
    m->resize(K, 2);
  for (Eigen::Index r = 0; r < K; ++r) copy_row(out, r, fine, rows[r], link_dof);
  out.dt = fine.dt;
  out.record_every = record_every;
  out.steps = fine.steps;
  out.stable_step = fine.stable_step;
  out.static_iterations = fine.static_iterations;
  return out;
}

}  // namespace

TrackingResult track_elastic(const Arm& arm, const JointTrajectory& trajectory, const TrackingOptions& options) {
  check_elastic_request(arm, trajectory);
  const Arm links = rigid_joint_arm(arm);
  TrackingOptions fine_options = options;
  fine_options.record_every = 1;
  const TrackingResult fine = track(links, trajectory, fine_options);
  const Eigen::Index Kf = fine.t.size();
  check_steps(arm, options, Kf);
  const int link_dof = arm.link_dof();
  TrackingResult out = recorded_rows(fine, options.record_every, arm.dof(), link_dof);
  // Record index of each fine row (−1 if not recorded).
  std::vector<Eigen::Index> recorded(Kf, -1);
  for (Eigen::Index r = 0, i = 0; r < out.t.size(); ++r) {
    while (fine.t[i] != out.t[r]) ++i;
    recorded[i] = r;
  }
  Eigen::VectorXd tau(Kf), tau_d(Kf), tau_dd(Kf), e, ed, edd, err_d(Kf), err_dd(Kf);
  double error = 0.0;
  for (int j : arm.elastic_joints()) {
    const ElasticJoint& jt = arm.elastic_joint(j);
    const double inertia = jt.reflected_inertia(), b = jt.motor_friction;
    for (Eigen::Index i = 0; i < Kf; ++i) {
      double d5, dd5;
      derivatives_at(fine.t, fine.tau, j, i, 7, tau_d[i], tau_dd[i]);
      derivatives_at(fine.t, fine.tau, j, i, 5, d5, dd5);
      err_d[i] = tau_d[i] - d5;
      err_dd[i] = tau_dd[i] - dd5;
      tau[i] = fine.tau(i, j);
    }
    joint_offset(jt, fine.t, tau, tau_d, tau_dd, e, ed, edd);
    const int qm = arm.motor_index(j);
    for (Eigen::Index i = 0; i < Kf; ++i) {
      // With d > 0, ė and ë depend on τ̇ only through ë = (τ̇ − k ė)/d.
      const double dedd = jt.damping > 0.0 ? err_d[i] / jt.damping : err_dd[i] / jt.stiffness;
      const double ded = jt.damping > 0.0 ? 0.0 : err_d[i] / jt.stiffness;
      error = std::max(error, std::abs(inertia * dedd) + std::abs(b * ded));
      const Eigen::Index r = recorded[i];
      if (r < 0) continue;
      const double th = fine.q(i, j), thd = fine.qd(i, j), thdd = fine.qdd(i, j);
      out.q(r, qm) = th + e[i];
      out.qd(r, qm) = thd + ed[i];
      out.qdd(r, qm) = thdd + edd[i];
      out.tau(r, j) = inertia * (thdd + edd[i]) + b * (thd + ed[i]) + tau[i];
    }
  }
  out.motor_torque_error = error;
  return out;
}

}  // namespace flexarm::detail
