// The property-based soundness campaign: random DH robots (standard and modified DH,
// motors, payload ranges) and random URDF robots (axes and frames drawn near ±x, ±y, ±z on
// purpose, fixed links merged), n = 2..7. For each robot:
//   1. the double-precision model against KDL's, built independently (KDL::Frame::DH /
//      DH_Craig1989 from the DH table; kdl_parser from the URDF text): M(q) and g(q) at random q;
//   2. the six certified constants (compute_bound, each with its own time limit);
//   3. each against an independent lower bound (dense sampling refined by compass search): every
//      upper bound must be ≥ the sampled maximum, the λm lower bound ≤ the sampled minimum.
// Any violation, any model disagreement and any error makes the exit code 1. Writes a markdown
// report with the counts (tools/soundness-campaign.sh puts it in reports/soundness.md).
//
// usage: rcgain_soundness --small N --large N [--seed S] [--tol T] [--max-seconds S]
//                         [--samples K] [--threads K] [--report FILE] [--quiet] [--only INDEX]
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include <kdl/chaindynparam.hpp>
#include <kdl/frames.hpp>
#include <kdl_parser/kdl_parser.hpp>

#include "random_robots.hpp"
#include "rcgain/bounds.hpp"
#include "rcgain/error.hpp"

namespace rcgain {
namespace {

struct Options {
  int small = 20, large = 2;
  unsigned seed = 1;
  double tol = 1e-3, max_seconds = 1.0;
  int samples = 2000, threads = 2;
  std::string report;
  bool quiet = false;
  int only = -1;  ///< run just the robot with this index (to look at a failure)
};

/// One robot's outcome.
struct Outcome {
  int n = 0;
  std::string kind;  ///< "standard-dh", "modified-dh", "urdf"
  double kdl_rel = 0;  ///< max relative difference of M and g against KDL
  bool kdl_ok = true;
  int violations = 0, incomplete = 0, checked = 0;
  int scaled = 0;  ///< of `checked`: constants of the model in random coordinates x = S⁻¹q
  int above_paper = 0;  ///< complete norm-form constants above the paper form's (counted in violations too)
  int above_paper_stopped = 0;  ///< the same where a time limit stopped either search (sound: not a violation)
  std::string detail;  ///< the first violation or error, in words
  bool error = false;
  double seconds = 0;
  double worst_margin = 1e300;  ///< min over constants of (bound − sampled)/|sampled| (≥ 0: sound)
};

KDL::Chain chain_from_dh(const Robot& r) {
  KDL::Chain chain;
  for (std::size_t i = 0; i < r.joints.size(); ++i) {
    const auto& j = r.joints[i];
    const auto& I = j.link.inertia;
    KDL::RigidBodyInertia rbi(j.link.mass, KDL::Vector(j.link.com.x, j.link.com.y, j.link.com.z),
                              KDL::RotationalInertia(I.xx, I.yy, I.zz, I.xy, I.xz, I.yz));
    if (r.convention == Convention::StandardDH) {
      chain.addSegment(KDL::Segment(j.name, KDL::Joint(KDL::Joint::RotZ), KDL::Frame::DH(j.dh.a, j.dh.alpha, j.dh.d, j.dh.offset), rbi));
    } else {
      // Craig: T = Rx(α_{i−1}) Tx(a_{i−1}) Rz(θ_i + q_i) Tz(d_i), the row of joint i holding α_{i−1},
      // a_{i−1}. A KDL segment turns its joint first, so the part before the joint is a fixed,
      // massless segment, and the link's inertia sits in the frame after Rz(θ) Tz(d).
      chain.addSegment(KDL::Segment("pre" + j.name, KDL::Joint(KDL::Joint::None),
                                    KDL::Frame(KDL::Rotation::RotX(j.dh.alpha), KDL::Vector(j.dh.a, 0, 0))));
      chain.addSegment(KDL::Segment(j.name, KDL::Joint(KDL::Joint::RotZ),
                                    KDL::Frame(KDL::Rotation::RotZ(j.dh.offset), KDL::Vector(0, 0, j.dh.d)), rbi));
    }
  }
  if (r.payload.present)
    chain.addSegment(KDL::Segment("payload", KDL::Joint(KDL::Joint::None), KDL::Frame::Identity(),
                                  KDL::RigidBodyInertia(r.payload.nominal(), KDL::Vector(r.payload.com.x, r.payload.com.y,
                                                                                         r.payload.com.z))));
  return chain;
}

/// Largest differences of M(q) (less the motors' reflected inertia, which KDL does not model) and
/// g(q) against KDL over random q, each relative to its own scale: max |M_ij| for M; for g the
/// larger of max |g_i| and |gravity|·Σ m·0.1 m (g itself vanishes where gravity is near parallel
/// to the joint axes, and a relative error against ~0 would measure nothing).
struct KdlDiff {
  double M = 0, g = 0;
  double worst() const { return std::max(M, g); }
};

KdlDiff compare_with_kdl(const Robot& robot, const KDL::Chain& chain, std::mt19937& rng) {
  const int n = robot.dof();
  if (static_cast<int>(chain.getNrOfJoints()) != n) return {1e300, 1e300};
  Model model = build_model(robot);
  Data data(n);
  KDL::ChainDynParam dyn(chain, KDL::Vector(robot.gravity.x, robot.gravity.y, robot.gravity.z));
  KDL::JntArray q(n), grav(n);
  KDL::JntSpaceInertiaMatrix H(n);
  double total_mass = robot.payload.nominal();
  for (const auto& j : robot.joints) total_mass += j.link.mass;
  const double g_floor = 0.1 * std::sqrt(dot(robot.gravity, robot.gravity)) * total_mass;
  KdlDiff d;
  for (int trial = 0; trial < 10; ++trial) {
    auto qv = test::random_vector(rng, n, -M_PI, M_PI);
    for (int i = 0; i < n; ++i) q(i) = qv[i];
    if (dyn.JntToMass(q, H) < 0 || dyn.JntToGravity(q, grav) < 0) return {1e300, 1e300};
    const auto M = mass_matrix(model, data, qv.data());
    const auto g = gravity_torque(model, data, qv.data());
    double sM = 1e-300, sg = g_floor + 1e-300, dM = 0, dg = 0;
    for (int i = 0; i < n; ++i) {
      sg = std::max(sg, std::fabs(grav(i)));
      dg = std::max(dg, std::fabs(g[i] - grav(i)));
      for (int j = 0; j < n; ++j) {
        const double arm = i == j ? robot.joints[i].armature() : 0.0;
        sM = std::max(sM, std::fabs(H(i, j)));
        dM = std::max(dM, std::fabs(M[i * n + j] - arm - H(i, j)));
      }
    }
    d.M = std::max(d.M, dM / sM);
    d.g = std::max(d.g, dg / sg);
  }
  return d;
}

Outcome check_robot(int index, int n, const Options& o) {
  std::mt19937 rng(o.seed * 1000003u + static_cast<unsigned>(index) * 7919u + static_cast<unsigned>(n));
  Outcome out;
  out.n = n;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    Robot robot;
    KDL::Chain chain;
    if (rng() % 2) {
      std::string tip;
      const std::string text = test::random_urdf(rng, n, &tip);
      robot = parse_robot_urdf(text, "random.urdf");
      out.kind = "urdf";
      KDL::Tree tree;
      if (!kdl_parser::treeFromString(text, tree) || !tree.getChain("base", tip, chain))
        throw std::runtime_error("kdl_parser could not read the generated URDF");
    } else {
      robot = test::random_robot(rng, n);
      out.kind = robot.convention == Convention::StandardDH ? "standard-dh" : "modified-dh";
      chain = chain_from_dh(robot);
    }
    const KdlDiff kd = compare_with_kdl(robot, chain, rng);
    out.kdl_rel = kd.worst();
    out.kdl_ok = out.kdl_rel <= 1e-9;
    if (!out.kdl_ok) {
      std::ostringstream m;
      m << "model differs from KDL's: M by " << kd.M << ", g by " << kd.g << " relative (robot " << index << ")";
      out.detail = m.str();
    }
    BoundsOptions bo;
    bo.form = BoundForm::Paper;
    bo.tolerance = o.tol;
    bo.max_seconds = o.max_seconds;
    bo.threads = 1;
    // the paper's form (all six constants), then the norm form of kg, kM, kc1, kc2, each against
    // its own sampled maximum, and the norm form never above the paper's
    std::map<std::string, BoundConstant> paper_bound;
    struct Check {
      const char* name;
      BoundForm form;
      bool scaled;
    };
    std::vector<Check> checks;
    for (const char* name : {"kg", "kM", "kc1", "kc2", "lambda_max_M", "lambda_min_M"}) checks.push_back({name, BoundForm::Paper, false});
    for (const char* name : {"kg", "kM", "kc1", "kc2"}) checks.push_back({name, BoundForm::Norm, false});
    // and all six in the norm form of the model in random coordinates x = S⁻¹q (coordinates.hpp),
    // s_i log-uniform in [1e-3, 1e3]: very uneven weights on the entries
    for (const char* name : {"kg", "kM", "kc1", "kc2", "lambda_max_M", "lambda_min_M"}) checks.push_back({name, BoundForm::Norm, true});
    std::vector<double> scale(static_cast<std::size_t>(robot.dof()));
    std::uniform_real_distribution<double> log_s(std::log(1e-3), std::log(1e3));
    for (double& v : scale) v = std::exp(log_s(rng));
    const Coordinates S = explicit_coordinates(scale);
    for (const auto& [name, form, in_x] : checks) {
      bo.form = form;
      bo.coordinates = in_x ? S : Coordinates{};
      const BoundConstant c = compute_bound(robot, name, bo);
      const double s = test::sampled_max(robot, name, o.samples, rng, 5, form, in_x ? &S : nullptr);
      if (in_x) ++out.scaled;
      // the norm of a tensor is at most the paper's n^k times its largest entry, so two complete
      // searches (each within its tolerance of the truth) must keep that order; a search the time
      // limit stopped is sound but may be looser than the other form's, and is only counted
      if (form == BoundForm::Paper) paper_bound[name] = c;
      else if (!in_x && c.bound > paper_bound[name].bound) {
        if (c.complete && paper_bound[name].complete) {
          ++out.violations;
          ++out.above_paper;
          if (out.detail.empty()) {
            std::ostringstream m;
            m.precision(17);
            m << name << ": norm form " << c.bound << " above the paper's " << paper_bound[name].bound << " (robot " << index << ")";
            out.detail = m.str();
          }
        } else {
          ++out.above_paper_stopped;
        }
      }
      ++out.checked;
      if (!c.complete) ++out.incomplete;
      // upper bounds: bound ≥ sampled max; λm: bound ≤ −(sampled max of −λmin)
      const double excess = c.is_lower ? -s - c.bound : c.bound - s;
      const double rel = excess / std::max(std::fabs(s), 1e-300);
      out.worst_margin = std::min(out.worst_margin, rel);
      // the sampled value is computed in double: allow its own rounding (1e-12 relative)
      if (excess < -1e-12 * std::fabs(s) - 1e-300) {
        ++out.violations;
        if (out.detail.empty()) {
          std::ostringstream m;
          m.precision(17);
          m << name << " (" << to_string(form) << " form" << (in_x ? ", " + S.describe() : std::string()) << "): certified " << (c.is_lower ? "lower " : "upper ") << c.bound
            << ", sampled " << (c.is_lower ? -s : s)
            << " (robot " << index << ")";
          out.detail = m.str();
        }
      }
    }
  } catch (const std::exception& e) {
    out.error = true;
    out.detail = e.what();
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

int parse_args(int argc, char** argv, Options& o) {
  for (int i = 1; i < argc; ++i) {
    auto need = [&](const char* flag) -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "rcgain_soundness: %s needs a value\n", flag);
        std::exit(2);
      }
      return argv[++i];
    };
    const std::string a = argv[i];
    if (a == "--small") o.small = std::atoi(need("--small"));
    else if (a == "--large") o.large = std::atoi(need("--large"));
    else if (a == "--seed") o.seed = static_cast<unsigned>(std::strtoul(need("--seed"), nullptr, 10));
    else if (a == "--tol") o.tol = std::atof(need("--tol"));
    else if (a == "--max-seconds") o.max_seconds = std::atof(need("--max-seconds"));
    else if (a == "--samples") o.samples = std::atoi(need("--samples"));
    else if (a == "--threads") o.threads = std::max(1, std::atoi(need("--threads")));
    else if (a == "--report") o.report = need("--report");
    else if (a == "--quiet") o.quiet = true;
    else if (a == "--only") o.only = std::atoi(need("--only"));
    else {
      std::fprintf(stderr, "rcgain_soundness: unknown option %s\n", a.c_str());
      return 2;
    }
  }
  if (o.small < 0 || o.large < 0 || !(o.tol > 0) || !(o.max_seconds > 0) || o.samples < 1) {
    std::fprintf(stderr, "rcgain_soundness: counts must be >= 0, tol and max-seconds > 0, samples >= 1\n");
    return 2;
  }
  return 0;
}

}  // namespace
}  // namespace rcgain

