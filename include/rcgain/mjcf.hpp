// MJCF, MuJoCo's model format, written from rcgain's own model of a robot: the plant rcgain
// simulates, as MuJoCo reads it (docs/mujoco.md).
//
// Body i is B_i of model.hpp: placed in its parent by (R_i, p_i) (pos, and xyaxes: the first two
// columns of R_i, so no rotation is converted), turned by a hinge about its z axis, with the link's
// inertial (and, on the last body, the payload at its nominal mass) about its centre of mass in
// B_i's axes. The motor's reflected inertia Jm·G² is the joint's armature, viscous friction its
// damping and Coulomb friction its frictionloss. No geometry is written: rcgain's model has no
// contacts, and the simulation disables them and the joint limits.
#pragma once

#include <string>
#include <vector>

#include "rcgain/model.hpp"
#include "rcgain/robot.hpp"

namespace rcgain {

struct MjcfOptions {
  /// Per joint; empty: the robot file's.
  std::vector<double> viscous, coulomb;
};

struct MjcfExport {
  std::string xml;
  /// What was changed to suit MuJoCo's compiler, one line per body (also comments in the file): a
  /// zero mass or moment raised to 1e-12, the first body's off-axis moments (no effect on the
  /// dynamics), principal moments that break A + B >= C set to their mean (MuJoCo's balanceinertia).
  std::vector<std::string> notes;
  /// rcgain's model of what the file holds (build_model's, with the changes above): M(q) and
  /// C q̇ + g of the MuJoCo model agree with it to rounding.
  Model model;
};

/// The robot as an MJCF document. Bodies are "link1".."linkn", joints named as in the robot file
/// (mjcf_joint_names).
MjcfExport export_mjcf(const Robot& robot, const MjcfOptions& options = {});

/// The robot's joint names as MuJoCo sees them in an exported model: the file's, or "joint1"...
std::vector<std::string> mjcf_joint_names(const Robot& robot);

}  // namespace rcgain
