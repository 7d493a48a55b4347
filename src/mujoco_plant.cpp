#include "rcgain/mujoco_plant.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "mujoco_module.hpp"
#include "module_loader.hpp"
#include "rcgain/case_simulation.hpp"
#include "rcgain/controller.hpp"
#include "rcgain/error.hpp"
#include "rcgain/mjcf.hpp"
#include "rcgain/ode.hpp"

namespace rcgain {

namespace {

#ifdef RCGAIN_HAVE_MUJOCO
constexpr bool kBuiltWithMujoco = true;
#else
constexpr bool kBuiltWithMujoco = false;
#endif

/// The module's functions, loaded on first use; nullptr and *why when they cannot be.
const detail::MjApi* api(std::string* why) {
  struct Loaded {
    const detail::MjApi* api = nullptr;
    std::string error;
  };
  static const Loaded loaded = [] {
    Loaded l;
    if (!kBuiltWithMujoco) {
      l.error = "this rcgain was built without MuJoCo (libmujoco-dev was not found when it was configured; install it, "
                "e.g. with tools/setup.sh, and configure again)";
      return l;
    }
    try {
      auto fn = reinterpret_cast<detail::MjApiFn>(detail::load_module_symbol(
          detail::module_candidates(detail::kMujocoModuleFile, reinterpret_cast<const void*>(&mujoco_version)),
          detail::kMujocoApiSymbol, "the MuJoCo module rcgain_mujoco.so",
          detail::abi_check(detail::kMujocoAbiSymbol, detail::mujoco_module_abi())));
      l.api = fn();
    } catch (const std::exception& e) {
      l.error = e.what();
    }
    return l;
  }();
  if (!loaded.api && why) *why = loaded.error;
  return loaded.api;
}

const detail::MjApi& require_api() {
  std::string why;
  const detail::MjApi* a = api(&why);
  if (!a) throw std::runtime_error("MuJoCo is not available: " + why);
  return *a;
}

bool is_urdf_file(const std::string& path) {
  std::ifstream f(path);
  char c = 0;
  while (f.get(c) && std::isspace(static_cast<unsigned char>(c))) {
  }
  return f && c == '<';
}

std::string short_num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace

const char* mujoco_integrator_name(MujocoIntegrator k) {
  switch (k) {
    case MujocoIntegrator::Euler: return "euler";
    case MujocoIntegrator::RK4: return "rk4";
    case MujocoIntegrator::Implicit: return "implicit";
  }
  return "?";
}

bool mujoco_integrator_from_name(const std::string& s, MujocoIntegrator* out) {
  for (MujocoIntegrator k : {MujocoIntegrator::Euler, MujocoIntegrator::RK4, MujocoIntegrator::Implicit})
    if (s == mujoco_integrator_name(k)) {
      *out = k;
      return true;
    }
  return false;
}

bool MujocoOptions::is_valid(std::string* why) const {
  if (!(timestep >= 0) || !std::isfinite(timestep) || (timestep > 0 && timestep < 1e-7)) {
    if (why) *why = "the MuJoCo timestep must be 0 (automatic) or between 1e-7 s and the control period";
    return false;
  }
  return true;
}

double mujoco_default_rate(double velocity_loop_min_rate) {
  const double need = std::isfinite(velocity_loop_min_rate) ? 4 * velocity_loop_min_rate : 0;
  for (double decade = 1e3; decade < 1e7; decade *= 10)
    for (double m : {1.0, 2.0, 5.0})
      if (m * decade >= need) return m * decade;
  return 1e7;
}

bool mujoco_available(std::string* why) { return api(why) != nullptr; }

std::string mujoco_version() { return require_api().version(); }

std::string MujocoModelSource::describe() const {
  std::string s = kind == "urdf" ? "MuJoCo's URDF importer on " + file : "rcgain's MJCF export of " + file;
  if (!urdf_refused.empty()) s += " (MuJoCo's URDF importer refused it: " + urdf_refused + ")";
  return s;
}

MujocoPlant::MujocoPlant(const Robot& robot, const MujocoOptions& options) {
  const detail::MjApi& a = require_api();
  api_ = &a;
  n_ = robot.dof();
  source_.file = robot.source;
  std::string error;
  if (options.prefer_urdf && !robot.payload.present && !robot.source.empty() && is_urdf_file(robot.source)) {
    handle_ = a.open(robot.source.c_str(), nullptr, &error);
    if (handle_) {
      // the same joints in the same order as rcgain's reading, or MuJoCo's reading is not used
      bool same = a.dof(handle_) == n_;
      for (int i = 0; same && i < n_; ++i) same = robot.joints[i].name == a.joint_name(handle_, i);
      if (same) {
        source_.kind = "urdf";
        return;
      }
      error = "its joints are not rcgain's (" + std::to_string(a.dof(handle_)) + " degrees of freedom, against " +
              std::to_string(n_) + " joints)";
      a.close(handle_);
      handle_ = nullptr;
    }
    source_.urdf_refused = error;
  }
  const MjcfExport ex = export_mjcf(robot);
  source_.kind = "mjcf";
  source_.notes = ex.notes;
  error.clear();
  handle_ = a.open(robot.source.c_str(), ex.xml.c_str(), &error);
  if (!handle_) throw InputError(robot.source, "", "MuJoCo refuses the model rcgain wrote for it: " + error);
  if (a.dof(handle_) != n_) {
    a.close(handle_);
    handle_ = nullptr;
    throw std::logic_error("the exported MJCF does not have the robot's joints");
  }
}

MujocoPlant::~MujocoPlant() {
  if (handle_) static_cast<const detail::MjApi*>(api_)->close(handle_);
}

MujocoPlant::MujocoPlant(MujocoPlant&& o) noexcept
    : handle_(o.handle_), api_(o.api_), n_(o.n_), source_(std::move(o.source_)) {
  o.handle_ = nullptr;
}

MujocoPlant& MujocoPlant::operator=(MujocoPlant&& o) noexcept {
  std::swap(handle_, o.handle_);
  std::swap(api_, o.api_);
  std::swap(n_, o.n_);
  std::swap(source_, o.source_);
  return *this;
}

void MujocoPlant::file_joint(int i, double* armature, double* damping, double* frictionloss) const {
  static_cast<const detail::MjApi*>(api_)->joint_params(handle_, i, armature, damping, frictionloss);
}

void MujocoPlant::configure(const std::vector<double>& armature, const std::vector<double>& damping,
                            const std::vector<double>& frictionloss, const Vec3<double>& gravity, double timestep,
                            MujocoIntegrator integrator) {
  detail::MjPlantSettings s;
  s.n = n_;
  s.armature = armature.data();
  s.damping = damping.data();
  s.frictionloss = frictionloss.data();
  s.gravity[0] = gravity.x;
  s.gravity[1] = gravity.y;
  s.gravity[2] = gravity.z;
  s.timestep = timestep;
  s.integrator = static_cast<int>(integrator);  // mjINT_EULER, mjINT_RK4, mjINT_IMPLICIT in this order
  static_cast<const detail::MjApi*>(api_)->configure(handle_, &s);
}

void MujocoPlant::set_state(const double* q, const double* qd, double t) {
  static_cast<const detail::MjApi*>(api_)->set_state(handle_, q, qd, t);
}

bool MujocoPlant::step(const double* tau, int steps) {
  return static_cast<const detail::MjApi*>(api_)->step(handle_, tau, steps);
}

void MujocoPlant::state(double* q, double* qd, double* t) const {
  static_cast<const detail::MjApi*>(api_)->state(handle_, q, qd, t);
}

void MujocoPlant::mass_bias(std::vector<double>& M, std::vector<double>& bias) const {
  M.resize(static_cast<std::size_t>(n_) * n_);
  bias.resize(n_);
  static_cast<const detail::MjApi*>(api_)->mass_bias(handle_, M.data(), bias.data());
}

void MujocoPlant::constraint_force(double* f) const {
  static_cast<const detail::MjApi*>(api_)->constraint_force(handle_, f);
}

void mujoco_timing(const SimulationOptions& o, const MujocoOptions& mo, double* rate, double* timestep, int* substeps) {
  *rate = o.control_rate > 0 ? o.control_rate : 1000;
  const double T = 1 / *rate;
  if (mo.timestep > 0) {
    const double k = std::round(T / mo.timestep);
    if (k < 1 || std::fabs(k * mo.timestep - T) > 1e-9 * T)
      throw InputError("", "timestep", "the MuJoCo timestep " + short_num(mo.timestep) + " s must divide the control period " +
                                           short_num(T) + " s (the torque changes only at the controller's samples)");
    *substeps = static_cast<int>(k);
  } else {
    *substeps = static_cast<int>(std::ceil(T / kMujocoMaxTimestep * (1 - 1e-12)));
  }
  *timestep = T / *substeps;
}

MujocoRun simulate_mujoco(const CaseSimulation& cs, const Scenario& sc, const MujocoOptions& mo) {
  const Robot& plant_robot = cs.plant_robot;
  const auto wall0 = std::chrono::steady_clock::now();
  const SimulationOptions& o = cs.options;
  const ClosedLoop& loop = cs.loop;
  std::string why;
  if (!mo.is_valid(&why)) throw InputError("", "timestep", why);
  if (o.controller != ControllerKind::RC)
    throw InputError("", "controller", "the MuJoCo plant runs the repetitive controller only");
  if (o.friction == FrictionMode::Compensated)
    throw InputError("", "friction", "the repetitive controller does not compensate friction (compensated is for computed torque)");
  MujocoRun run;
  mujoco_timing(o, mo, &run.control_rate, &run.timestep, &run.substeps);
  const int n = plant_robot.dof();
  const double T = 1 / run.control_rate;
  const double t_end = sc.t_end > 0 ? sc.t_end : o.t_end;
  if (t_end * run.control_rate > double(o.max_steps))
    throw InputError("", "rate", "a controller at " + short_num(run.control_rate) + " Hz over " + short_num(t_end) +
                                     " s takes more than " + short_num(double(o.max_steps)) + " samples");
  const double period = loop.reference.period();
  if (metric_samples(t_end, period, o.samples_per_period) > kMaxSamples)
    throw InputError("", "t_end", "t_end = " + short_num(t_end) + " s keeps more than " + short_num(double(kMaxSamples)) +
                                      " samples: shorten t_end or lower samples_per_period");

  MujocoPlant plant(plant_robot, mo);
  run.source = plant.source();
  const Model& pm = loop.plant_model;
  std::vector<double> damping(n, 0.0), frictionloss(n, 0.0);
  for (int i = 0; o.friction == FrictionMode::On && i < n; ++i) {
    damping[i] = i < static_cast<int>(o.Fv.size()) ? o.Fv[i] : 0;
    frictionloss[i] = i < static_cast<int>(o.Fc.size()) ? o.Fc[i] : 0;
  }
  plant.configure(pm.armature, damping, frictionloss, o.gravity ? pm.gravity : Vec3<double>{0, 0, 0}, run.timestep,
                  mo.integrator);

  ControllerOptions co;
  co.sample_time = T;
  co.law = Law::Repetitive;
  RepetitiveController controller(loop.gains, loop.reference, co);
  if (!sc.z0.empty()) controller.reset(0.0, sc.z0.data(), sc.z.data(), sc.zd.data());

  SimulationResult& r = run.result;
  r.control_rate = run.control_rate;
  for (SampleTable* t : {&r.q, &r.q_ref, &r.error, &r.error_rate, &r.u, &r.u_memory}) t->set_columns(n);
  r.peak_torque.assign(n, 0.0);
  r.peak_torque_time.assign(n, 0.0);
  const long per = o.samples_per_period;
  const double ds = period / per;
  PeriodAccumulator periods(n, per);
  std::vector<double> q(sc.q0), qd(sc.qd0), q1(n), qd1(n), qs(n), vs(n), qr(n), vr(n), e(n), ed(n), tau(n), held(n, 0.0);
  plant.set_state(q.data(), qd.data(), 0.0);
  // one metric sample at time ts from the state (qs, vs) and the torque held
  auto record = [&](double ts, const double* qv, const double* vv) {
    loop.reference.eval(ts, qr.data(), vr.data(), static_cast<double*>(nullptr));
    for (int i = 0; i < n; ++i) {
      e[i] = qv[i] - qr[i];
      ed[i] = vv[i] - vr[i];
    }
    periods.add(e.data(), held.data(), loop.torque_limits);
    if (!o.keep_samples) return;
    r.t.push_back(ts);
    r.q.push_back(qv);
    r.q_ref.push_back(qr);
    r.error.push_back(e);
    r.error_rate.push_back(ed);
    r.u.push_back(held);
    r.u_memory.push_back(controller.memory());
  };
  long next_sample = 0;  // index of the next metric sample, at next_sample·ds
  const long last_sample = static_cast<long>(std::floor(t_end / ds + 1e-9));  // simulate's grid: t_end may round up to a sample
  double t = 0;
  // control samples at t_j = jT up to t_end; the plant is stepped on until the last metric sample
  // (t_end's, which may fall inside the last period) is recorded
  std::ostringstream fail;
  for (long j = 0; r.status == "completed" && (j * T <= t_end * (1 + 1e-12) || next_sample <= last_sample); ++j) {
    const double tj = j * T;
    const double* u = controller.update(q.data(), qd.data());
    if (!u) {
      r.status = "diverged";
      fail << "the controller refused the measurement at t = " << tj << " s (not finite, or its torque overflows)";
      break;
    }
    const bool counted = tj <= t_end * (1 + 1e-12);  // a sample past t_end only holds the torque to the end
    if (counted) ++r.control_samples;
    for (int i = 0; i < n; ++i) {
      held[i] = u[i];
      if (counted && std::fabs(u[i]) > r.peak_torque[i]) {
        r.peak_torque[i] = std::fabs(u[i]);
        r.peak_torque_time[i] = tj;
      }
    }
    if (next_sample == 0 && next_sample <= last_sample) {
      record(0.0, q.data(), qd.data());
      ++next_sample;
    }
    if (next_sample > last_sample && tj >= t_end * (1 - 1e-12)) break;
    for (int s = 0; s < run.substeps && r.status == "completed" && (next_sample <= last_sample || t < t_end * (1 - 1e-12)); ++s) {
      for (int i = 0; i < n; ++i) {
        const double lim = loop.torque_limits[i];
        tau[i] = o.saturate ? std::max(-lim, std::min(lim, held[i])) : held[i];
      }
      for (const DisturbanceTerm& w : o.disturbance) tau[w.joint] += w.at(t, loop.reference.omega);
      const double t0 = t;
      const bool ok = plant.step(tau.data(), 1);
      plant.state(q1.data(), qd1.data(), &t);
      if (!ok || !std::all_of(q1.begin(), q1.end(), [&](double v) { return std::fabs(v) <= o.divergence_limit; }) ||
          !std::all_of(qd1.begin(), qd1.end(), [&](double v) { return std::fabs(v) <= o.divergence_limit; })) {
        r.status = "diverged";
        fail << "the state left |x| <= " << o.divergence_limit << " (or MuJoCo found a bad number) at t = " << t0 << " s";
        break;
      }
      ++r.steps;
      // the metric samples in (t0, t]: cubic Hermite in q with q̇ at both ends
      const double h = t - t0;
      while (next_sample <= last_sample && next_sample * ds <= t + 1e-12 * h) {
        const double ts = next_sample * ds, th = std::min(1.0, std::max(0.0, (ts - t0) / h));
        const HermiteBasis at(th, h);
        const HermiteSlopeBasis slope(th, h);
        for (int i = 0; i < n; ++i) {
          qs[i] = at(q[i], qd[i], q1[i], qd1[i]);
          vs[i] = slope(q[i], qd[i], q1[i], qd1[i]);
        }
        record(ts, qs.data(), vs.data());
        ++next_sample;
      }
      q.swap(q1);
      qd.swap(qd1);
    }
    if (o.max_wall_seconds > 0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count() > o.max_wall_seconds) {
      r.status = "time_limit";
      fail << "the wall-clock budget of " << o.max_wall_seconds << " s ran out at t = " << t << " s";
    }
  }
  r.message = fail.str();
  r.t_final = t;
  r.final_state = q;
  r.final_state.insert(r.final_state.end(), qd.begin(), qd.end());
  periods.finish(r, period);
  r.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return run;
}

std::vector<FrictionProbe> mujoco_friction_probe(double fc, double inertia, const std::vector<double>& ratios,
                                                 double seconds, double timestep, MujocoIntegrator integrator) {
  // one joint about z through its centre of mass: M = inertia, no gravity torque
  Robot robot;
  robot.name = "friction probe";
  robot.convention = Convention::Frames;
  robot.gravity = {0, 0, 0};
  JointDesc j;
  j.name = "joint1";
  j.link.mass = 1;
  j.link.inertia.xx = j.link.inertia.yy = j.link.inertia.zz = inertia;
  j.coulomb = fc;
  robot.joints.push_back(j);
  MujocoOptions mo;
  mo.prefer_urdf = false;
  MujocoPlant plant(robot, mo);
  std::vector<FrictionProbe> out;
  for (double ratio : ratios) {
    plant.configure({0.0}, {0.0}, {fc}, {0, 0, 0}, timestep, integrator);  // and MuJoCo's state reset
    const double zero = 0;
    plant.set_state(&zero, &zero, 0);
    const double tau = ratio * fc;
    const int steps = static_cast<int>(std::round(seconds / timestep));
    plant.step(&tau, steps);
    FrictionProbe p;
    p.ratio = ratio;
    double q = 0, t = 0;
    plant.state(&q, &p.final_velocity, &t);
    plant.constraint_force(&p.friction_force);
    p.exact_velocity = ratio > 1 ? (ratio - 1) * fc / inertia * t : 0.0;
    out.push_back(p);
  }
  return out;
}

}  // namespace rcgain
