// Scratch space for evaluating one Arm: the frames and motion of every link
// (left by the last evaluation), the twists of the coordinates, and buffers
// for the mass matrix and its factorisation. One workspace per thread; after
// construction no evaluation allocates.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "flexarm/arm.hpp"

namespace flexarm {

class Workspace {
 public:
  explicit Workspace(const Arm& arm);
  Workspace(const Workspace& other);
  Workspace& operator=(const Workspace& other);
  Workspace(Workspace&&) noexcept;
  Workspace& operator=(Workspace&&) noexcept;
  ~Workspace();

  int dof() const { return static_cast<int>(mass.rows()); }
  // Whether this workspace was made for an arm of the same shape (links and
  // the mode count of each): the buffers are sized by it.
  bool fits(const Arm& arm) const;

  std::vector<int> mode_counts;  // of the arm it was made for
  // Per link (0-based) and at the tip, filled by the last evaluation: frames
  // (position kinematics, the mass matrix), and with the recursive pass also
  // velocities, accelerations (minus g in a pass with gravity) and the
  // resultant forces beyond every joint (docs/theory.md §3, §4, §8). Opaque
  // here: the library's own form of the pass, read through kinematics.hpp,
  // dynamics.hpp and the trajectories.
  struct Frames;
  Frames& pass() { return *pass_; }
  const Frames& pass() const { return *pass_; }

  Eigen::MatrixXd mass;
  Eigen::VectorXd bias, rhs, tmp, pass_out;
  // The exact-curvature force (docs/theory.md §19), N entries.
  Eigen::VectorXd curvature_force;

 private:
  std::unique_ptr<Frames> pass_;
};

}  // namespace flexarm
