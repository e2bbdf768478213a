#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "bindings.hpp"
#include "flexarm/link.hpp"
#include "flexarm/modes.hpp"

namespace py = pybind11;

namespace flexarm::python {
namespace {

// One damping ratio for every mode, a sequence of one per mode, or None.
std::vector<double> damping_ratios(const py::object& value) {
  if (value.is_none()) return {};
  if (py::isinstance<py::float_>(value) || py::isinstance<py::int_>(value)) return {value.cast<double>()};
  try {
    return value.cast<std::vector<double>>();
  } catch (const py::cast_error&) {
    throw py::value_error("damping_ratio = " + std::string(py::repr(value)) +
                          " is invalid: expected a number or a list of numbers, one per mode");
  }
}

}  // namespace

// Long by design: one pybind11 chain per bound class, an entry per bound name
// (declarative; split, a class's bindings would be spread over functions).
void bind_modes(py::module_& m) {
  m.def("frequency_roots", &frequency_roots, py::arg("count"), py::arg("mass_ratio") = 0.0,
        py::arg("inertia_ratio") = 0.0,
        R"(First `count` roots λ = βl of the clamped beam frequency equation with a tip body.

mass_ratio μ = M_L/(ρl), inertia_ratio η = J_L/(ρl³) (both >= 0, dimensionless).
Returns an array of shape (count,), increasing. Roots are isolated by an exact
root count (Wittrick–Williams), so none is skipped or repeated, and refined by
Brent's method to full double precision. ω_j = λ_j² √(EI/(ρ l⁴)).)");
  m.def("frequency_equation", &frequency_equation, py::arg("lam"), py::arg("mass_ratio") = 0.0,
        py::arg("inertia_ratio") = 0.0,
        "The dimensionless frequency equation of docs/theory.md §5 divided by cosh(λ).");
  m.def("count_roots_below", &count_roots_below, py::arg("lam"), py::arg("mass_ratio") = 0.0,
        py::arg("inertia_ratio") = 0.0,
        "Number of roots of the frequency equation strictly below λ (Wittrick–Williams count).");

  py::class_<Link>(m, "Link", py::dynamic_attr(),
                   R"(Parameters of one flexible link (SI units).

length [m], mass_per_length ρ [kg/m], flexural_rigidity EI [N m²], modes (0 = rigid),
damping_ratio: one modal damping ratio ζ for every mode or a list of `modes` values,
tip_mass [kg] / tip_inertia [kg m²]: override the tip body the mode shapes see
(default: everything beyond the next joint in the straight arm, docs/theory.md §5).)")
      .def(py::init([](double length, double mass_per_length, double flexural_rigidity, int modes,
                       py::object damping_ratio, std::optional<double> tip_mass,
                       std::optional<double> tip_inertia) {
             Link link;
             link.length = length;
             link.mass_per_length = mass_per_length;
             link.flexural_rigidity = flexural_rigidity;
             link.modes = modes;
             link.damping_ratio = damping_ratios(damping_ratio);
             link.tip_mass = tip_mass;
             link.tip_inertia = tip_inertia;
             link.validate("link");
             return link;
           }),
           py::arg("length"), py::arg("mass_per_length"), py::arg("flexural_rigidity"),
           py::arg("modes") = 2, py::arg("damping_ratio") = 0.0, py::arg("tip_mass") = py::none(),
           py::arg("tip_inertia") = py::none())
      .def_static("rectangular",
                  [](double length, double width, double depth, double youngs_modulus, double density, int modes,
                     py::object damping_ratio, std::optional<double> tip_mass, std::optional<double> tip_inertia) {
                    Link link = Link::rectangular(length, width, depth, youngs_modulus, density, modes);
                    link.damping_ratio = damping_ratios(damping_ratio);
                    link.tip_mass = tip_mass;
                    link.tip_inertia = tip_inertia;
                    link.validate("link");
                    return link;
                  },
                  py::arg("length"), py::arg("width"), py::arg("depth"), py::arg("youngs_modulus"),
                  py::arg("density"), py::arg("modes") = 2, py::arg("damping_ratio") = 0.0,
                  py::arg("tip_mass") = py::none(), py::arg("tip_inertia") = py::none(),
                  "A solid rectangular bar: ρ = density·width·depth, EI = E·width·depth³/12 (SI units);\n"
                  "the other arguments as for Link().")
      .def_readonly("length", &Link::length)
      .def_readonly("mass_per_length", &Link::mass_per_length)
      .def_readonly("flexural_rigidity", &Link::flexural_rigidity)
      .def_readonly("modes", &Link::modes)
      .def_readonly("damping_ratio", &Link::damping_ratio)
      .def_readonly("tip_mass", &Link::tip_mass)
      .def_readonly("tip_inertia", &Link::tip_inertia)
      .def_property_readonly("mass", &Link::mass, "ρ l [kg]")
      .def("__repr__", [](const Link& l) {
        return "Link(length=" + std::to_string(l.length) + ", mass_per_length=" +
               std::to_string(l.mass_per_length) + ", flexural_rigidity=" +
               std::to_string(l.flexural_rigidity) + ", modes=" + std::to_string(l.modes) + ")";
      });

  py::class_<LinkModes>(m, "LinkModes", R"(Solved modes of one link with its tip body (docs/theory.md §5).

Shapes are normalised to unit modal mass including the tip body, φ_j(l) > 0.)")
      .def(py::init<const Link&, double, double, bool>(), py::arg("link"), py::arg("tip_mass") = 0.0,
           py::arg("tip_inertia") = 0.0, py::arg("with_shortening") = false)
      .def_property_readonly("has_shortening", &LinkModes::has_shortening,
                             "whether the shortening integrals of docs/theory.md §8 were computed")
      .def("shortening", &LinkModes::shortening_matrix, py::arg("x"),
           "H(x) = ∫_0^x φ'φ'ᵀ ds [1/m], shape (modes, modes): a point at x shortens axially by ½ δᵀH(x)δ.")
      .def_property_readonly("tip_shortening", &LinkModes::tip_shortening, "H(l), shape (modes, modes)")
      .def_property_readonly("shortening_mass", &LinkModes::shortening_mass, "∫ρ H dx, shape (modes, modes)")
      .def_property_readonly("shortening_first_moment", &LinkModes::shortening_first_moment,
                             "∫ρ x H dx, shape (modes, modes)")
      .def_property_readonly("shortening_coupling", [](const LinkModes& lm) {
             const int m = lm.count();
             py::array_t<double> out({m, m, m});
             auto v = out.mutable_unchecked<3>();
             for (int l = 0; l < m; ++l)
               for (int j = 0; j < m; ++j)
                 for (int k = 0; k < m; ++k) v(l, j, k) = lm.has_shortening() ? lm.shortening_coupling()(l, j * m + k) : 0.0;
             return out;
           }, "∫ρ φ_l H_jk dx as an array [l, j, k] (zeros without has_shortening)")
      .def_property_readonly("shortening_inertia", [](const LinkModes& lm) {
             const int m = lm.count();
             py::array_t<double> out({m, m, m, m});
             auto v = out.mutable_unchecked<4>();
             for (int j = 0; j < m; ++j)
               for (int k = 0; k < m; ++k)
                 for (int r = 0; r < m; ++r)
                   for (int t = 0; t < m; ++t) v(j, k, r, t) = lm.has_shortening() ? lm.shortening_inertia(j, k, r, t) : 0.0;
             return out;
           }, "∫ρ H_jk H_rs dx as an array [j, k, r, s] (zeros without has_shortening)")
      .def_property_readonly("count", &LinkModes::count)
      .def_property_readonly("length", &LinkModes::length)
      .def_property_readonly("tip_mass", &LinkModes::tip_mass)
      .def_property_readonly("tip_inertia", &LinkModes::tip_inertia)
      .def_property_readonly("lam", &LinkModes::lambda, "λ_j = β_j l, shape (modes,)")
      .def_property_readonly("beta", &LinkModes::beta, "β_j [1/m], shape (modes,)")
      .def_property_readonly("omega", &LinkModes::omega, "ω_j [rad/s], shape (modes,)")
      .def_property_readonly("frequency_hz", &LinkModes::frequency_hz, "ω_j/2π [Hz], shape (modes,)")
      .def("shape",
           [](const LinkModes& lm, const Eigen::VectorXd& x, int derivative) { return lm.shapes(x, derivative); },
           py::arg("x"), py::arg("derivative") = 0,
           "φ_j^(derivative)(x) for x in metres from the joint: array of shape (modes, len(x)).")
      .def_property_readonly("mass_integral", &LinkModes::mass_integral, "∫ρφ_j dx, shape (modes,)")
      .def_property_readonly("first_moment_integral", &LinkModes::first_moment_integral,
                             "∫ρ x φ_j dx, shape (modes,)")
      .def_property_readonly("beam_mass_matrix", &LinkModes::beam_mass_matrix,
                             "∫ρ φ_j φ_k dx (beam only, without the tip body), shape (modes, modes)")
      .def_property_readonly("beam_stiffness_matrix", &LinkModes::beam_stiffness_matrix,
                             "∫EI φ_j'' φ_k'' dx = diag(ω²) (computed by quadrature, a check)")
      .def_property_readonly("tip_value", &LinkModes::tip_value, "φ_j(l), shape (modes,)")
      .def_property_readonly("tip_slope", &LinkModes::tip_slope, "φ_j'(l), shape (modes,)")
      .def("tip_condition_residual", &LinkModes::tip_condition_residual, py::arg("mode"),
           "Backward errors of the two tip boundary conditions of a mode (0-based).")
      .def("coefficients", &LinkModes::coefficients, py::arg("mode"),
           "Coefficients (a, b, c, d) of φ = a cos βx + b sin βx + c e^{−βx} + d e^{−β(l−x)}.");
}

}  // namespace flexarm::python
