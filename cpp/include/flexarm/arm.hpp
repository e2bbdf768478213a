// The arm model (docs/theory.md §1–§2, §5): links, hubs, payload and gravity, with
// the solved modes and modal integrals of every link. Immutable once built;
// evaluations take a separate Workspace (workspace.hpp) for scratch space.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "flexarm/elastic_joint.hpp"
#include "flexarm/exact_curvature.hpp"
#include "flexarm/link.hpp"
#include "flexarm/modes.hpp"
#include "flexarm/parameters.hpp"

namespace flexarm {

// Actuator at a joint: mass m_h (never moves for hub 0, which sits on the
// base), rotary inertia J_h (rotates with the link it drives), viscous joint
// friction b, and the largest torque its motor gives, |τ| <= torque_limit
// (+inf: no limit). The limit is data for planners, controllers and the
// learning environments (which clip their actions to it): simulate() never
// clips a torque by itself. With `joint` set, the motor drives the link
// through an elastic joint (elastic_joint.hpp, docs/theory.md §21): the torque
// and its limit are then the motor's (after the gear), and `friction` still
// acts on the link's joint rate θ̇_i; without it the joint is rigid, with
// exactly the equations of a rigid joint.
struct Hub {
  double mass = 0.0;      // [kg]
  double inertia = 0.0;   // [kg m^2]
  double friction = 0.0;  // [N m s/rad]
  double torque_limit = std::numeric_limits<double>::infinity();  // [N m], > 0
  std::optional<ElasticJoint> joint;
  void validate(const std::string& name = "hub") const;
};

// Point mass with rotary inertia at the tip of the last link.
struct Payload {
  double mass = 0.0;     // [kg]
  double inertia = 0.0;  // [kg m^2]
  void validate(const std::string& name = "payload") const;
};

// The geometric level of the links (docs/theory.md §3, §8, §19):
// linear: the classical assumed-mode model (material points keep their axial
//   distance from the joint);
// stiffened: inextensible to second order (the axial shortening ½δᵀH(x)δ);
// exact: stiffened, with the exact tip rotation asin(w'(l)) and the exact
//   curvature w''/√(1 − w'²) in the bending energy.
enum class Geometry { linear, stiffened, exact };
constexpr Geometry default_geometry = Geometry::stiffened;
// "linear", "stiffened", "exact".
const char* geometry_name(Geometry geometry);
// The inverse of geometry_name; throws std::invalid_argument naming `field`.
Geometry parse_geometry(const std::string& name, const std::string& field = "geometry");

class Arm {
 public:
  // One hub per link (hubs[i] drives link i). Throws std::invalid_argument
  // naming the offending field. geometry: see Geometry (default_geometry).
  Arm(std::vector<Link> links, std::vector<Hub> hubs, Payload payload = {},
      Eigen::Vector2d gravity = Eigen::Vector2d::Zero(), Geometry geometry = default_geometry);
  // The earlier spelling: geometric_stiffening true is Geometry::stiffened,
  // false Geometry::linear.
  Arm(std::vector<Link> links, std::vector<Hub> hubs, Payload payload, Eigen::Vector2d gravity,
      bool geometric_stiffening);

  int n_links() const { return static_cast<int>(links_.size()); }
  // N = n + Σ m_i + n_e: q = (θ_0..θ_{n−1}, δ_0*, …, δ_{n−1}*, q_m of every
  // elastic joint in joint order) (docs/theory.md §2, §21, 0-based).
  int dof() const { return dof_; }
  // n + Σ m_i: the joint angles and modal coordinates (the links' own).
  int link_dof() const { return link_dof_; }
  // Elastic joints (docs/theory.md §21): their count, their joint indices in
  // order, whether joint i is one, the index in q of its motor coordinate (−1
  // for a rigid joint), and the row of q where τ_i acts (motor_index(i) for an
  // elastic joint, i for a rigid one: B = the columns e_{input_index(i)}).
  // These index accessors, mode_count and mode_index are unchecked (they run in the
  // evaluations' inner loops): joint and link in [0, n_links()); link(i) and hub(i) check.
  int n_elastic() const { return static_cast<int>(elastic_.size()); }
  const std::vector<int>& elastic_joints() const { return elastic_; }
  bool is_elastic(int joint) const { return motor_index_[joint] >= 0; }
  int motor_index(int joint) const { return motor_index_[joint]; }
  int input_index(int joint) const { return motor_index_[joint] >= 0 ? motor_index_[joint] : joint; }
  // Throws std::invalid_argument for a rigid joint (is_elastic(joint) false).
  const ElasticJoint& elastic_joint(int joint) const;
  // Whether any elastic joint uses the complete rotor model.
  bool complete_rotors() const { return complete_rotors_; }
  int mode_count(int link) const { return links_[link].modes; }
  // A number that identifies this arm's construction (nonzero; copies share it, a
  // new arm gets a new one): scratch sized for an arm of this id fits it, so the
  // evaluations skip their size checks on every later call.
  std::uint64_t shape_id() const { return shape_id_; }
  // Index in q of the first modal coordinate of `link`.
  int mode_index(int link) const { return mode_index_[link]; }

