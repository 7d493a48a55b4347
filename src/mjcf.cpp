#include "rcgain/mjcf.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "rcgain/model.hpp"

namespace rcgain {

namespace {

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.17g", v == 0 ? 0.0 : v);  // no "-0"
  return b;
}

/// A number for a person: 6 significant digits.
std::string short_num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

/// Text for an XML attribute value: &, <, >, " escaped; control characters refused by the readers
/// are replaced (a name is only a label here).
std::string attr(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      default: o += static_cast<unsigned char>(c) < 0x20 ? '_' : c;
    }
  }
  return o;
}

/// Text for an XML comment: attr's escapes and no "--", which XML forbids inside a comment (a
/// robot's name or file may hold one).
std::string comment(const std::string& s) {
  std::string o = attr(s);
  for (std::size_t k = o.find("--"); k != std::string::npos; k = o.find("--", k)) o.replace(k, 2, "- -");
  return o;
}

double per_joint(const std::vector<double>& v, int i, double otherwise) {
  return i < static_cast<int>(v.size()) ? v[i] : otherwise;
}


/// MuJoCo's compiler refuses a moving body of zero mass or a non-positive principal moment
/// (mjMINVAL), and principal moments that break A + B >= C. Such bodies are raised to this
/// floor, kg and kg m², which moves M(q) by at most this much (the model check measures it).
constexpr double kMinInertial = 1e-12;

/// pos, quat, mass and diaginertia of body i's inertial about its centre of mass c = h/m:
/// I_c = I_O − m(|c|²·1 − c cᵀ) (model.hpp holds it about B_i's origin), decomposed here (Eigen,
/// exact to rounding) rather than by MuJoCo's iterative fullinertia, whose principal axes carried
/// errors of 3e-8 in M on the Panda. What is changed to suit MuJoCo is appended to `notes`.
std::string inertial_attributes(Model& m, int i, std::vector<std::string>& notes) {
  double mass = m.mass[i];
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  if (mass > 0) c = Eigen::Vector3d(m.h[i].x, m.h[i].y, m.h[i].z) / mass;
  Eigen::Matrix3d Ic;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) Ic(a, b) = m.I[i].m[a][b] - mass * ((a == b ? c.squaredNorm() : 0.0) - c[a] * c[b]);
  Ic = 0.5 * (Ic + Ic.transpose()).eval();
  auto principal = [](const Eigen::Matrix3d& A) { return Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(A); };
  auto balanced = [](const Eigen::Vector3d& l) { return l[0] + l[1] >= l[2]; };  // ascending
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es = principal(Ic);
  const std::string body = "link" + std::to_string(i + 1);
  if (i == 0 && (!balanced(es.eigenvalues()) || es.eigenvalues()[0] < kMinInertial)) {
    // The first body turns about its own z axis alone (its parent is the fixed base): its angular
    // velocity is q̇₁e_z, so only e_zᵀ I e_z enters M and C q̇ + g. Adding a(e_x e_xᵀ + e_y e_yᵀ)
    // with a = tr I_c leaves the dynamics exactly as they were and makes the tensor one MuJoCo
    // accepts (an axial-only inertia such as the Puma's link 1 has moments (0, 0, Izz)).
    const double a = Ic.trace();
    Ic(0, 0) += a;
    Ic(1, 1) += a;
    es = principal(Ic);
    notes.push_back(body + ": " + short_num(a) + " kg m^2 added about the x and y axes (no effect on the dynamics: it turns about z alone)");
  }
  Eigen::Vector3d l = es.eigenvalues();
  Eigen::Matrix3d V = es.eigenvectors();
  if (!balanced(l)) {
    // MuJoCo's own remedy (its compiler's balanceinertia): the three moments set to their mean.
    // This body's dynamics change; MjcfExport::model holds them as written.
    const double mean = l.sum() / 3;
    notes.push_back(body + ": principal moments " + short_num(l[0]) + ", " + short_num(l[1]) + ", " + short_num(l[2]) +
                    " kg m^2 break A + B >= C (MuJoCo refuses them): set to their mean " + short_num(mean) +
                    " (changes the dynamics)");
    l.setConstant(mean);
  }
  if (V.determinant() < 0) V.col(2) = -V.col(2);
  bool raised = false;
  for (int k = 0; k < 3; ++k)
    if (l[k] < kMinInertial) {
      l[k] = kMinInertial;
      raised = true;
    }
  if (mass < kMinInertial) {
    mass = kMinInertial;
    raised = true;
  }
  if (raised) notes.push_back(body + ": a zero mass or principal moment raised to 1e-12 (MuJoCo refuses 0)");
  // the model as written: I_O = V diag(l) Vᵀ + m(|c|²·1 − c cᵀ)
  const Eigen::Matrix3d Iw = V * l.asDiagonal() * V.transpose();
  m.mass[i] = mass;
  m.h[i] = {mass * c[0], mass * c[1], mass * c[2]};
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) m.I[i].m[a][b] = Iw(a, b) + mass * ((a == b ? c.squaredNorm() : 0.0) - c[a] * c[b]);
  const Eigen::Quaterniond qt(V);
  std::ostringstream a;
  a << "pos=\"" << num(c[0]) << " " << num(c[1]) << " " << num(c[2]) << "\" quat=\"" << num(qt.w()) << " " << num(qt.x())
    << " " << num(qt.y()) << " " << num(qt.z()) << "\" mass=\"" << num(mass) << "\" diaginertia=\"" << num(l[0]) << " "
    << num(l[1]) << " " << num(l[2]) << "\"";
  return a.str();
}

}  // namespace

