// The constant description of a serial robot, as read from a file, and its loaders.
//
// A Robot is what the user wrote, validated: DH parameters (standard or modified) or URDF joint
// frames, link inertials, motors, friction, limits, payload. model.hpp turns it into the
// kinematic-tree Model the dynamics run on.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "rcgain/error.hpp"
#include "rcgain/vec3.hpp"

namespace rcgain {

enum class Convention {
  StandardDH,  ///< T_{i-1,i} = Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i); link i's frame is at its distal end
  ModifiedDH,  ///< Craig: T_{i-1,i} = Rx(α_{i-1}) Tx(a_{i-1}) Rz(θ_i) Tz(d_i); the row of joint i holds α_{i-1}, a_{i-1}
  Frames       ///< explicit joint frames (URDF): placement in the previous link frame and a rotation axis
};

/// Symmetric inertia tensor entries, kg·m².
struct Inertia {
  double xx = 0, yy = 0, zz = 0, xy = 0, yz = 0, xz = 0;
  Mat3<double> matrix() const {
    Mat3<double> m;
    m.m = {{{xx, xy, xz}, {xy, yy, yz}, {xz, yz, zz}}};
    return m;
  }
};

/// Mass, centre of mass (link frame) and inertia about the centre of mass (link-frame axes).
struct LinkInertial {
  double mass = 0;
  Vec3<double> com;
  Inertia inertia;
};

struct DHParams {
  double d = 0, a = 0, alpha = 0, offset = 0;
};

/// For Convention::Frames: the joint frame in the previous link's frame (rotation R, origin p),
/// and the unit rotation axis in the joint frame. The link frame is the joint frame turned by q
/// about `axis`.
struct JointFrame {
  Mat3<double> R = Mat3<double>::identity();
  Vec3<double> p;
  Vec3<double> axis{0, 0, 1};
};

struct JointDesc {
  std::string name;
  DHParams dh;        ///< DH conventions
  JointFrame frame;   ///< Convention::Frames
  LinkInertial link;  ///< the link this joint moves
  double motor_inertia = 0;  ///< Jm, kg·m² (motor side)
  double gear_ratio = 1;     ///< G; the reflected inertia Jm·G² adds to M_ii
  double viscous = 0;        ///< Fv, N·m·s/rad, joint side
  double coulomb = 0;        ///< Fc, N·m, joint side
  std::optional<double> torque_limit;                  ///< τmax, N·m
  std::optional<std::array<double, 2>> position_limits;  ///< rad

  double armature() const { return motor_inertia * gear_ratio * gear_ratio; }
};

/// A point mass on the last link; the mass may be a range [min, max].
struct Payload {
  bool present = false;
  double mass_min = 0, mass_max = 0;
  Vec3<double> com;  ///< in the last link frame
  bool is_range() const { return present && mass_min != mass_max; }
  /// The mass the double-precision model uses: the heaviest (conservative for torques).
  double nominal() const { return present ? mass_max : 0.0; }
};

struct Robot {
  std::string name;
  std::string source;  ///< file it was read from
  Convention convention = Convention::StandardDH;
  Vec3<double> gravity{0, 0, -9.81};  ///< m/s², base frame
  std::vector<JointDesc> joints;
  Payload payload;
  /// Caveats the reader accepted (an inertia that violates the triangle inequality, for one);
  /// load_robot(path, RobotReadOptions{true}) refuses them instead.
  std::vector<InputWarning> warnings;

  int dof() const { return static_cast<int>(joints.size()); }
};

/// How strictly a robot is read.
struct RobotReadOptions {
  /// Refuse (InputError) what is otherwise accepted with a warning in Robot::warnings.
  bool strict = false;
};

/// Reads a robot from a file, JSON or URDF, told apart by content (a leading '{' or '<').
/// Throws InputError (file, pointer, reason) on any invalid field, and on the first warning
/// when `options.strict`.
Robot load_robot(const std::string& path, const RobotReadOptions& options = {});
/// Throws the first of `robot.warnings` as an InputError when `options.strict`.
void apply_strictness(const Robot& robot, const RobotReadOptions& options);
/// Parses robot text, JSON or URDF told apart by content; `file` names it in errors.
Robot parse_robot(const std::string& text, const std::string& file);
/// Parses robot JSON text (schema data/schema/robot.schema.json); `file` names it in errors.
Robot parse_robot_json(const std::string& text, const std::string& file);
/// Parses URDF text: a serial chain of revolute/continuous joints, fixed joints merged.
Robot parse_robot_urdf(const std::string& text, const std::string& file);

/// The largest values a robot file may hold: no arm has more, and beyond them the dynamics of
/// finite inputs overflow. Lengths (DH d and a, URDF origins, centres of mass) in m, masses in kg,
/// inertias in kg m², gravity in m/s².
constexpr double kMaxLength = 1e3, kMaxMass = 1e6, kMaxInertia = 1e6, kMaxGravity = 1e3;

/// Physical checks of one link inertial of joint `joint`: finite, mass ≥ 0, inertia positive
/// semidefinite (else InputError at `pointer`). Principal moments that violate the triangle
/// inequality I1 + I2 ≥ I3 (no rigid mass distribution has them, yet the kinetic energy stays
/// ≥ 0 and published models such as Corke's Puma560 carry them) are appended to `warnings` with
/// the moments and the shortfall.
void validate_inertial(const LinkInertial& link, const std::string& joint, const std::string& file,
                       const std::string& pointer, std::vector<InputWarning>& warnings);

}  // namespace rcgain