  const std::vector<Link>& links() const { return links_; }
  const std::vector<Hub>& hubs() const { return hubs_; }
  const Link& link(int i) const { return links_.at(i); }
  const Hub& hub(int i) const { return hubs_.at(i); }
  const Payload& payload() const { return payload_; }
  // |τ_i| <= torque_limits()[i] (hubs[i].torque_limit; +inf where unlimited).
  Eigen::VectorXd torque_limits() const;
  const Eigen::Vector2d& gravity() const { return gravity_; }
  bool has_gravity() const { return gravity_.squaredNorm() > 0.0; }
  Geometry geometry() const { return geometry_; }
  // Whether the links shorten as they bend (docs/theory.md §8): the stiffened
  // and the exact level.
  bool geometric_stiffening() const { return geometry_ != Geometry::linear; }
  // Exact tip rotation and curvature (docs/theory.md §19).
  bool exact_geometry() const { return geometry_ == Geometry::exact; }
  // The curvature quadrature of link i (exact geometry only; else empty).
  const CurvatureQuadrature& curvature(int i) const { return curvature_.at(i); }

  // Solved modes of link i with the tip body it sees (docs/theory.md §5 defaults,
  // or the link's tip_mass / tip_inertia overrides).
  const LinkModes& modes(int i) const { return modes_.at(i); }
  double default_tip_mass(int i) const;
  double default_tip_inertia(int i) const;

  // The parameters π the equations are linear in (parameters.hpp, docs/theory.md
  // §17), as built: density and rigidity scales 1, c_ij = 2 ζ_ij ω_ij, the hub
  // and payload values. Every evaluation of the dynamics reads them from here.
  const ArmParameters<double>& parameters() const { return parameters_; }
  Eigen::VectorXd parameter_vector() const {
    return Eigen::Map<const Eigen::VectorXd>(parameters_.values().data(), parameters_.size());
  }
  std::vector<std::string> parameter_names() const { return parameters_.names(); }

  // Diagonals of K and D (docs/theory.md §4) from π: K = diag(0_n, s_EI,i ω_ij²),
  // D = diag(b_i, c_ij) (zero on the motor coordinates: the joint springs and
  // dampers couple q_m with θ, and stiffness_matrix(), damping_matrix() hold
  // them, docs/theory.md §21).
  const Eigen::VectorXd& stiffness_diagonal() const { return stiffness_; }
  const Eigen::VectorXd& damping_diagonal() const { return damping_; }
  // K and D, N × N, joint springs and dampers included (constant matrices:
  // at the exact level the bending stiffness is tangent_stiffness(q)).
  Eigen::MatrixXd stiffness_matrix() const;
  Eigen::MatrixXd damping_matrix() const;

  // Highest natural frequency [rad/s] of the assembled arm in the straight
  // configuration with the joints free (sets the RK4 stability limit):
  // flexarm::max_angular_frequency(arm) of highest_frequency.hpp, computed on
  // the first call and kept (shared by copies; safe from several threads).
  double max_angular_frequency() const;

  // Same arm with another gravity vector.
  Arm with_gravity(const Eigen::Vector2d& gravity) const;
  // Same arm with geometric stiffening on (Geometry::stiffened) or off (linear).
  Arm with_geometric_stiffening(bool on) const;
  // Same arm at another geometric level.
  Arm with_geometry(Geometry geometry) const;

 private:
  std::vector<Link> links_;
  std::vector<Hub> hubs_;
  Payload payload_;
  Eigen::Vector2d gravity_;
  Geometry geometry_ = default_geometry;
  std::vector<LinkModes> modes_;
  std::vector<CurvatureQuadrature> curvature_;
  ArmParameters<double> parameters_;
  std::vector<int> mode_index_, motor_index_, elastic_;
  int dof_ = 0, link_dof_ = 0;
  bool complete_rotors_ = false;
  std::uint64_t shape_id_ = 0;
  Eigen::VectorXd stiffness_, damping_;
  // < 0: not computed yet (see max_angular_frequency).
  std::shared_ptr<std::atomic<double>> max_omega_ = std::make_shared<std::atomic<double>>(-1.0);
};

}  // namespace flexarm