std::vector<std::string> mjcf_joint_names(const Robot& robot) {
  std::vector<std::string> names;
  for (int i = 0; i < robot.dof(); ++i) {
    const std::string& n = robot.joints[i].name;
    bool unique = !n.empty();
    for (int k = 0; unique && k < i; ++k) unique = robot.joints[k].name != n;
    names.push_back(unique ? n : "joint" + std::to_string(i + 1));
  }
  return names;
}

MjcfExport export_mjcf(const Robot& robot, const MjcfOptions& o) {
  // rcgain's own model at the payload's nominal mass: the plant its simulation integrates
  MjcfExport out;
  out.model = build_model(robot);
  Model& m = out.model;
  const std::vector<std::string> names = mjcf_joint_names(robot);
  std::vector<std::string>& notes = out.notes;
  std::ostringstream x, bodies;
  x << "<!-- " << comment(robot.name.empty() ? std::string("robot") : robot.name)
    << " written by rcgain export-mjcf from " << comment(robot.source)
    << ": rcgain's model (body i = B_i, a hinge about its z axis), no geometry -->\n";
  x << "<mujoco model=\"" << attr(robot.name.empty() ? std::string("robot") : robot.name) << "\">\n";
  x << "  <compiler angle=\"radian\" autolimits=\"true\"/>\n";
  x << "  <option gravity=\"" << num(m.gravity.x) << " " << num(m.gravity.y) << " " << num(m.gravity.z)
    << "\">\n    <flag contact=\"disable\"/>\n  </option>\n";
  std::string indent = "    ";
  for (int i = 0; i < m.n; ++i) {
    const Mat3<double>& R = m.R[i];
    bodies << indent << "<body name=\"link" << i + 1 << "\" pos=\"" << num(m.p[i].x) << " " << num(m.p[i].y) << " "
      << num(m.p[i].z) << "\" xyaxes=\"" << num(R.m[0][0]) << " " << num(R.m[1][0]) << " " << num(R.m[2][0]) << " "
      << num(R.m[0][1]) << " " << num(R.m[1][1]) << " " << num(R.m[2][1]) << "\">\n";
    const JointDesc& j = robot.joints[i];
    bodies << indent << "  <joint name=\"" << attr(names[i]) << "\" type=\"hinge\" axis=\"0 0 1\" armature=\""
      << num(m.armature[i]) << "\" damping=\"" << num(per_joint(o.viscous, i, j.viscous)) << "\" frictionloss=\""
      << num(per_joint(o.coulomb, i, j.coulomb)) << "\"/>\n";
    bodies << indent << "  <inertial " << inertial_attributes(m, i, notes) << "/>\n";
    indent += "  ";
  }
  for (int i = m.n; i > 0; --i) {
    indent.resize(indent.size() - 2);
    bodies << indent << "</body>\n";
  }
  for (const std::string& note : notes) x << "  <!-- " << comment(note) << " -->\n";
  x << "  <worldbody>\n" << bodies.str();
  x << "  </worldbody>\n</mujoco>\n";
  out.xml = x.str();
  return out;
}

}  // namespace rcgain
