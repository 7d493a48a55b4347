// URDF reader through urdfdom: a serial chain of revolute/continuous joints; fixed joints are
// merged into their parent link. Gravity is not part of URDF; an optional extension element
// <rcgain gravity="gx gy gz"/> under <robot> sets it (default 0 0 -9.81), read with tinyxml2.
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <optional>
#include <map>
#include <sstream>
#include <mutex>
#include <string>
#include <vector>

#include <algorithm>

#include <tinyxml2.h>
#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include "rcgain/error.hpp"
#include "rcgain/robot.hpp"

namespace rcgain {

namespace {

struct Pose {
  Mat3<double> R = Mat3<double>::identity();
  Vec3<double> p;
  Pose operator*(const Pose& o) const { return {R * o.R, R * o.p + p}; }
};

Pose to_pose(const urdf::Pose& u) {
  // Rotation matrix of the unit quaternion (x, y, z, w) urdfdom computed from rpy.
  double x = u.rotation.x, y = u.rotation.y, z = u.rotation.z, w = u.rotation.w;
  Pose P;
  P.R.m = {{{1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)},
            {2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)},
            {2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)}}};
  P.p = {u.position.x, u.position.y, u.position.z};
  return P;
}

/// Inertia of a point mass m at offset d about the origin: m(|d|²·1 − d dᵀ).
Mat3<double> steiner(double m, const Vec3<double>& d) {
  Mat3<double> S;
  double dd = dot(d, d);
  double v[3] = {d.x, d.y, d.z};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) S.m[i][j] = m * ((i == j ? dd : 0.0) - v[i] * v[j]);
  return S;
}

Inertia from_matrix(const Mat3<double>& I) {
  return {I.m[0][0], I.m[1][1], I.m[2][2], 0.5 * (I.m[0][1] + I.m[1][0]), 0.5 * (I.m[1][2] + I.m[2][1]),
          0.5 * (I.m[0][2] + I.m[2][0])};
}

/// Adds `in` (its com and inertia expressed in frame T of the body) to the body inertial `acc`.
void merge_inertial(LinkInertial& acc, double m2, const Vec3<double>& c2, const Mat3<double>& I2) {
  double m1 = acc.mass;
  Vec3<double> c1 = acc.com;
  Mat3<double> I1 = acc.inertia.matrix();
  double m = m1 + m2;
  Vec3<double> c = m > 0 ? (1.0 / m) * (m1 * c1 + m2 * c2) : Vec3<double>{};
  Mat3<double> I = I1 + steiner(m1, c1 - c) + I2 + steiner(m2, c2 - c);
  acc.mass = m;
  acc.com = c;
  acc.inertia = from_matrix(I);
}

std::string link_ptr(const std::string& name) { return "/robot/link[@name='" + name + "']"; }
std::string joint_ptr(const std::string& name) { return "/robot/joint[@name='" + name + "']"; }

struct Walker {
  const std::string& file;
  std::vector<InputWarning>& warnings;
  std::string joint;  ///< the joint whose body is being assembled
  /// Links whose XML has an <inertial> element (urdfdom may have dropped it).
  std::vector<std::string> with_inertial;
  bool has_inertial(const std::string& link) const {
    return std::find(with_inertial.begin(), with_inertial.end(), link) != with_inertial.end();
  }
  /// Movable joints found below the body being assembled, with their frames in the body frame.
  std::vector<std::pair<urdf::JointConstSharedPtr, Pose>> movable;

  /// Folds `link` (at pose T in the body frame) and its fixed descendants into `body`.
  void fold(const urdf::LinkConstSharedPtr& link, const Pose& T, LinkInertial* body) {
    if (body && !link->inertial && has_inertial(link->name))
      throw InputError(file, link_ptr(link->name) + "/inertial", "urdfdom discarded this <inertial>; it cannot be read");
    if (body && link->inertial) {
      const auto& in = *link->inertial;
      LinkInertial own;
      own.mass = in.mass;
      own.inertia = {in.ixx, in.iyy, in.izz, in.ixy, in.iyz, in.ixz};
      validate_inertial(own, joint, file, link_ptr(link->name) + "/inertial", warnings);
      Pose Ti = T * to_pose(in.origin);
      merge_inertial(*body, in.mass, Ti.p, Ti.R * own.inertia.matrix() * transpose(Ti.R));
    }
    for (const auto& j : link->child_joints) {
      Pose Tj = T * to_pose(j->parent_to_joint_origin_transform);
      switch (j->type) {
        case urdf::Joint::FIXED: {
          for (const auto& c : link->child_links)
            if (c->name == j->child_link_name) fold(c, Tj, body);
          break;
        }
        case urdf::Joint::REVOLUTE:
        case urdf::Joint::CONTINUOUS: movable.emplace_back(j, Tj); break;
        case urdf::Joint::PRISMATIC:
          throw InputError(file, joint_ptr(j->name), "prismatic joints are not supported (revolute chains only)");
        case urdf::Joint::FLOATING:
          throw InputError(file, joint_ptr(j->name), "floating joints are not supported (fixed-base serial chains only)");
        case urdf::Joint::PLANAR:
          throw InputError(file, joint_ptr(j->name), "planar joints are not supported (revolute chains only)");
        default: throw InputError(file, joint_ptr(j->name), "joint of unknown type");
      }
    }
  }
};

