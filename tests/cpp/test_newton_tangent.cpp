// The Newton matrix of generalized_alpha on the arm (simulate.hpp, docs/theory.md §10):
// the exact tangent against central differences of the residual at all three
// geometric levels and with an elastic joint; Newton's quadratic convergence
// with it (the residual sequence of one step), against the linear convergence
// of the modified matrix; and the same trajectory from both matrices.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <string>
#include <random>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "flexarm/arm.hpp"
#include "flexarm/derivatives.hpp"
#include "flexarm/generalized_alpha.hpp"
#include "flexarm/simulate.hpp"
#include "flexarm/workspace.hpp"

namespace flexarm {
namespace {

Link light_link(int modes) {
  Link l;
  l.length = 0.5;
  l.mass_per_length = 0.2;
  l.flexural_rigidity = 1.0;
  l.modes = modes;
  l.damping_ratio = {0.01};
  return l;
}

// Arm B of bench/accuracy_cases.py (light, fast), with gravity so that G enters.
Arm light_arm(int modes, Geometry geometry, bool elastic = false, RotorModel rotor = RotorModel::reduced) {
  Hub h0{0.0, 0.01, 0.002}, h1{0.1, 0.01, 0.001};
  if (elastic) {
    ElasticJoint j;
    j.rotor = rotor;
    j.stiffness = 3.0;
    j.damping = 0.02;
    j.rotor_inertia = 0.002;
    j.gear_ratio = 2.0;
    j.motor_friction = 0.01;
    h1.joint = j;
  }
  return Arm({light_link(modes), light_link(modes)}, {h0, h1}, Payload{0.05, 1e-5}, Eigen::Vector2d(0.0, -9.81),
             geometry);
}

// A state with fast hubs and bent links (slopes well inside the exact level's |w'| < 1).
void state(const Arm& arm, Eigen::VectorXd& q, Eigen::VectorXd& qd, Eigen::VectorXd& qdd) {
  std::mt19937 gen(7);
  std::normal_distribution<double> normal(0.0, 1.0);
  const int N = arm.dof();
  q.resize(N);
  qd.resize(N);
  qdd.resize(N);
  for (int k = 0; k < N; ++k) {
    q[k] = 0.5 * normal(gen);
    qd[k] = 4.0 * normal(gen);
    qdd[k] = 30.0 * normal(gen);
  }
  for (int i = 0; i < arm.n_links(); ++i)
    for (int j = 0; j < arm.mode_count(i); ++j) {
      const int k = arm.mode_index(i) + j;
      const double scale = 0.02 / std::abs(arm.modes(i).tip_value()[j]) / (1 + j);
      q[k] *= scale;
      qd[k] *= 20.0 * scale;
      qdd[k] *= 200.0 * scale;
    }
}

// JointPD on joint 0 (its gains enter S), a constant torque on joint 1.
JointTorques pd_torques(const Arm& arm) {
  JointTorques t({JointPD{2.0, 0.3, 0.4}, Constant{0.05}});
  t.bind(arm);
  return t;
}

class NewtonTangentLevels : public ::testing::TestWithParam<int> {};

// S = ∂r/∂q + γ' ∂r/∂q̇ + β' ∂r/∂q̈: central differences of r along (e_j, γ' e_j, β' e_j).
TEST_P(NewtonTangentLevels, ExactMatrixIsTheDerivativeOfTheResidual) {
  const int level = GetParam();
  const Arm arm = level == 4   ? light_arm(3, Geometry::stiffened, true, RotorModel::complete)
                  : level == 3 ? light_arm(3, Geometry::stiffened, true)
                               : light_arm(3, static_cast<Geometry>(level));
  Workspace ws(arm);
  const JointTorques torques = pd_torques(arm);
  ArmResidual res(arm, ws, torques, NewtonTangent::exact);
  const int N = arm.dof();
  Eigen::VectorXd q, qd, qdd;
  state(arm, q, qd, qdd);
  Eigen::MatrixXd S(N, N), F(N, N);
  Eigen::VectorXd rp(N), rm(N);
  for (const auto& [bp, gp] : std::vector<std::pair<double, double>>{{0.0, 0.0}, {0.0, 1.0}, {1.0, 0.0}, {4e6, 4e3}}) {
    res.iteration_matrix(0.2, q, qd, qdd, bp, gp, S);
    for (int j = 0; j < N; ++j) {
      const double e = 1e-6 * std::max(1.0, std::abs(q[j]));
      const Eigen::VectorXd u = Eigen::VectorXd::Unit(N, j) * e;
      res.residual(0.2, q + u, qd + gp * u, qdd + bp * u, rp, false);
      res.residual(0.2, q - u, qd - gp * u, qdd - bp * u, rm, false);
      F.col(j) = (rp - rm) / (2.0 * e);
    }
    const double scale = F.cwiseAbs().maxCoeff();
    EXPECT_LT((S - F).cwiseAbs().maxCoeff(), 1e-6 * scale) << "level " << level << ", beta' " << bp << ", gamma' "
                                                            << gp << "\nS\n" << S << "\nF\n" << F;
  }
  // The modified matrix misses the inertial tangent: it fails the same check.
  ArmResidual modified(arm, ws, torques, NewtonTangent::modified);
  Eigen::MatrixXd Sm(N, N);
  modified.iteration_matrix(0.2, q, qd, qdd, 0.0, 0.0, Sm);
  for (int j = 0; j < N; ++j) {
    const double e = 1e-6 * std::max(1.0, std::abs(q[j]));
    const Eigen::VectorXd u = Eigen::VectorXd::Unit(N, j) * e;
    res.residual(0.2, q + u, qd, qdd, rp, false);
    res.residual(0.2, q - u, qd, qdd, rm, false);
    F.col(j) = (rp - rm) / (2.0 * e);
  }
  EXPECT_GT((Sm - F).cwiseAbs().maxCoeff(), 1e-4 * F.cwiseAbs().maxCoeff()) << "level " << level;
}

std::string level_name(const ::testing::TestParamInfo<int>& info) {
  static const char* const names[] = {"linear", "stiffened", "exact", "elastic_joint", "elastic_joint_complete_rotor"};
  return names[info.param];
}
INSTANTIATE_TEST_SUITE_P(Geometries, NewtonTangentLevels, ::testing::Values(0, 1, 2, 3, 4), level_name);

// Records ‖r‖∞ / size of every residual evaluation.
class Recording final : public ResidualSystem {
 public:
  explicit Recording(ArmResidual& inner) : inner_(inner) {}
  int dof() const override { return inner_.dof(); }
  double residual(double t, const VectorRef& q, const VectorRef& qd, const VectorRef& qdd,
                  Eigen::Ref<Eigen::VectorXd> r, bool left) override {
    const double size = inner_.residual(t, q, qd, qdd, r, left);
    norms.push_back(r.lpNorm<Eigen::Infinity>() / size);
    return size;
  }
  void mass_matrix(double t, const VectorRef& q, Eigen::Ref<Eigen::MatrixXd> M) override {
    inner_.mass_matrix(t, q, M);
  }
  void iteration_matrix(double t, const VectorRef& q, const VectorRef& qd, const VectorRef& qdd, double bp, double gp,
                        Eigen::Ref<Eigen::MatrixXd> S) override {
    inner_.iteration_matrix(t, q, qd, qdd, bp, gp, S);
  }
  std::vector<double> norms;

