// Parameters of one flexible link (docs/theory.md §1): an Euler–Bernoulli beam of
// length l, mass per unit length rho and flexural rigidity EI, described by a
// number of assumed modes (0 makes the link rigid). This is a plain parameter
// record: the solved modes live in LinkModes, the assembled arm in Arm.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace flexarm {

struct Link {
  double length = 1.0;             // l [m], > 0
  double mass_per_length = 1.0;    // rho [kg/m], > 0
  double flexural_rigidity = 1.0;  // EI [N m^2], > 0
  int modes = 2;                   // number of assumed modes m_i, 0 = rigid link
  // Modal damping ratios zeta_ij [-]: empty (no damping), one value for every
  // mode, or exactly `modes` values.
  std::vector<double> damping_ratio;
  // Tip body seen by this link's mode shapes (docs/theory.md §5). When unset, the
  // arm computes the default (everything beyond the next joint, straight arm).
  std::optional<double> tip_mass;     // M_L [kg]
  std::optional<double> tip_inertia;  // J_L [kg m^2]

  // Rectangular solid section of width w and depth d (bending makes d the
  // depth): rho = density w d, EI = E w d^3 / 12.
  static Link rectangular(double length, double width, double depth, double youngs_modulus,
                          double density, int modes = 2);

  double mass() const { return mass_per_length * length; }
  // Damping ratio of mode j (0-based), from the rule above.
  double damping_ratio_of(int j) const;
  // Throws std::invalid_argument naming the field (prefixed by `name`).
  void validate(const std::string& name = "link") const;
};

// Largest mode count accepted per link.
constexpr int max_modes_per_link = 60;

}  // namespace flexarm
