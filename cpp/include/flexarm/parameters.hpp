// The physical parameters π that the equations of motion are linear in, for a
// fixed mode basis (docs/theory.md §17):
//
//   M(q) q̈ + h(q, q̇) + K q + D q̇ + G(q) = Y(q, q̇, q̈) π
//
// Per link i, in this order: the scale of its mass per length ρ_i and the
// scale of its flexural rigidity EI_i (both 1 for the arm as built: every
// ρ-weighted modal integral and K are the nominal ones times the scale, the
// mode shapes stay fixed), then its modal damping coefficients c_ij = 2 ζ_ij ω_ij
// [1/s]; then per hub i its mass, rotary inertia and viscous friction; then the
// payload's mass and rotary inertia; then per elastic joint (docs/theory.md §21),
// in joint order, its stiffness k, damping d, reflected rotor inertia J_m r² and
// motor friction b_m (the gear ratio r is known: it is not part of π). Gravity
// is not part of π.
//
// ArmParameters<S> is π stored as the scalar type S (double for the arm as
// built; a dual number or a symbolic type to differentiate with respect to π or
// to build symbolic functions of it). The equations of motion read every
// parameter through it, so evaluating them with S = double and the nominal π
// gives the arm's numbers exactly (a scale of exactly 1 multiplies nothing).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace flexarm {

template <class S>
class ArmParameters {
 public:
  ArmParameters() = default;
  // Layout from the mode count of every link; all values zero.
  explicit ArmParameters(const std::vector<int>& mode_counts, const std::vector<int>& elastic_joints = {})
      : elastic_(elastic_joints) {
    int k = 0;
    for (int m : mode_counts) {
      link_start_.push_back(k);
      modes_.push_back(m);
      k += 2 + m;
    }
    hub_start_ = k;
    k += 3 * static_cast<int>(mode_counts.size());
    payload_start_ = k;
    joint_start_ = k + 2;
    joint_slot_.assign(mode_counts.size(), -1);
    for (std::size_t e = 0; e < elastic_.size(); ++e) joint_slot_.at(elastic_[e]) = static_cast<int>(e);
    values_.assign(static_cast<std::size_t>(joint_start_ + 4 * static_cast<int>(elastic_.size())), S(0.0));
  }

  int size() const { return static_cast<int>(values_.size()); }
  int n_links() const { return static_cast<int>(modes_.size()); }
  int mode_count(int link) const { return modes_[link]; }
  // The elastic joints' indices, in order.
  const std::vector<int>& elastic_joints() const { return elastic_; }

  // π as one vector, in the order described above (and of parameter_names()).
  const std::vector<S>& values() const { return values_; }
  std::vector<S>& values() { return values_; }
  const S& operator[](int k) const { return values_[k]; }
  S& operator[](int k) { return values_[k]; }

  // Index in π of each named parameter.
  int density_scale_index(int link) const { return link_start_[link]; }
  int rigidity_scale_index(int link) const { return link_start_[link] + 1; }
  int modal_damping_index(int link, int mode) const { return link_start_[link] + 2 + mode; }
  int hub_mass_index(int hub) const { return hub_start_ + 3 * hub; }
  int hub_inertia_index(int hub) const { return hub_start_ + 3 * hub + 1; }
  int hub_friction_index(int hub) const { return hub_start_ + 3 * hub + 2; }
  int payload_mass_index() const { return payload_start_; }
  int payload_inertia_index() const { return payload_start_ + 1; }
  // Of an elastic joint (joint index, not its rank among the elastic joints).
  int joint_stiffness_index(int joint) const { return joint_start_ + 4 * joint_slot_[joint]; }
  int joint_damping_index(int joint) const { return joint_start_ + 4 * joint_slot_[joint] + 1; }
  int reflected_inertia_index(int joint) const { return joint_start_ + 4 * joint_slot_[joint] + 2; }
  int motor_friction_index(int joint) const { return joint_start_ + 4 * joint_slot_[joint] + 3; }

  const S& density_scale(int link) const { return values_[density_scale_index(link)]; }
  const S& rigidity_scale(int link) const { return values_[rigidity_scale_index(link)]; }
  const S& modal_damping(int link, int mode) const { return values_[modal_damping_index(link, mode)]; }
  const S& hub_mass(int hub) const { return values_[hub_mass_index(hub)]; }
  const S& hub_inertia(int hub) const { return values_[hub_inertia_index(hub)]; }
  const S& hub_friction(int hub) const { return values_[hub_friction_index(hub)]; }
  const S& payload_mass() const { return values_[payload_mass_index()]; }
  const S& payload_inertia() const { return values_[payload_inertia_index()]; }
  const S& joint_stiffness(int joint) const { return values_[joint_stiffness_index(joint)]; }
  const S& joint_damping(int joint) const { return values_[joint_damping_index(joint)]; }
  const S& reflected_inertia(int joint) const { return values_[reflected_inertia_index(joint)]; }
  const S& motor_friction(int joint) const { return values_[motor_friction_index(joint)]; }

  // Names of the entries of π, e.g. "links[0].density_scale", "links[1].modal_damping[0]",
  // "hubs[1].mass", "payload.inertia", "joints[0].stiffness".
  std::vector<std::string> names() const {
    std::vector<std::string> out(values_.size());
    for (int i = 0; i < n_links(); ++i) {
      const std::string link = "links[" + std::to_string(i) + "].";
      out[density_scale_index(i)] = link + "density_scale";
      out[rigidity_scale_index(i)] = link + "rigidity_scale";
      for (int j = 0; j < modes_[i]; ++j)
        out[modal_damping_index(i, j)] = link + "modal_damping[" + std::to_string(j) + "]";
      const std::string hub = "hubs[" + std::to_string(i) + "].";
      out[hub_mass_index(i)] = hub + "mass";
      out[hub_inertia_index(i)] = hub + "inertia";
      out[hub_friction_index(i)] = hub + "friction";
    }
    out[payload_mass_index()] = "payload.mass";
    out[payload_inertia_index()] = "payload.inertia";
    for (int i : elastic_) {
      const std::string joint = "joints[" + std::to_string(i) + "].";
      out[joint_stiffness_index(i)] = joint + "stiffness";
      out[joint_damping_index(i)] = joint + "damping";
      out[reflected_inertia_index(i)] = joint + "reflected_inertia";
      out[motor_friction_index(i)] = joint + "motor_friction";
    }
    return out;
  }

  // The same layout with every value converted to T (T constructible from S),
  // e.g. the nominal π as dual numbers before seeding directions.
  template <class T>
  ArmParameters<T> cast() const {
    ArmParameters<T> out(modes_, elastic_);
    for (int k = 0; k < size(); ++k) out[k] = T(values_[k]);
    return out;
  }

 private:
  std::vector<S> values_;
  std::vector<int> link_start_, modes_, elastic_, joint_slot_;
  int hub_start_ = 0, payload_start_ = 0, joint_start_ = 0;
};

}  // namespace flexarm