/// The numbers of a whitespace-separated attribute, each parsed whole (strtod with nothing left
/// over) and finite; nullopt when the attribute is absent.
std::optional<std::vector<double>> attr_numbers(const tinyxml2::XMLElement* e, const char* name, std::size_t count,
                                                const std::string& file, const std::string& where) {
  const char* a = e->Attribute(name);
  if (!a) return std::nullopt;
  std::istringstream s(a);
  std::vector<double> v;
  for (std::string tok; s >> tok;) {
    char* end = nullptr;
    errno = 0;
    const double x = std::strtod(tok.c_str(), &end);
    if (end != tok.c_str() + tok.size() || errno == ERANGE || !std::isfinite(x))
      throw InputError(file, where + "/@" + name,
                       "'" + tok.substr(0, 40) + "' is not a finite number (" + std::to_string(count) + " expected)");
    v.push_back(x);
  }
  if (v.size() != count)
    throw InputError(file, where + "/@" + name, "needs " + std::to_string(count) + " number" + (count > 1 ? "s" : "") +
                                                    ", has " + std::to_string(v.size()));
  return v;
}

/// The offset of the first byte that breaks UTF-8 (overlong forms and surrogates included), or nullopt.
std::optional<std::size_t> invalid_utf8_offset(const std::string& s) {
  std::size_t i = 0;
  while (i < s.size()) {
    const auto c = static_cast<unsigned char>(s[i]);
    int len = c < 0x80 ? 1 : (c >> 5) == 6 ? 2 : (c >> 4) == 14 ? 3 : (c >> 3) == 30 ? 4 : 0;
    if (len == 0 || i + len > s.size()) return i;
    unsigned cp = len == 1 ? c : len == 2 ? (c & 0x1F) : len == 3 ? (c & 0x0F) : (c & 0x07);
    for (int k = 1; k < len; ++k) {
      const auto d = static_cast<unsigned char>(s[i + k]);
      if ((d & 0xC0) != 0x80) return i;
      cp = (cp << 6) | (d & 0x3F);
    }
    static const unsigned kMin[5] = {0, 0, 0x80, 0x800, 0x10000};
    if (cp < kMin[len] || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return i;
    i += len;
  }
  return std::nullopt;
}

/// The joints form a tree: each link the child of at most one joint, and no chain of parents
/// returns to where it began (a kinematic cycle made urdfdom's model, and the walk, loop until
/// memory ran out).
void check_tree(const tinyxml2::XMLElement* robot, const std::string& file) {
  std::map<std::string, std::string> parent_of, joint_of;
  for (const auto* j = robot->FirstChildElement("joint"); j; j = j->NextSiblingElement("joint")) {
    const auto* p = j->FirstChildElement("parent");
    const auto* c = j->FirstChildElement("child");
    const char* nm = j->Attribute("name");
    const char* pl = p ? p->Attribute("link") : nullptr;
    const char* cl = c ? c->Attribute("link") : nullptr;
    if (!pl || !cl) continue;  // urdfdom reports these
    if (!parent_of.emplace(cl, pl).second)
      throw InputError(file, joint_ptr(nm ? nm : ""), "link '" + std::string(cl) + "' is the child of two joints ('" +
                                                          joint_of[cl] + "' and '" + (nm ? nm : "") + "')");
    joint_of[cl] = nm ? nm : "";
  }
  for (const auto& [start, unused] : parent_of) {
    std::string at = start;
    for (std::size_t steps = 0; parent_of.count(at); ++steps) {
      at = parent_of[at];
      if (at == start || steps > parent_of.size())
        throw InputError(file, joint_ptr(joint_of[start]), "kinematic cycle through link '" + start + "'");
    }
  }
}

/// Checks every number urdfdom would read against the XML itself. urdfdom logs and drops what it
/// cannot parse (a whole <inertial> for a bad mass: the link would load massless) and takes any
/// sign; a certifying tool must refuse instead, naming the link or joint, the element and why.
void check_urdf_numbers(const tinyxml2::XMLElement* robot, const std::string& file) {
  auto origin = [&](const tinyxml2::XMLElement* parent, const std::string& where) {
    if (const auto* o = parent->FirstChildElement("origin")) {
      if (auto xyz = attr_numbers(o, "xyz", 3, file, where + "/origin"))
        for (double v : *xyz)
          if (std::fabs(v) > kMaxLength) throw InputError(file, where + "/origin/@xyz", "an offset beyond 1e3 m is not a robot link");
      attr_numbers(o, "rpy", 3, file, where + "/origin");
    }
  };
  for (const auto* l = robot->FirstChildElement("link"); l; l = l->NextSiblingElement("link")) {
    const char* nm = l->Attribute("name");
    const std::string where = link_ptr(nm ? nm : "");
    const auto* in = l->FirstChildElement("inertial");
    if (!in) continue;
    origin(in, where + "/inertial");
    const auto* m = in->FirstChildElement("mass");
    if (!m) throw InputError(file, where + "/inertial/mass", "an <inertial> needs a <mass value=...>");
    auto mv = attr_numbers(m, "value", 1, file, where + "/inertial/mass");
    if (!mv) throw InputError(file, where + "/inertial/mass/@value", "required attribute is missing");
    if ((*mv)[0] < 0) throw InputError(file, where + "/inertial/mass/@value", "mass must be >= 0");
    const auto* I = in->FirstChildElement("inertia");
    if (!I) throw InputError(file, where + "/inertial/inertia", "an <inertial> needs an <inertia ixx=... izz=...>");
    for (const char* k : {"ixx", "ixy", "ixz", "iyy", "iyz", "izz"})
      if (!attr_numbers(I, k, 1, file, where + "/inertial/inertia"))
        throw InputError(file, where + "/inertial/inertia/@" + k, "required attribute is missing");
  }
  for (const auto* j = robot->FirstChildElement("joint"); j; j = j->NextSiblingElement("joint")) {
    const char* nm = j->Attribute("name");
    const std::string where = joint_ptr(nm ? nm : "");
    origin(j, where);
    if (const auto* a = j->FirstChildElement("axis")) attr_numbers(a, "xyz", 3, file, where + "/axis");
    if (const auto* lim = j->FirstChildElement("limit")) {
      for (const char* k : {"lower", "upper", "velocity"}) attr_numbers(lim, k, 1, file, where + "/limit");
      auto eff = attr_numbers(lim, "effort", 1, file, where + "/limit");
      if (eff && (*eff)[0] < 0)
        throw InputError(file, where + "/limit/@effort", "the torque limit must be >= 0 (0: none stated)");
    }
    if (const auto* d = j->FirstChildElement("dynamics"))
      for (const char* k : {"damping", "friction"}) attr_numbers(d, k, 1, file, where + "/dynamics");
  }
  check_tree(robot, file);
}

Vec3<double> read_gravity(const std::string& text, const std::string& file) {
  tinyxml2::XMLDocument doc;
  if (doc.Parse(text.c_str(), text.size()) != tinyxml2::XML_SUCCESS)
    throw InputError(file, "", std::string("not valid XML: ") + doc.ErrorStr());
  const auto* robot = doc.FirstChildElement("robot");
  if (!robot) throw InputError(file, "/robot", "a URDF needs a <robot> root element");
  check_urdf_numbers(robot, file);
  const auto* ext = robot->FirstChildElement("rcgain");
  if (!ext) return {0, 0, -9.81};
  const char* g = ext->Attribute("gravity");
  if (!g) throw InputError(file, "/robot/rcgain/@gravity", "required attribute is missing");
  std::istringstream s(g);
  double v[3];
  for (double& x : v)
    if (!(s >> x) || !std::isfinite(x) || std::fabs(x) > kMaxGravity)
      throw InputError(file, "/robot/rcgain/@gravity", "must be three finite numbers of at most 1e3 m/s^2");
  std::string rest;
  if (s >> rest) throw InputError(file, "/robot/rcgain/@gravity", "must be three finite numbers");
  return {v[0], v[1], v[2]};
}

std::vector<std::string> links_with_inertial(const std::string& text) {
  tinyxml2::XMLDocument doc;
  std::vector<std::string> out;
  if (doc.Parse(text.c_str(), text.size()) != tinyxml2::XML_SUCCESS) return out;
  if (const auto* robot = doc.FirstChildElement("robot"))
    for (const auto* l = robot->FirstChildElement("link"); l; l = l->NextSiblingElement("link"))
      if (l->FirstChildElement("inertial") && l->Attribute("name")) out.push_back(l->Attribute("name"));
  return out;
}

}  // namespace

