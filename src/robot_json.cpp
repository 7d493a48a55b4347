// Robot JSON reader (schema: data/schema/robot.schema.json).
#include <cmath>

#include "rcgain/error.hpp"
#include "rcgain/json_field.hpp"
#include "rcgain/robot.hpp"

namespace rcgain {

namespace {

Vec3<double> vec3(const Field& f) {
  auto a = f.numbers<3>();
  return {a[0], a[1], a[2]};
}

LinkInertial read_link(const Field& f, const std::string& joint, std::vector<InputWarning>& warnings) {
  f.allow_only({"mass", "com", "inertia"});
  LinkInertial l;
  l.mass = f.at("mass").nonnegative();
  l.com = vec3(f.at("com"));
  Field in = f.at("inertia");
  in.allow_only({"xx", "yy", "zz", "xy", "yz", "xz"});
  l.inertia.xx = in.at("xx").number();
  l.inertia.yy = in.at("yy").number();
  l.inertia.zz = in.at("zz").number();
  // Products of inertia default to 0 (principal axes along the link frame).
  l.inertia.xy = in.find("xy") ? in.at("xy").number() : 0.0;
  l.inertia.yz = in.find("yz") ? in.at("yz").number() : 0.0;
  l.inertia.xz = in.find("xz") ? in.at("xz").number() : 0.0;
  validate_inertial(l, joint, f.file(), f.pointer(), warnings);
  return l;
}

JointDesc read_joint(const Field& f, std::vector<InputWarning>& warnings) {
  f.allow_only({"name", "type", "dh", "link", "motor", "friction", "torque_limit", "position_limits", "description"});
  JointDesc j;
  j.name = f.at("name").string();
  if (j.name.empty()) f.at("name").fail("must not be empty");
  Field type = f.at("type");
  std::string t = type.string();
  if (t != "revolute") type.fail("unsupported joint type \"" + t + "\" (only \"revolute\" is supported)");

  Field dh = f.at("dh");
  dh.allow_only({"d", "a", "alpha", "offset"});
  j.dh.d = dh.at("d").number();
  j.dh.a = dh.at("a").number();
  for (const char* k : {"d", "a"})
    if (std::fabs(k[0] == 'd' ? j.dh.d : j.dh.a) > kMaxLength) dh.at(k).fail("a length beyond 1e3 m is not a robot link");
  j.dh.alpha = dh.at("alpha").number();
  j.dh.offset = dh.find("offset") ? dh.at("offset").number() : 0.0;

  j.link = read_link(f.at("link"), j.name, warnings);

  if (auto m = f.find("motor")) {
    m->allow_only({"inertia", "gear_ratio"});
    j.motor_inertia = m->at("inertia").nonnegative();
    j.gear_ratio = m->at("gear_ratio").number();
    if (j.gear_ratio == 0) m->at("gear_ratio").fail("must not be 0");
    if (j.armature() > kMaxInertia) m->fail("reflected inertia Jm G^2 above 1e6 kg m^2 is not a robot joint");
  }
  if (auto fr = f.find("friction")) {
    fr->allow_only({"viscous", "coulomb"});
    j.viscous = fr->find("viscous") ? fr->at("viscous").nonnegative() : 0.0;
    j.coulomb = fr->find("coulomb") ? fr->at("coulomb").nonnegative() : 0.0;
  }
  if (auto tl = f.find("torque_limit")) j.torque_limit = tl->positive();
  if (auto pl = f.find("position_limits")) {
    auto v = pl->numbers<2>();
    if (!(v[0] < v[1])) pl->fail("must be [lo, hi] with lo < hi");
    j.position_limits = v;
  }
  return j;
}

}  // namespace

Robot parse_robot_json(const std::string& text, const std::string& file) {
  nlohmann::json doc = parse_json(text, file);
  Field root(doc, file);
  root.allow_only({"schema_version", "name", "convention", "gravity", "joints", "payload", "description", "source"});
  Field sv = root.at("schema_version");
  if (sv.integer() != 1) sv.fail("unsupported schema_version " + std::to_string(sv.integer()) + " (this rcgain reads 1)");

  Robot r;
  r.source = file;
  r.name = root.at("name").string();
  Field conv = root.at("convention");
  std::string c = conv.string();
  if (c == "standard-dh") r.convention = Convention::StandardDH;
  else if (c == "modified-dh") r.convention = Convention::ModifiedDH;
  else conv.fail("must be \"standard-dh\" or \"modified-dh\", got \"" + c + "\"");
  r.gravity = vec3(root.at("gravity"));
  if (std::fabs(r.gravity.x) > kMaxGravity || std::fabs(r.gravity.y) > kMaxGravity || std::fabs(r.gravity.z) > kMaxGravity)
    root.at("gravity").fail("beyond 1e3 m/s^2");

  Field joints = root.at("joints");
  std::size_t n = joints.size();
  if (n == 0) joints.fail("a robot needs at least one joint");
  for (std::size_t i = 0; i < n; ++i) r.joints.push_back(read_joint(joints.at(i), r.warnings));
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t k = 0; k < i; ++k)
      if (r.joints[i].name == r.joints[k].name)
        joints.at(i).at("name").fail("duplicate joint name \"" + r.joints[i].name + "\"");

  if (auto p = root.find("payload")) {
    p->allow_only({"mass", "com"});
    r.payload.present = true;
    Field m = p->at("mass");
    if (m.is_object()) {
      m.allow_only({"min", "max"});
      r.payload.mass_min = m.at("min").nonnegative();
      r.payload.mass_max = m.at("max").nonnegative();
      if (r.payload.mass_min > r.payload.mass_max) m.fail("min must not exceed max");
    } else {
      r.payload.mass_min = r.payload.mass_max = m.nonnegative();
    }
    r.payload.com = vec3(p->at("com"));
  }
  return r;
}

}  // namespace rcgain
