#include "flexarm/link.hpp"

#include "flexarm/validation.hpp"

namespace flexarm {

Link Link::rectangular(double length, double width, double depth, double youngs_modulus,
                       double density, int modes) {
  require_positive("width", width);
  require_positive("depth", depth);
  require_positive("youngs_modulus", youngs_modulus);
  require_positive("density", density);
  Link link;
  link.length = length;
  link.mass_per_length = density * width * depth;
  link.flexural_rigidity = youngs_modulus * width * depth * depth * depth / 12.0;
  link.modes = modes;
  link.validate("link");
  return link;
}

double Link::damping_ratio_of(int j) const {
  if (damping_ratio.empty()) return 0.0;
  if (damping_ratio.size() == 1) return damping_ratio[0];
  return damping_ratio.at(static_cast<std::size_t>(j));
}

void Link::validate(const std::string& name) const {
  require_positive(name + ".length", length);
  require_positive(name + ".mass_per_length", mass_per_length);
  require_positive(name + ".flexural_rigidity", flexural_rigidity);
  require_count(name + ".modes", modes, 0, max_modes_per_link);
  if (!damping_ratio.empty() && damping_ratio.size() != 1 &&
      damping_ratio.size() != static_cast<std::size_t>(modes))
    invalid(name + ".damping_ratio", std::to_string(damping_ratio.size()) + " values",
            "one value for all modes or exactly modes = " + std::to_string(modes) + " values");
  for (std::size_t j = 0; j < damping_ratio.size(); ++j)
    require_non_negative(name + ".damping_ratio[" + std::to_string(j) + "]", damping_ratio[j]);
  if (tip_mass) require_non_negative(name + ".tip_mass", *tip_mass);
  if (tip_inertia) require_non_negative(name + ".tip_inertia", *tip_inertia);
}

}  // namespace flexarm
