// Equations of motion of docs/theory.md §4:
//   M(q) q̈ + h(q, q̇) + K q + D q̇ + G(q) = B τ,  B = [I_n; 0]
// (with elastic joints, docs/theory.md §21: τ_i acts on the motor coordinate
// of joint i, B's column i is e_{arm.input_index(i)}, and K, D hold the joint
// springs and dampers).
// M comes from composite inertias of the chain beyond each coordinate
// (O(N²)); h, G and the inverse dynamics from a recursive Newton–Euler pass
// over the links with the modal integrals (O(N + Σ m_i²)). Nothing is
// differentiated numerically at run time. Both are written once for any
// scalar type and read every physical parameter through the arm's π
// (parameters.hpp); these functions evaluate them in double.
//
// Every function checks the sizes and finiteness of its inputs and throws
// std::invalid_argument naming the argument; the workspace must belong to an
// arm of the same shape.
#pragma once

#include <Eigen/Core>

#include "flexarm/arm.hpp"
#include "flexarm/workspace.hpp"

namespace flexarm {

using VectorRef = Eigen::Ref<const Eigen::VectorXd>;

// M(q), N×N, symmetric positive definite.
void mass_matrix(const Arm& arm, Workspace& ws, const VectorRef& q, Eigen::Ref<Eigen::MatrixXd> M);
// h(q, q̇): Coriolis and centrifugal forces, h_k = Σ (∂M_ka/∂q_b − ½ ∂M_ab/∂q_k) q̇_a q̇_b.
void coriolis_centrifugal(const Arm& arm, Workspace& ws, const VectorRef& q, const VectorRef& qd,
                          Eigen::Ref<Eigen::VectorXd> h);
// G(q) = ∂U_gravity/∂q.
void gravity_forces(const Arm& arm, Workspace& ws, const VectorRef& q, Eigen::Ref<Eigen::VectorXd> G);
// M q̈ + h + K q + D q̇ + G: the generalised force (B τ in the input rows) needed for q̈.
void inverse_dynamics(const Arm& arm, Workspace& ws, const VectorRef& q, const VectorRef& qd,
                      const VectorRef& qdd, Eigen::Ref<Eigen::VectorXd> force);
// q̈ for joint torques τ (n entries).
void forward_dynamics(const Arm& arm, Workspace& ws, const VectorRef& q, const VectorRef& qd,
                      const VectorRef& tau, Eigen::Ref<Eigen::VectorXd> qdd);

struct Energy {
  double kinetic = 0.0;    // T = ½ q̇ᵀ M q̇
  double potential = 0.0;  // U = ½ qᵀ K q + gravity part (docs/theory.md §4)
  double total() const { return kinetic + potential; }
};
Energy energy(const Arm& arm, Workspace& ws, const VectorRef& q, const VectorRef& qd);

// Force [N] (world frame, 2 × n) that the proximal side exerts at each joint
// on everything beyond it (link i onward, hub i's mass excluded), including
// gravity, for the motion (q, q̇, q̈).
void joint_reaction_forces(const Arm& arm, Workspace& ws, const VectorRef& q, const VectorRef& qd,
                           const VectorRef& qdd, Eigen::Ref<Eigen::Matrix2Xd> forces);

// The stiffness force ∂U_b/∂q: K q, plus at the exact level (docs/theory.md
// §19) the gradient of the exact-curvature correction, by quadrature.
Eigen::VectorXd stiffness_force(const Arm& arm, const VectorRef& q);
// Its Jacobian, the tangent stiffness ∂²U_b/∂q² (K below the exact level).
Eigen::MatrixXd tangent_stiffness(const Arm& arm, const VectorRef& q);

// Allocating conveniences.
Eigen::MatrixXd mass_matrix(const Arm& arm, const VectorRef& q);
Eigen::VectorXd forward_dynamics(const Arm& arm, const VectorRef& q, const VectorRef& qd,
                                 const VectorRef& tau);
Eigen::VectorXd inverse_dynamics(const Arm& arm, const VectorRef& q, const VectorRef& qd,
                                 const VectorRef& qdd);

namespace unchecked {
// Frames of every link and the twists of every coordinate at q, left in the
// workspace (ws.pass(), opaque) for the library's kinematics and the recorders.
void position_kinematics(const Arm& arm, Workspace& ws, const VectorRef& q);
// The same without input checks, for inner loops whose inputs were checked once.
void mass_matrix(const Arm& arm, Workspace& ws, const VectorRef& q, Eigen::Ref<Eigen::MatrixXd> M);
// M q̈ + h (+ G when with_gravity), by the recursive pass.
void inertial_forces(const Arm& arm, Workspace& ws, const VectorRef& q, const VectorRef& qd,
                     const VectorRef& qdd, bool with_gravity, Eigen::Ref<Eigen::VectorXd> out);
void forward_dynamics(const Arm& arm, Workspace& ws, const VectorRef& q, const VectorRef& qd,
                      const VectorRef& tau, Eigen::Ref<Eigen::VectorXd> qdd);
Energy energy(const Arm& arm, Workspace& ws, const VectorRef& q, const VectorRef& qd);
// out += K q (+ the exact-curvature force; scratch ws.curvature_force).
void add_stiffness_force(const Arm& arm, Workspace& ws, const VectorRef& q, Eigen::Ref<Eigen::VectorXd> out);
// S += K (+ the exact-curvature Hessian).
void add_tangent_stiffness(const Arm& arm, const VectorRef& q, Eigen::Ref<Eigen::MatrixXd> S);
// The exact-curvature correction alone: forces into out (overwritten), energy.
void add_curvature_forces(const Arm& arm, const VectorRef& q, Eigen::Ref<Eigen::VectorXd> out);
double curvature_energy(const Arm& arm, const VectorRef& q);
}  // namespace unchecked

}  // namespace flexarm
