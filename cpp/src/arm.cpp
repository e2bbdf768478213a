#include "flexarm/arm.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>

#include "flexarm/dynamics.hpp"
#include "flexarm/validation.hpp"
#include "flexarm/workspace.hpp"

namespace flexarm {

void Hub::validate(const std::string& name) const {
  require_non_negative(name + ".mass", mass);
  require_non_negative(name + ".inertia", inertia);
  require_non_negative(name + ".friction", friction);
}

void Payload::validate(const std::string& name) const {
  require_non_negative(name + ".mass", mass);
  require_non_negative(name + ".inertia", inertia);
}

Arm::Arm(std::vector<Link> links, std::vector<Hub> hubs, Payload payload, Eigen::Vector2d gravity,
         bool geometric_stiffening)
    : links_(std::move(links)),
      hubs_(std::move(hubs)),
      payload_(payload),
      gravity_(gravity),
      geometric_stiffening_(geometric_stiffening) {
  if (links_.empty()) invalid("links", "an empty list", "at least one Link");
  if (hubs_.size() != links_.size())
    invalid("hubs", std::to_string(hubs_.size()) + " hubs",
            "one Hub per link (" + std::to_string(links_.size()) + ")");
  const int n = n_links();
  for (int i = 0; i < n; ++i) {
    links_[i].validate("links[" + std::to_string(i) + "]");
    hubs_[i].validate("hubs[" + std::to_string(i) + "]");
  }
  payload_.validate("payload");
  require_finite("gravity[0]", gravity_[0]);
  require_finite("gravity[1]", gravity_[1]);

  mode_index_.resize(n);
  dof_ = n;
  for (int i = 0; i < n; ++i) {
    mode_index_[i] = dof_;
    dof_ += links_[i].modes;
  }
  modes_.reserve(n);
  for (int i = 0; i < n; ++i) {
    const Link& link = links_[i];
    modes_.emplace_back(link, link.tip_mass.value_or(default_tip_mass(i)),
                        link.tip_inertia.value_or(default_tip_inertia(i)), geometric_stiffening_);
  }
  std::vector<int> counts(n);
  for (int i = 0; i < n; ++i) counts[i] = links_[i].modes;
  parameters_ = ArmParameters<double>(counts);
  for (int i = 0; i < n; ++i) {
    parameters_[parameters_.density_scale_index(i)] = 1.0;
    parameters_[parameters_.rigidity_scale_index(i)] = 1.0;
    for (int j = 0; j < links_[i].modes; ++j)
      parameters_[parameters_.modal_damping_index(i, j)] = 2.0 * links_[i].damping_ratio_of(j) * modes_[i].omega()[j];
    parameters_[parameters_.hub_mass_index(i)] = hubs_[i].mass;
    parameters_[parameters_.hub_inertia_index(i)] = hubs_[i].inertia;
    parameters_[parameters_.hub_friction_index(i)] = hubs_[i].friction;
  }
  parameters_[parameters_.payload_mass_index()] = payload_.mass;
  parameters_[parameters_.payload_inertia_index()] = payload_.inertia;
  stiffness_ = Eigen::VectorXd::Zero(dof_);
  damping_ = Eigen::VectorXd::Zero(dof_);
  for (int i = 0; i < n; ++i) {
    damping_[i] = parameters_.hub_friction(i);
    for (int j = 0; j < links_[i].modes; ++j) {
      const double w = modes_[i].omega()[j];
      stiffness_[mode_index_[i] + j] = parameters_.rigidity_scale(i) * (w * w);
      damping_[mode_index_[i] + j] = parameters_.modal_damping(i, j);
    }
  }
  if (dof_ > n) {
    Workspace ws(*this);
    Eigen::VectorXd q0 = Eigen::VectorXd::Zero(dof_);
    unchecked::mass_matrix(*this, ws, q0, ws.mass);
    Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> eig(stiffness_matrix(), ws.mass,
                                                                   Eigen::EigenvaluesOnly);
    max_omega_ = std::sqrt(std::max(0.0, eig.eigenvalues().maxCoeff()));
  }
}

// docs/theory.md §5: everything beyond joint i+1 in the straight arm, as a point
// mass with rotary inertia about joint i+1.
double Arm::default_tip_mass(int i) const {
  const int n = n_links();
  double m = payload_.mass;
  for (int k = i + 1; k < n; ++k) m += links_[k].mass() + hubs_[k].mass;
  return m;
}

double Arm::default_tip_inertia(int i) const {
  const int n = n_links();
  double J = payload_.inertia;
  double s = 0.0;  // distance of joint k from joint i+1
  for (int k = i + 1; k < n; ++k) {
    const Hub& hub = hubs_[k];
    J += hub.inertia + hub.mass * s * s;  // hub i+1 sits at s = 0
    const double l = links_[k].length, rho = links_[k].mass_per_length;
    J += rho * ((s + l) * (s + l) * (s + l) - s * s * s) / 3.0;
    s += l;
  }
  J += payload_.mass * s * s;
  return J;
}

Arm Arm::with_gravity(const Eigen::Vector2d& gravity) const {
  return Arm(links_, hubs_, payload_, gravity, geometric_stiffening_);
}

Arm Arm::with_geometric_stiffening(bool on) const { return Arm(links_, hubs_, payload_, gravity_, on); }

}  // namespace flexarm
