// Scratch space for evaluating one Arm: kinematic state of every link and
// buffers for the mass matrix and its factorisation. One workspace per thread;
// after construction no evaluation allocates.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "flexarm/arm.hpp"
#include "flexarm/recursive_state.hpp"

namespace flexarm {

class Workspace {
 public:
  explicit Workspace(const Arm& arm);
  int dof() const { return static_cast<int>(mass.rows()); }
  // Whether this workspace was made for an arm of the same shape (links and
  // the mode count of each): the buffers are sized by it.
  bool fits(const Arm& arm) const;

  // Per link i (0-based), filled by the kinematic pass (docs/theory.md §3).
  struct LinkState {
    double alpha = 0, alpha_dot = 0, alpha_ddot = 0;  // absolute angle of frame i and rates
    Eigen::Vector2d r = Eigen::Vector2d::Zero();      // joint position r_i
    Eigen::Vector2d vel = Eigen::Vector2d::Zero();    // joint velocity ṙ_i
    Eigen::Vector2d acc = Eigen::Vector2d::Zero();    // joint acceleration r̈_i (minus g)
    Eigen::Matrix2d R = Eigen::Matrix2d::Identity();  // R(α_i)
    double cw = 0, cwd = 0, cwdd = 0;  // Σ c_j δ_j and rates (c_j = ∫ρφ_j)
    double wl = 0, wld = 0, wldd = 0;  // w(l), ẇ(l), ẅ(l)
    // Geometric stiffening (docs/theory.md §8; zero in the linear model):
    // shortening s(l) of the tip and ∫ρ s dx (the axial first-moment loss) with rates.
    double sl = 0, sld = 0, sldd = 0;
    double sx = 0, sxd = 0, sxdd = 0;
    Eigen::Vector2d force = Eigen::Vector2d::Zero();  // resultant force of links ≥ i (with hubs > i)
    double moment = 0;  // moment about joint i of everything beyond it (hub i included)
  };
  std::vector<LinkState> links;
  std::vector<int> mode_counts;  // of the arm it was made for
  Eigen::Vector2d tip = Eigen::Vector2d::Zero();      // end effector r_n
  Eigen::Vector2d tip_vel = Eigen::Vector2d::Zero();  // its velocity
  Eigen::Vector2d tip_acc = Eigen::Vector2d::Zero();  // its acceleration (minus g)
  double tip_alpha = 0, tip_alpha_dot = 0, tip_alpha_ddot = 0;  // payload angle α_n + w_n'(l_n)

  // Rigid-motion "twists" of the generalised coordinates: coordinate k moves
  // the material beyond it with angular rate omega[k] about the point
  // center.col(k) plus the translation translation.col(k): the velocity at a
  // point p is translation.col(k) + omega[k] S (p − center.col(k)). (θ_i turns
  // about joint i; δ_ij translates by φ_j(l) n_i and turns by φ_j'(l) about
  // joint i+1.) Kept relative to the joints, not the world origin, so that
  // large tip slopes of high modes do not cancel against far-away positions.
  Eigen::VectorXd omega;
  Eigen::Matrix2Xd translation, center;
  Eigen::Matrix2Xd velocity_at, velocity_at_joint;  // scratch: twist velocities at joints b+1 and b

  Eigen::MatrixXd mass;
  Eigen::VectorXd bias, rhs, tmp, modal_tmp;

  // Geometric stiffening scratch: H_i(l) δ_i at the modal indices of q, and
  // buffers for the modal contractions (sized for the largest link).
  Eigen::VectorXd shortening_gradient;
  Eigen::VectorXd stiff_a, stiff_b, stiff_c, stiff_d, stiff_pairs;
  Eigen::MatrixXd stiff_gram;
  // The generic recursive pass (used by the stiffened model) and its output.
  detail::PassResult<double> stiff_pass;
  Eigen::VectorXd pass_out;
  // The exact-curvature force (docs/theory.md §19), N entries.
  Eigen::VectorXd curvature_force;
};

}  // namespace flexarm