 private:
  ArmResidual& inner_;
};

// One step of 0.5 ms from a fast, bent state of the stiffened light arm, with
// a new matrix at every iterate: the residuals of the iterations (predictor first).
std::vector<double> residual_sequence(NewtonTangent tangent, double h = 5e-4) {
  const Arm arm = light_arm(4, Geometry::stiffened);
  Workspace ws(arm);
  const JointTorques torques({Constant{0.1}, Constant{-0.05}});
  ArmResidual res(arm, ws, torques, tangent);
  Recording rec(res);
  GeneralizedAlphaSettings s;
  s.rho_inf = 1.0;
  s.tolerance = 1e-15;  // iterate to round-off
  s.increment_tolerance = 0.0;
  s.max_iterations = 12;
  s.jacobian_update = JacobianUpdate::every_iteration;
  s.max_halvings = 0;  // this one step
  GeneralizedAlpha ga(arm.dof(), s);
  Eigen::VectorXd q, qd, qdd;
  state(arm, q, qd, qdd);
  ga.initialize(rec, 0.0, q, qd);
  rec.norms.clear();
  try {
    ga.step(rec, 0.0, h);
  } catch (const std::domain_error&) {  // round-off floor above 1e-15: the sequence is what counts
  }
  return rec.norms;
}

std::string joined(const std::vector<double>& v) {
  std::ostringstream s;
  s.precision(3);
  for (double x : v) s << " " << std::scientific << x;
  return s.str();
}

TEST(NewtonTangent, ExactMatrixConvergesQuadratically) {
  const std::vector<double> e = residual_sequence(NewtonTangent::exact);
  ASSERT_GE(e.size(), 3u);
  ASSERT_GT(e[0], 1e-4);  // the predictor is far from the solution
  // Quadratic: once e_k < 1e-2, e_{k+1} <= C e_k² (C of order 1) while above the round-off floor.
  const std::string seq = joined(e);
  int quadratic = 0;
  for (std::size_t k = 0; k + 1 < e.size() && e[k + 1] > 1e-13; ++k) {
    if (e[k] > 1e-2) continue;
    EXPECT_LT(e[k + 1], 10.0 * e[k] * e[k]) << "iteration " << k << ":" << seq;
    ++quadratic;
  }
  RecordProperty("exact_residuals", seq);
  EXPECT_GE(quadratic, 1) << seq;
  EXPECT_LT(*std::min_element(e.begin(), e.end()), 1e-12) << seq;
  // The modified matrix: linear convergence, a contraction of the same order at every iteration.
  const std::vector<double> m = residual_sequence(NewtonTangent::modified);
  ASSERT_GE(m.size(), 4u);
  const double rate1 = m[2] / m[1], rate2 = m[3] / m[2];
  const std::string mseq = joined(m);
  RecordProperty("modified_residuals", mseq);
  EXPECT_GT(rate2, 0.05 * rate1) << "modified:" << mseq;
  EXPECT_GT(m.size(), e.size());
}

// The matrix changes the convergence, not the solution: both give the same
// trajectory to the Newton tolerance, at every level and with elastic joints.
TEST(NewtonTangent, SameTrajectoryFromBothMatrices) {
  for (int level = 0; level < 4; ++level) {
    const Arm arm =
        level == 3 ? light_arm(2, Geometry::stiffened, true) : light_arm(2, static_cast<Geometry>(level));
    const JointTorques torques({BangBang{0.05, 0.3, 0.6, 0.0}, BangBang{0.02, 0.3, 0.6, 0.0}});
    SimulationOptions o;
    o.t_end = 0.8;
    o.dt = 1e-3;
    o.method = Method::generalized_alpha;
    o.newton_tolerance = 1e-11;
    const Trajectory a = simulate(arm, torques, o);
    o.tangent = NewtonTangent::modified;
    const Trajectory b = simulate(arm, torques, o);
    for (int c = 0; c < arm.dof(); ++c) {
      const double range = a.q.col(c).maxCoeff() - a.q.col(c).minCoeff();
      EXPECT_LT((a.q.col(c) - b.q.col(c)).cwiseAbs().maxCoeff(), 1e-5 * range + 1e-14)
          << "level " << level << ", coordinate " << c;
    }
    EXPECT_LE(a.newton_iterations, b.newton_iterations) << "level " << level;
  }
}

TEST(NewtonTangent, NamesAndBadInput) {
  EXPECT_EQ(newton_tangent_from_name("exact"), NewtonTangent::exact);
  EXPECT_EQ(newton_tangent_from_name("modified"), NewtonTangent::modified);
  EXPECT_EQ(newton_tangent_name(NewtonTangent::modified), "modified");
  EXPECT_EQ(SimulationOptions{}.tangent, NewtonTangent::exact);
  try {
    newton_tangent_from_name("full");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("tangent"), std::string::npos) << e.what();
  }
  const Arm arm = light_arm(2, Geometry::stiffened);
  DerivativeWorkspace dws(arm);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(arm.dof());
  Eigen::MatrixXd S(arm.dof(), arm.dof()), wrong(2, 2);
  EXPECT_THROW(inverse_dynamics_tangent(arm, dws, q, q, q, 1.0, 1.0, wrong), std::invalid_argument);
  EXPECT_THROW(inverse_dynamics_tangent(arm, dws, q, q, q, NAN, 1.0, S), std::invalid_argument);
}

}  // namespace
}  // namespace flexarm