/// urdfdom reports why it refused a file through console_bridge, as multi-line console output
/// with its own source locations ("Error: ... at line 461 in ./urdf_parser/src/joint.cpp"). While
/// one of these is alive, those messages are kept here instead (console_bridge's handler is
/// process-wide, hence the lock), so that the refusal is one InputError line that quotes them.
class UrdfdomMessages : public console_bridge::OutputHandler {
 public:
  UrdfdomMessages() : lock_(mutex()) { console_bridge::useOutputHandler(this); }
  ~UrdfdomMessages() override { console_bridge::restorePreviousOutputHandler(); }
  UrdfdomMessages(const UrdfdomMessages&) = delete;
  UrdfdomMessages& operator=(const UrdfdomMessages&) = delete;
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR) errors_.push_back(text);
  }
  /// The first two errors, "; "-joined, at most 300 characters.
  std::string summary() const {
    std::string s;
    for (std::size_t k = 0; k < errors_.size() && k < 2; ++k) s += (k ? "; " : "") + errors_[k];
    for (char& c : s)
      if (c == '\n' || c == '\r' || c == '\t') c = ' ';
    return s.size() > 300 ? s.substr(0, 297) + "..." : s;
  }

 private:
  static std::mutex& mutex() {
    static std::mutex m;
    return m;
  }
  std::lock_guard<std::mutex> lock_;
  std::vector<std::string> errors_;
};

