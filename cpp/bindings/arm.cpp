#include <pybind11/eigen.h>
#include <cmath>
#include <limits>
#include <pybind11/stl.h>

#include "arm_binding.hpp"
#include "bindings.hpp"
#include "flexarm/dynamics.hpp"
#include "flexarm/kinematics.hpp"
#include "flexarm/linear_analysis.hpp"
#include "flexarm/validation.hpp"

namespace py = pybind11;

namespace flexarm::python {
namespace {

Joints parse_joints(const std::string& joints) {
  if (joints == "locked") return Joints::locked;
  if (joints == "free") return Joints::free;
  throw py::value_error("joints = '" + joints + "' is invalid: expected 'locked' or 'free'");
}

Eigen::VectorXd optional_q(const BoundArm& a, const py::object& q) {
  if (q.is_none()) return Eigen::VectorXd::Zero(a.model.dof());
  return as_vector(q, "q", a.model.dof());
}

py::tuple link_state(const Link& l) {
  return py::make_tuple(l.length, l.mass_per_length, l.flexural_rigidity, l.modes, l.damping_ratio,
                        l.tip_mass, l.tip_inertia);
}

Link link_from_state(const py::tuple& t) {
  if (t.size() != 7) throw std::runtime_error("invalid Link state");
  Link l;
  l.length = t[0].cast<double>();
  l.mass_per_length = t[1].cast<double>();
  l.flexural_rigidity = t[2].cast<double>();
  l.modes = t[3].cast<int>();
  l.damping_ratio = t[4].cast<std::vector<double>>();
  l.tip_mass = t[5].cast<std::optional<double>>();
  l.tip_inertia = t[6].cast<std::optional<double>>();
  return l;
}

py::tuple joint_state(const ElasticJoint& j) {
  return py::make_tuple(j.stiffness, j.damping, j.rotor_inertia, j.gear_ratio, j.motor_friction,
                        std::string(rotor_model_name(j.rotor)));
}

ElasticJoint joint_from_state(const py::tuple& t) {
  if (t.size() != 6) throw std::runtime_error("invalid ElasticJoint state");
  ElasticJoint j{t[0].cast<double>(), t[1].cast<double>(), t[2].cast<double>(), t[3].cast<double>(),
                 t[4].cast<double>(), parse_rotor_model(t[5].cast<std::string>())};
  return j;
}

// (mass, inertia, friction[, torque_limit[, joint]]): pickles written before the
// limit have three entries, before elastic joints four.
Hub hub_from_state(const py::tuple& t) {
  if (t.size() < 3 || t.size() > 5) throw std::runtime_error("invalid Hub state");
  Hub h{t[0].cast<double>(), t[1].cast<double>(), t[2].cast<double>()};
  if (t.size() >= 4) h.torque_limit = t[3].cast<double>();
  if (t.size() == 5 && !t[4].is_none()) h.joint = joint_from_state(t[4].cast<py::tuple>());
  return h;
}

int checked_joint(const BoundArm& a, int joint) {
  if (joint < 0 || joint >= a.model.n_links())
    throw py::index_error("joint = " + std::to_string(joint) + " is invalid: expected 0 to " +
                          std::to_string(a.model.n_links() - 1));
  return joint;
}

std::string joint_repr(const ElasticJoint& j) {
  std::string s = "ElasticJoint(stiffness=" + detail::format_value(j.stiffness) +
                  ", rotor_inertia=" + detail::format_value(j.rotor_inertia) +
                  ", gear_ratio=" + detail::format_value(j.gear_ratio);
  if (j.damping != 0.0) s += ", damping=" + detail::format_value(j.damping);
  if (j.motor_friction != 0.0) s += ", motor_friction=" + detail::format_value(j.motor_friction);
  if (j.rotor != RotorModel::reduced) s += ", rotor='" + std::string(rotor_model_name(j.rotor)) + "'";
  return s + ")";
}

}  // namespace

// Long by design: one pybind11 chain per bound class, an entry per bound name
// (declarative; split, a class's bindings would be spread over functions).
void bind_arm(py::module_& m) {
  // Link pickling lives here with the other model records.
  py::class_<Link> link_class = py::reinterpret_borrow<py::class_<Link>>(m.attr("Link"));
  link_class.def(py::pickle([](const Link& l) { return link_state(l); },
                            [](const py::tuple& t) { return link_from_state(t); }));

  py::class_<ElasticJoint>(m, "ElasticJoint", R"(An elastic joint (docs/theory.md §21): a motor with rotor inertia
rotor_inertia = J_m [kg m²] and gear ratio gear_ratio = r (> 0) drives the link through a joint spring
stiffness = k [N m/rad] (> 0) and damper damping = d [N m s/rad]; motor_friction = b_m [N m s/rad] acts
on the motor rate (link side). The joint adds the motor coordinate q_m (link-side radians) after every
joint angle and modal coordinate; the joint's torque (after the gear) acts on q_m. rotor: 'reduced'
(the rotor's own spin, ½ J_m r² q̇_m², the default) or 'complete' (the rotor also turns with its
carrier; not at geometry 'exact').)")
      .def(py::init([](double stiffness, double rotor_inertia, double gear_ratio, double damping,
                       double motor_friction, const std::string& rotor) {
             ElasticJoint j{stiffness, damping, rotor_inertia, gear_ratio, motor_friction,
                            parse_rotor_model(rotor, "joint.rotor")};
             j.validate("joint");
             return j;
           }),
           py::arg("stiffness"), py::arg("rotor_inertia"), py::arg("gear_ratio") = 1.0, py::arg("damping") = 0.0,
           py::arg("motor_friction") = 0.0, py::arg("rotor") = "reduced")
      .def_readonly("stiffness", &ElasticJoint::stiffness, "k [N m/rad]")
      .def_readonly("damping", &ElasticJoint::damping, "d [N m s/rad], on q̇_m − θ̇")
      .def_readonly("rotor_inertia", &ElasticJoint::rotor_inertia, "J_m [kg m²], about the rotor's axis")
      .def_readonly("gear_ratio", &ElasticJoint::gear_ratio, "r = rotor angle / link-side motor angle")
      .def_readonly("motor_friction", &ElasticJoint::motor_friction, "b_m [N m s/rad], on q̇_m")
      .def_property_readonly("rotor", [](const ElasticJoint& j) { return std::string(rotor_model_name(j.rotor)); },
                             "'reduced' or 'complete'")
      .def_property_readonly("reflected_inertia", &ElasticJoint::reflected_inertia, "J_m r² [kg m²]")
      .def("__repr__", &joint_repr)
      .def(py::pickle([](const ElasticJoint& j) { return joint_state(j); },
                      [](const py::tuple& t) { return joint_from_state(t); }));

  py::class_<Hub>(m, "Hub", R"(Actuator at a joint: mass [kg], rotary inertia [kg m²], viscous friction [N m s/rad],
and torque_limit [N m] (> 0, inf: none), the largest |τ| its motor gives. The limit is data for
planners, controllers and the learning environments; simulate never clips by itself. joint: an
ElasticJoint (the motor drives the link through a joint spring, docs/theory.md §21) or None (a rigid
joint, the default); with one, the torque and its limit are the motor's, after the gear.)")
      .def(py::init([](double mass, double inertia, double friction, double torque_limit,
                       std::optional<ElasticJoint> joint) {
             Hub h{mass, inertia, friction, torque_limit, joint};
             h.validate("hub");
             return h;
           }),
           py::arg("mass") = 0.0, py::arg("inertia") = 0.0, py::arg("friction") = 0.0,
           py::arg("torque_limit") = std::numeric_limits<double>::infinity(), py::arg("joint") = py::none())
      .def_readonly("mass", &Hub::mass)
      .def_readonly("inertia", &Hub::inertia)
      .def_readonly("friction", &Hub::friction)
      .def_readonly("torque_limit", &Hub::torque_limit, "largest |τ| of the motor [N m] (inf: no limit)")
      .def_readonly("joint", &Hub::joint, "the ElasticJoint, or None for a rigid joint")
      .def("__repr__", [](const Hub& h) {
        std::string s = "Hub(mass=" + std::to_string(h.mass) + ", inertia=" + std::to_string(h.inertia) +
                        ", friction=" + std::to_string(h.friction);
        if (std::isfinite(h.torque_limit)) s += ", torque_limit=" + std::to_string(h.torque_limit);
        if (h.joint) s += ", joint=" + joint_repr(*h.joint);
        return s + ")";
      })
      .def(py::pickle(
          [](const Hub& h) {
            return py::make_tuple(h.mass, h.inertia, h.friction, h.torque_limit,
                                  h.joint ? py::object(joint_state(*h.joint)) : py::object(py::none()));
          },
          [](const py::tuple& t) { return hub_from_state(t); }));

  py::class_<Payload>(m, "Payload", "Point mass [kg] with rotary inertia [kg m²] at the tip of the last link.")
      .def(py::init([](double mass, double inertia) {
             Payload p{mass, inertia};
             p.validate("payload");
             return p;
           }),
           py::arg("mass") = 0.0, py::arg("inertia") = 0.0)
      .def_readonly("mass", &Payload::mass)
      .def_readonly("inertia", &Payload::inertia)
      .def("__repr__", [](const Payload& p) {
        return "Payload(mass=" + std::to_string(p.mass) + ", inertia=" + std::to_string(p.inertia) + ")";
      })
      .def(py::pickle([](const Payload& p) { return py::make_tuple(p.mass, p.inertia); },
                      [](const py::tuple& t) { return Payload{t[0].cast<double>(), t[1].cast<double>()}; }));

  py::class_<BoundArm>(m, "Arm", py::dynamic_attr(), R"(Planar n-link arm with flexible links (docs/theory.md).

Arm(links, hubs, payload=Payload(), gravity=(0.0, 0.0), geometric_stiffening=None, geometry=None): one
Hub per link. Generalised coordinates q = (θ_0..θ_{n-1}, δ of link 0, ..., δ of link n-1, then the motor
coordinate of every elastic joint, docs/theory.md §21), length dof = n + Σ modes + n_elastic. geometry: 'linear' (the classical assumed-mode model), 'stiffened' (the links shorten
as they bend, inextensible to second order, docs/theory.md §8: the stiffening by axial, centrifugal and
gravity, forces; the default) or 'exact' (stiffened, with the exact tip rotation asin w'(l) and the exact
curvature in the bending energy, docs/theory.md §19). geometric_stiffening=True/False is the earlier
spelling of 'stiffened'/'linear'. Immutable after construction.)")
      .def(py::init([](std::vector<Link> links, std::vector<Hub> hubs, Payload payload, py::object gravity,
                       py::object stiffening, py::object geometry) {
             Eigen::Vector2d g = as_vector(gravity, "gravity", 2);
             Geometry level = default_geometry;
             if (!stiffening.is_none()) {
               if (!py::isinstance<py::bool_>(stiffening))
                 throw py::value_error("geometric_stiffening = " + std::string(py::repr(stiffening)) +
                                       " is invalid: expected True or False");
               level = stiffening.cast<bool>() ? Geometry::stiffened : Geometry::linear;
             }
             if (!geometry.is_none()) {
               if (!py::isinstance<py::str>(geometry))
                 throw py::value_error("geometry = " + std::string(py::repr(geometry)) +
                                       " is invalid: expected 'linear', 'stiffened' or 'exact'");
               const Geometry chosen = parse_geometry(geometry.cast<std::string>());
               if (!stiffening.is_none() && chosen != level)
                 throw py::value_error("geometric_stiffening = " + std::string(py::repr(stiffening)) +
                                       " contradicts geometry = '" + geometry.cast<std::string>() +
                                       "': give only geometry ('linear', 'stiffened' or 'exact')");
               level = chosen;
             }
             return BoundArm(Arm(std::move(links), std::move(hubs), payload, g, level));
           }),
           py::arg("links"), py::arg("hubs"), py::arg("payload") = Payload(),
           py::arg("gravity") = py::make_tuple(0.0, 0.0), py::arg("geometric_stiffening") = py::none(),
           py::arg("geometry") = py::none())
      .def_property_readonly("geometric_stiffening", [](const BoundArm& a) { return a.model.geometric_stiffening(); },
                             "whether the links shorten as they bend (docs/theory.md §8): True for 'stiffened' and 'exact'")
      .def_property_readonly("link_dof", [](const BoundArm& a) { return a.model.link_dof(); },
                             "n + Σ modes: the joint angles and modal coordinates (q[:link_dof])")
      .def_property_readonly("n_elastic", [](const BoundArm& a) { return a.model.n_elastic(); },
                             "number of elastic joints (docs/theory.md §21)")
      .def_property_readonly("elastic_joints", [](const BoundArm& a) { return a.model.elastic_joints(); },
                             "indices of the elastic joints, in order (their motor coordinates follow in q)")
      .def("motor_index", [](const BoundArm& a, int joint) { return a.model.motor_index(checked_joint(a, joint)); },
           py::arg("joint"), "index in q of the motor coordinate of `joint` (-1 for a rigid joint)")
      .def("input_index", [](const BoundArm& a, int joint) { return a.model.input_index(checked_joint(a, joint)); },
           py::arg("joint"), "row of q where τ_joint acts: its motor coordinate if elastic, else the joint angle")
      .def_property_readonly("geometry", [](const BoundArm& a) { return std::string(geometry_name(a.model.geometry())); },
                             "the geometric level: 'linear', 'stiffened' or 'exact' (docs/theory.md §3, §8, §19)")
      .def_property_readonly("curvature_points", [](const BoundArm& a) {
             std::vector<int> p;
             for (int i = 0; i < a.model.n_links(); ++i) p.push_back(a.model.exact_geometry() ? a.model.curvature(i).points() : 0);
             return p;
           }, "Gauss points per link of the exact-curvature quadrature (0 below the exact level)")
      .def_property_readonly("n_links", [](const BoundArm& a) { return a.model.n_links(); })
      .def_property_readonly("dof", [](const BoundArm& a) { return a.model.dof(); }, "N = n + Σ modes")
      .def_property_readonly("links", [](const BoundArm& a) { return a.model.links(); })
      .def_property_readonly("hubs", [](const BoundArm& a) { return a.model.hubs(); })
      .def_property_readonly("payload", [](const BoundArm& a) { return a.model.payload(); })
      .def_property_readonly("torque_limits", [](const BoundArm& a) { return a.model.torque_limits(); },
                             "per-joint motor torque limits [N m], shape (n_links,) (inf: none; hubs[i].torque_limit)")
      .def_property_readonly("gravity", [](const BoundArm& a) { return Eigen::Vector2d(a.model.gravity()); },
                             "gravity vector in the plane [m/s²], shape (2,)")
      .def_property_readonly("max_angular_frequency", [](const BoundArm& a) { return a.model.max_angular_frequency(); },
                             "highest natural frequency of the straight arm, joints free [rad/s]")
      .def("parameters", [](const BoundArm& a) { return a.model.parameter_vector(); },
           "The parameters π the equations are linear in (docs/theory.md §17), shape (P,): per link the density "
           "and rigidity scales (1 as built) and the modal damping coefficients 2ζω, per hub mass, inertia and "
           "friction, then payload mass and inertia; names in parameter_names().")
      .def("parameter_names", [](const BoundArm& a) { return a.model.parameter_names(); },
           "Names of the entries of parameters(), e.g. 'links[0].density_scale', 'hubs[1].mass'.")
      .def("modes", [](const BoundArm& a, int i) {
             if (i < 0 || i >= a.model.n_links()) throw py::index_error("link " + std::to_string(i) + " out of range");
             return a.model.modes(i);
           }, py::arg("link"), "Solved modes of a link (0-based) with the tip body it sees.")
      .def("mode_index", [](const BoundArm& a, int i) {
             if (i < 0 || i >= a.model.n_links()) throw py::index_error("link " + std::to_string(i) + " out of range");
             return a.model.mode_index(i);
           }, py::arg("link"), "Index in q of the link's first modal coordinate.")
      .def("mode_count", [](const BoundArm& a, int i) {
             if (i < 0 || i >= a.model.n_links()) throw py::index_error("link " + std::to_string(i) + " out of range");
             return a.model.mode_count(i);
           }, py::arg("link"))
      .def("default_tip_body", [](const BoundArm& a, int i) {
             if (i < 0 || i >= a.model.n_links()) throw py::index_error("link " + std::to_string(i) + " out of range");
             return py::make_tuple(a.model.default_tip_mass(i), a.model.default_tip_inertia(i));
           }, py::arg("link"), "(M_L, J_L) of docs/theory.md §5 for a link, before any override.")
      .def("mass_matrix", [](BoundArm& a, const py::object& q) {
             Eigen::MatrixXd M(a.model.dof(), a.model.dof());
             mass_matrix(a.model, a.ws, as_vector(q, "q", a.model.dof()), M);
             return M;
           }, py::arg("q"), "M(q), shape (N, N).")
      .def("coriolis_centrifugal", [](BoundArm& a, const py::object& q, const py::object& qd) {
             Eigen::VectorXd h(a.model.dof());
             coriolis_centrifugal(a.model, a.ws, as_vector(q, "q", a.model.dof()), as_vector(qd, "qd", a.model.dof()), h);
             return h;
           }, py::arg("q"), py::arg("qd"), "h(q, q̇) of docs/theory.md §4, shape (N,).")
      .def("gravity_forces", [](BoundArm& a, const py::object& q) {
             Eigen::VectorXd G(a.model.dof());
             gravity_forces(a.model, a.ws, as_vector(q, "q", a.model.dof()), G);
             return G;
           }, py::arg("q"), "G(q) = ∂U_gravity/∂q, shape (N,).")
      .def("stiffness_matrix", [](const BoundArm& a) { return a.model.stiffness_matrix(); },
           "K, shape (N, N): the modal stiffness and, with elastic joints, the joint springs' ±k block "
           "(the tangent stiffness at δ = 0 at every level).")
      .def("stiffness_force", [](const BoundArm& a, const py::object& q) {
             return stiffness_force(a.model, as_vector(q, "q", a.model.dof()));
           }, py::arg("q"), "∂U/∂q of the elastic energy (bending, and the joint springs), shape (N,): K q, plus the "
           "exact-curvature force at geometry 'exact'.")
      .def("tangent_stiffness", [](const BoundArm& a, const py::object& q) {
             return tangent_stiffness(a.model, as_vector(q, "q", a.model.dof()));
           }, py::arg("q"), "∂²U/∂q² of the elastic energy (bending, and the joint springs), shape (N, N): K, or its "
           "exact-curvature form at geometry 'exact'.")
      .def("damping_matrix", [](const BoundArm& a) { return a.model.damping_matrix(); }, "D, shape (N, N).")
      .def("forward_dynamics", [](BoundArm& a, const py::object& q, const py::object& qd, const py::object& tau) {
             const int N = a.model.dof();
             Eigen::VectorXd qv = as_vector(q, "q", N), qdv = as_vector(qd, "qd", N),
                             tv = as_vector(tau, "tau", a.model.n_links());
             Eigen::VectorXd qdd(N);
             forward_dynamics(a.model, a.ws, qv, qdv, tv, qdd);
             return qdd;
           }, py::arg("q"), py::arg("qd"), py::arg("tau"), "q̈ for joint torques tau (n,) [N m], shape (N,).")
      .def("inverse_dynamics", [](BoundArm& a, const py::object& q, const py::object& qd, const py::object& qdd) {
             const int N = a.model.dof();
             Eigen::VectorXd f(N);
             inverse_dynamics(a.model, a.ws, as_vector(q, "q", N), as_vector(qd, "qd", N), as_vector(qdd, "qdd", N), f);
             return f;
           }, py::arg("q"), py::arg("qd"), py::arg("qdd"), "M q̈ + h + K q + D q̇ + G, shape (N,).")
      .def("energy", [](BoundArm& a, const py::object& q, const py::object& qd) {
             const int N = a.model.dof();
             Energy e = energy(a.model, a.ws, as_vector(q, "q", N), as_vector(qd, "qd", N));
             return py::make_tuple(e.kinetic, e.potential);
           }, py::arg("q"), py::arg("qd"), "(kinetic, potential) [J].")
      .def("joint_reaction_forces", [](BoundArm& a, const py::object& q, const py::object& qd, const py::object& qdd) {
             const int N = a.model.dof();
             Eigen::Matrix2Xd F(2, a.model.n_links());
             joint_reaction_forces(a.model, a.ws, as_vector(q, "q", N), as_vector(qd, "qd", N), as_vector(qdd, "qdd", N), F);
             return Eigen::MatrixXd(F.transpose());
           }, py::arg("q"), py::arg("qd"), py::arg("qdd"),
           "Force [N] exerted at each joint on everything beyond it (gravity included), shape (n, 2).")
      .def("point_position", [](const BoundArm& a, const py::object& q, int link, const py::object& x) -> py::object {
             Eigen::VectorXd qv = as_vector(q, "q", a.model.dof());
             if (py::isinstance<py::float_>(x) || py::isinstance<py::int_>(x)) {
               Eigen::VectorXd xv(1);
               xv[0] = x.cast<double>();
               return py::cast(Eigen::Vector2d(point_positions(a.model, qv, link, xv).col(0)));
             }
             py::array_t<double, py::array::c_style | py::array::forcecast> xa(x);
             if (xa.ndim() == 0) {
               Eigen::VectorXd xv(1);
               xv[0] = *xa.data();
               return py::cast(Eigen::Vector2d(point_positions(a.model, qv, link, xv).col(0)));
             }
             if (xa.ndim() != 1) throw py::value_error("x must be a number or a 1-D array of distances [m]");
             Eigen::Map<const Eigen::VectorXd> xv(xa.data(), xa.size());
             return py::cast(Eigen::MatrixXd(point_positions(a.model, qv, link, xv).transpose()));
           }, py::arg("q"), py::arg("link"), py::arg("x"),
           "World position [m] of the point at distance x from the joint of `link`: (2,) for scalar x, (len(x), 2) for an array.")
      .def("end_effector", [](const BoundArm& a, const py::object& q) {
             return Eigen::Vector2d(end_effector(a.model, as_vector(q, "q", a.model.dof())));
           }, py::arg("q"), "End-effector position p_n(l_n) [m], shape (2,).")
      .def("tip_deflection", [](const BoundArm& a, const py::object& q, int link) {
             return tip_deflection(a.model, as_vector(q, "q", a.model.dof()), link);
           }, py::arg("q"), py::arg("link"), "w_link(l) [m], in the link's frame.")
      .def("joint_positions", [](const BoundArm& a, const py::object& q) {
             return Eigen::MatrixXd(joint_positions(a.model, as_vector(q, "q", a.model.dof())).transpose());
           }, py::arg("q"), "Joints r_0..r_{n-1} and the end effector [m], shape (n+1, 2).")
      .def("link_angles", [](const BoundArm& a, const py::object& q) {
             return link_angles(a.model, as_vector(q, "q", a.model.dof()));
           }, py::arg("q"), "Absolute angles α_i of the link frames [rad], shape (n,).")
      .def("link_shape", [](const BoundArm& a, const py::object& q, int link, int points) {
             if (points < 2) throw py::value_error("points = " + std::to_string(points) + " is invalid: expected at least 2");
             if (link < 0 || link >= a.model.n_links())
               throw py::value_error("link = " + std::to_string(link) + " is invalid: expected 0 to " + std::to_string(a.model.n_links() - 1));
             Eigen::VectorXd x = Eigen::VectorXd::LinSpaced(points, 0.0, a.model.link(link).length);
             return Eigen::MatrixXd(point_positions(a.model, as_vector(q, "q", a.model.dof()), link, x).transpose());
           }, py::arg("q"), py::arg("link"), py::arg("points") = 50,
           "Points along the deformed link for drawing [m], shape (points, 2).")
      .def("point_jacobian", [](const BoundArm& a, const py::object& q, int link, double x) {
             return Eigen::MatrixXd(point_jacobian(a.model, as_vector(q, "q", a.model.dof()), link, x));
           }, py::arg("q"), py::arg("link"), py::arg("x"), "∂p_link(x)/∂q, shape (2, N).")
      .def("point_motion", [](const BoundArm& a, const py::object& q, const py::object& qd, const py::object& qdd, int link, double x) {
             const int N = a.model.dof();
             PointMotion pm = point_motion(a.model, as_vector(q, "q", N), as_vector(qd, "qd", N), as_vector(qdd, "qdd", N), link, x);
             return py::make_tuple(pm.position, pm.velocity, pm.acceleration);
           }, py::arg("q"), py::arg("qd"), py::arg("qdd"), py::arg("link"), py::arg("x"),
           "(position, velocity, acceleration) of a material point, each (2,).")
      .def("link_center_of_mass_motion", [](const BoundArm& a, const py::object& q, const py::object& qd, const py::object& qdd, int link) {
             const int N = a.model.dof();
             PointMotion pm = link_center_of_mass_motion(a.model, as_vector(q, "q", N), as_vector(qd, "qd", N), as_vector(qdd, "qdd", N), link);
             return py::make_tuple(pm.position, pm.velocity, pm.acceleration);
           }, py::arg("q"), py::arg("qd"), py::arg("qdd"), py::arg("link"),
           "(position, velocity, acceleration) of the deformed link's centre of mass, each (2,).")
      .def("natural_frequencies", [](const BoundArm& a, const py::object& q, const std::string& joints, double spin) {
             return natural_frequencies(a.model, optional_q(a, q), parse_joints(joints), spin);
           }, py::arg("q") = py::none(), py::arg("joints") = "locked", py::arg("spin") = 0.0,
           R"(Natural frequencies [Hz] at q (default the straight arm), joints 'locked' or 'free' (Σ modes values, ascending).

spin [rad/s]: the whole arm turning rigidly about joint 0 at that rate with its joint angles held at
q's; the modal coordinates are linearised in the turning frame about their steady deflection under the
spin (spinning_equilibrium), gyroscopic terms included, without damping or gravity (docs/theory.md §13).
With spin, 'free' drops the n roots of smallest magnitude; a negative value −s marks a divergent mode
(the linear model spun past a bending frequency).)")
      .def("spinning_equilibrium", [](const BoundArm& a, const py::object& q, double spin) {
             return spinning_equilibrium(a.model, optional_q(a, q), spin);
           }, py::arg("q") = py::none(), py::arg("spin") = 0.0,
           "q with its modal coordinates at their steady deflection when the arm turns rigidly about joint 0 at spin [rad/s] (no gravity).")
      .def("natural_modes", [](const BoundArm& a, const py::object& q, const std::string& joints) {
             auto r = natural_modes(a.model, optional_q(a, q), parse_joints(joints));
             return py::make_tuple(r.first, r.second);
           }, py::arg("q") = py::none(), py::arg("joints") = "locked",
           "(frequencies [Hz], mode vectors in q as columns).")
      .def("linearize", [](const BoundArm& a, const py::object& q, const py::object& qd, const py::object& tau) {
             Eigen::VectorXd t = tau.is_none() ? Eigen::VectorXd::Zero(a.model.n_links())
                                               : as_vector(tau, "tau", a.model.n_links());
             Eigen::VectorXd v = qd.is_none() ? Eigen::VectorXd::Zero(a.model.dof()) : as_vector(qd, "qd", a.model.dof());
             auto r = linearize(a.model, optional_q(a, q), v, t);
             return py::make_tuple(r.first, r.second);
           }, py::arg("q") = py::none(), py::arg("qd") = py::none(), py::arg("tau") = py::none(),
           "(A (2N, 2N), B (2N, n)) of ẋ = A x + B u, x = (q − q0, q̇ − q̇0), u = τ − τ0, about any state (q0, q̇0)\n"
           "(default the straight arm at rest) with torque tau (default 0); exact derivatives, docs/theory.md §13.")
      .def("with_gravity", [](const BoundArm& a, const py::object& g) {
             return BoundArm(a.model.with_gravity(as_vector(g, "gravity", 2)));
           }, py::arg("gravity"), "The same arm with another gravity vector [m/s²].")
      .def(py::pickle(
          [](const BoundArm& a) {
            py::list links;
            for (const Link& l : a.model.links()) links.append(link_state(l));
            py::list hubs;
            for (const Hub& h : a.model.hubs()) hubs.append(py::make_tuple(h.mass, h.inertia, h.friction, h.torque_limit));
            return py::make_tuple(links, hubs, py::make_tuple(a.model.payload().mass, a.model.payload().inertia),
                                  Eigen::Vector2d(a.model.gravity()), a.model.geometric_stiffening(),
                                  std::string(geometry_name(a.model.geometry())));
          },
          [](const py::tuple& t) {
            std::vector<Link> links;
            for (auto item : t[0].cast<py::list>()) links.push_back(link_from_state(item.cast<py::tuple>()));
            std::vector<Hub> hubs;
            for (auto item : t[1].cast<py::list>()) {
              hubs.push_back(hub_from_state(item.cast<py::tuple>()));
            }
            auto p = t[2].cast<py::tuple>();
            Geometry level = t.size() > 4 && !t[4].cast<bool>() ? Geometry::linear : Geometry::stiffened;
            if (t.size() > 5) level = parse_geometry(t[5].cast<std::string>());
            return BoundArm(Arm(links, hubs, Payload{p[0].cast<double>(), p[1].cast<double>()},
                                t[3].cast<Eigen::Vector2d>(), level));
          }));
}

}  // namespace flexarm::python
