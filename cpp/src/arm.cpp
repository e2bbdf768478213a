#include "flexarm/arm.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "flexarm/validation.hpp"
#include "joint_pass.hpp"

namespace flexarm {

const ElasticJoint& Arm::elastic_joint(int joint) const {
  const Hub& h = hubs_.at(joint);
  if (!h.joint)
    invalid("joint", std::to_string(joint), "an elastic joint (is_elastic(joint)); joint " + std::to_string(joint) +
                                                " is rigid");
  return *h.joint;
}

const char* rotor_model_name(RotorModel model) {
  return model == RotorModel::complete ? "complete" : "reduced";
}

RotorModel parse_rotor_model(const std::string& name, const std::string& field) {
  if (name == "reduced") return RotorModel::reduced;
  if (name == "complete") return RotorModel::complete;
  invalid(field, "'" + name + "'", "'reduced' (the rotor's own spin, the default) or 'complete' (docs/theory.md §21)");
}

void ElasticJoint::validate(const std::string& name) const {
  if (!(stiffness > 0.0) || !std::isfinite(stiffness))
    invalid(name + ".stiffness", detail::format_value(stiffness),
            "a finite joint stiffness k > 0 [N m/rad] (leave the joint out for a rigid joint)");
  require_non_negative(name + ".damping", damping);
  if (!(rotor_inertia > 0.0) || !std::isfinite(rotor_inertia))
    invalid(name + ".rotor_inertia", detail::format_value(rotor_inertia),
            "a finite rotor inertia J_m > 0 [kg m^2] (the motor coordinate needs inertia of its own)");
  if (!(gear_ratio > 0.0) || !std::isfinite(gear_ratio))
    invalid(name + ".gear_ratio", detail::format_value(gear_ratio), "a finite gear ratio r > 0");
  require_non_negative(name + ".motor_friction", motor_friction);
  if (rotor != RotorModel::reduced && rotor != RotorModel::complete)
    invalid(name + ".rotor", std::to_string(static_cast<int>(rotor)), "RotorModel::reduced or complete");
}

void Hub::validate(const std::string& name) const {
  if (joint) joint->validate(name + ".joint");
  require_non_negative(name + ".mass", mass);
  require_non_negative(name + ".inertia", inertia);
  require_non_negative(name + ".friction", friction);
  if (!(torque_limit > 0.0))  // also refuses NaN; +inf means no limit
    invalid(name + ".torque_limit", detail::format_value(torque_limit),
            "a torque > 0 [N m] (inf for no limit)");
}

Eigen::VectorXd Arm::torque_limits() const {
  Eigen::VectorXd out(n_links());
  for (int i = 0; i < n_links(); ++i) out[i] = hubs_[i].torque_limit;
  return out;
}

void Payload::validate(const std::string& name) const {
  require_non_negative(name + ".mass", mass);
  require_non_negative(name + ".inertia", inertia);
}

const char* geometry_name(Geometry geometry) {
  switch (geometry) {
    case Geometry::linear: return "linear";
    case Geometry::stiffened: return "stiffened";
    case Geometry::exact: return "exact";
  }
  return "?";
}

Geometry parse_geometry(const std::string& name, const std::string& field) {
  if (name == "linear") return Geometry::linear;
  if (name == "stiffened") return Geometry::stiffened;
  if (name == "exact") return Geometry::exact;
  invalid(field, "'" + name + "'", "'linear', 'stiffened' or 'exact' (docs/theory.md §3, §8, §19)");
}

Arm::Arm(std::vector<Link> links, std::vector<Hub> hubs, Payload payload, Eigen::Vector2d gravity,
         bool geometric_stiffening)
    : Arm(std::move(links), std::move(hubs), payload, gravity,
          geometric_stiffening ? Geometry::stiffened : Geometry::linear) {}

Arm::Arm(std::vector<Link> links, std::vector<Hub> hubs, Payload payload, Eigen::Vector2d gravity,
         Geometry geometry)
    : links_(std::move(links)),
      hubs_(std::move(hubs)),
      payload_(payload),
      gravity_(gravity),
      geometry_(geometry) {
  if (geometry_ != Geometry::linear && geometry_ != Geometry::stiffened && geometry_ != Geometry::exact)
    invalid("geometry", std::to_string(static_cast<int>(geometry_)), "Geometry::linear, stiffened or exact");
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
  link_dof_ = dof_;
  motor_index_.assign(n, -1);
  for (int i = 0; i < n; ++i)
    if (hubs_[i].joint) {
      motor_index_[i] = dof_++;
      elastic_.push_back(i);
      if (hubs_[i].joint->rotor == RotorModel::complete) complete_rotors_ = true;
    }
  modes_.reserve(n);
  for (int i = 0; i < n; ++i) {
    const Link& link = links_[i];
    try {
      modes_.emplace_back(link, link.tip_mass.value_or(default_tip_mass(i)),
                          link.tip_inertia.value_or(default_tip_inertia(i)), geometric_stiffening());
    } catch (const std::invalid_argument& e) {  // the mode shapes of link i with the mass beyond it
      throw std::invalid_argument("links[" + std::to_string(i) + "] (its mode shapes, with the hubs and payload "
                                  "it carries): " + e.what());
    } catch (const std::domain_error& e) {
      throw std::domain_error("links[" + std::to_string(i) + "]: " + e.what());
    }
  }
  curvature_.resize(n);
  if (exact_geometry())
    for (int i = 0; i < n; ++i) curvature_[i] = CurvatureQuadrature(modes_[i]);
  std::vector<int> counts(n);
  for (int i = 0; i < n; ++i) counts[i] = links_[i].modes;
  parameters_ = ArmParameters<double>(counts, elastic_);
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
  for (int i : elastic_) {
    const ElasticJoint& j = *hubs_[i].joint;
    parameters_[parameters_.joint_stiffness_index(i)] = j.stiffness;
    parameters_[parameters_.joint_damping_index(i)] = j.damping;
    parameters_[parameters_.reflected_inertia_index(i)] = j.reflected_inertia();
    parameters_[parameters_.motor_friction_index(i)] = j.motor_friction;
  }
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
  static std::atomic<std::uint64_t> next_shape_id{1};
  shape_id_ = next_shape_id.fetch_add(1, std::memory_order_relaxed);
}

Eigen::MatrixXd Arm::stiffness_matrix() const {
  Eigen::MatrixXd K = stiffness_.asDiagonal();
  for (int i : elastic_) detail::add_joint_coupling(K, i, motor_index_[i], parameters_.joint_stiffness(i));
  return K;
}

Eigen::MatrixXd Arm::damping_matrix() const {
  Eigen::MatrixXd D = damping_.asDiagonal();
  for (int i : elastic_) {
    detail::add_joint_coupling(D, i, motor_index_[i], parameters_.joint_damping(i));
    D(motor_index_[i], motor_index_[i]) += parameters_.motor_friction(i);
  }
  return D;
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
  return Arm(links_, hubs_, payload_, gravity, geometry_);
}

Arm Arm::with_geometric_stiffening(bool on) const {
  return Arm(links_, hubs_, payload_, gravity_, on ? Geometry::stiffened : Geometry::linear);
}

Arm Arm::with_geometry(Geometry geometry) const { return Arm(links_, hubs_, payload_, gravity_, geometry); }

}  // namespace flexarm