Robot parse_robot_urdf(const std::string& text, const std::string& file) {
  // names end up in JSON output, which must be UTF-8
  if (const auto bad = invalid_utf8_offset(text))
    throw InputError(file, "", "not valid UTF-8 at byte " + std::to_string(*bad));
  Robot r;
  r.source = file;
  r.convention = Convention::Frames;
  r.gravity = read_gravity(text, file);
  urdf::ModelInterfaceSharedPtr model;
  std::string why;
  {
    UrdfdomMessages messages;
    model = urdf::parseURDF(text);
    why = messages.summary();
  }
  if (!model) throw InputError(file, "/robot", "urdfdom could not parse this URDF" + (why.empty() ? std::string() : ": " + why));
  r.name = model->getName();
  urdf::LinkConstSharedPtr root = model->getRoot();
  if (!root) throw InputError(file, "/robot", "the URDF has no root link");

  Walker w{file, r.warnings, "(base)", links_with_inertial(text), {}};
  w.fold(root, Pose{}, nullptr);  // everything fixed to the root is the base: it never moves
  while (!w.movable.empty()) {
    if (w.movable.size() > 1)
      throw InputError(file, joint_ptr(w.movable[1].first->name),
                       "branching tree: joints '" + w.movable[0].first->name + "' and '" + w.movable[1].first->name +
                           "' move the same link; rcgain handles serial chains only");
    auto [j, T] = w.movable.front();
    w.movable.clear();
    JointDesc jd;
    jd.name = j->name;
    jd.frame.R = T.R;
    jd.frame.p = T.p;
    double ax = j->axis.x, ay = j->axis.y, az = j->axis.z;
    double norm = std::sqrt(ax * ax + ay * ay + az * az);
    if (!(norm > 0) || !std::isfinite(norm)) throw InputError(file, joint_ptr(j->name) + "/axis", "axis must be a non-zero vector");
    jd.frame.axis = {ax / norm, ay / norm, az / norm};
    if (j->limits) {
      if (j->limits->effort > 0) jd.torque_limit = j->limits->effort;
      if (j->type == urdf::Joint::REVOLUTE) {
        if (!(j->limits->lower < j->limits->upper))
          throw InputError(file, joint_ptr(j->name) + "/limit", "lower must be below upper");
        jd.position_limits = std::array<double, 2>{j->limits->lower, j->limits->upper};
      }
    }
    if (j->dynamics) {
      if (j->dynamics->damping < 0) throw InputError(file, joint_ptr(j->name) + "/dynamics/@damping", "must be >= 0");
      if (j->dynamics->friction < 0) throw InputError(file, joint_ptr(j->name) + "/dynamics/@friction", "must be >= 0");
      jd.viscous = j->dynamics->damping;
      jd.coulomb = j->dynamics->friction;
    }
    urdf::LinkConstSharedPtr child = model->getLink(j->child_link_name);
    w.joint = j->name;
    const std::size_t warned = r.warnings.size();
    w.fold(child, Pose{}, &jd.link);
    // The merged body of valid parts obeys the triangle inequality; warn about it only when no
    // part was warned about already.
    std::vector<InputWarning> merged;
    validate_inertial(jd.link, j->name, file, link_ptr(child->name), merged);
    if (r.warnings.size() == warned) r.warnings.insert(r.warnings.end(), merged.begin(), merged.end());
    r.joints.push_back(jd);
  }
  if (r.joints.empty()) throw InputError(file, "/robot", "no revolute or continuous joint: a robot needs at least one joint");
  return r;
}

}  // namespace rcgain