int main(int argc, char** argv) {
  using namespace rcgain;
  Options o;
  if (int rc = parse_args(argc, argv, o)) return rc;
  // the work list: small robots n = 2..4 and large ones n = 5..7, in turn
  std::vector<std::pair<int, int>> work;  // (index, n)
  for (int k = 0; k < o.small; ++k) work.emplace_back(k, 2 + k % 3);
  for (int k = 0; k < o.large; ++k) work.emplace_back(o.small + k, 5 + k % 3);
  if (o.only >= 0) {
    std::vector<std::pair<int, int>> one;
    for (const auto& w : work)
      if (w.first == o.only) one.push_back(w);
    work = one;
  }
  std::vector<Outcome> results(work.size());
  std::atomic<std::size_t> next{0};
  std::atomic<int> done{0};
  std::mutex mu;
  const auto start = std::chrono::steady_clock::now();
  auto worker = [&] {
    for (std::size_t k; (k = next++) < work.size();) {
      results[k] = check_robot(work[k].first, work[k].second, o);
      const int d = ++done;
      if (!o.quiet && (d % 25 == 0 || d == static_cast<int>(work.size()))) {
        std::lock_guard<std::mutex> lock(mu);
        std::fprintf(stderr, "soundness: %d/%zu robots, %.0f s\n", d, work.size(),
                     std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < o.threads; ++t) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  struct Row {
    int robots = 0, constants = 0, scaled = 0, violations = 0, incomplete = 0, kdl_bad = 0, errors = 0, above_paper = 0, above_stopped = 0;
    double worst_margin = 1e300, kdl_worst = 0, seconds = 0;
  };
  std::map<std::pair<int, std::string>, Row> rows;
  Row total;
  std::vector<std::string> problems;
  for (const Outcome& r : results) {
    for (Row* w : {&rows[{r.n, r.kind}], &total}) {
      ++w->robots;
      w->constants += r.checked;
      w->scaled += r.scaled;
      w->violations += r.violations;
      w->above_paper += r.above_paper;
      w->above_stopped += r.above_paper_stopped;
      w->incomplete += r.incomplete;
      w->kdl_bad += r.kdl_ok ? 0 : 1;
      w->errors += r.error ? 1 : 0;
      w->worst_margin = std::min(w->worst_margin, r.worst_margin);
      w->kdl_worst = std::max(w->kdl_worst, r.kdl_rel);
      w->seconds += r.seconds;
    }
    if (r.violations || r.error || !r.kdl_ok)
      problems.push_back("n = " + std::to_string(r.n) + " " + r.kind + ": " + r.detail);
  }
  std::ostringstream md;
  char buf[512];
  md << "| n | robots | kind | constants checked (paper's form and norm form) | of them in random coordinates S | violations | of them norm form above the paper's, both complete | "
        "norm form above the paper's, a search stopped by the time limit (sound) | model vs KDL, worst rel. | KDL disagreements | errors | "
        "incomplete (time limit) | smallest (bound − sampled)/sampled | CPU s |\n";
  md << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& [key, w] : rows) {
    std::snprintf(buf, sizeof buf, "| %d | %d | %s | %d | %d | %d | %d | %d | %.1e | %d | %d | %d | %.2e | %.0f |\n", key.first, w.robots,
                  key.second.c_str(), w.constants, w.scaled, w.violations, w.above_paper, w.above_stopped, w.kdl_worst, w.kdl_bad, w.errors,
                  w.incomplete, w.worst_margin, w.seconds);
    md << buf;
  }
  std::snprintf(buf, sizeof buf, "| all | %d | | %d | %d | %d | %d | %d | %.1e | %d | %d | %d | %.2e | %.0f |\n", total.robots,
                total.constants, total.scaled, total.violations, total.above_paper, total.above_stopped, total.kdl_worst, total.kdl_bad,
                total.errors, total.incomplete, total.worst_margin, total.seconds);
  md << buf;
  std::snprintf(buf, sizeof buf,
                "\n%d robots (%d with n = 2..4, %d with n = 5..7), seed %u, tolerance %.0e, time limit %.3g s on each robot's whole search, "
                "%d samples + compass refinement per constant; %.0f s wall on %d threads.\n",
                total.robots, o.small, o.large, o.seed, o.tol, o.max_seconds, o.samples, seconds, o.threads);
  md << buf;
  if (problems.empty()) md << "\nNo violation, no model disagreement, no error.\n";
  else {
    md << "\nProblems:\n";
    for (const auto& p : problems) md << "- " << p << "\n";
  }
  std::printf("%s", md.str().c_str());
  if (!o.report.empty()) {
    const std::string tmp = o.report + ".tmp";
    std::ofstream(tmp) << md.str();
    std::rename(tmp.c_str(), o.report.c_str());
  }
  const int failed = total.violations + total.kdl_bad + total.errors;
  std::printf("%d passed, %d failed\n", total.robots - static_cast<int>(problems.size()), static_cast<int>(problems.size()));
  return failed ? 1 : 0;
}
