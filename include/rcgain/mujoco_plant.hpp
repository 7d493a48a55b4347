// MuJoCo as the plant: the certified controller (RepetitiveController at its rate, the torque
// held between samples) against the robot as MuJoCo simulates it (docs/mujoco.md).
//
// The model is MuJoCo's own reading of the robot file where it can make one: a URDF through
// MuJoCo's URDF importer (an independent reading of the same file, checked joint by joint against
// rcgain's); a DH robot, a URDF MuJoCo refuses and a robot with a payload are written as MJCF by
// export_mjcf (mjcf.hpp). Either way the joints' armature (Jm·G²), damping (viscous friction)
// and frictionloss (Coulomb friction) are set from the case, gravity from the robot file, and
// contacts and joint limits are off (rcgain's model has neither).
//
// MuJoCo's friction is not the exact sign law: frictionloss is a soft constraint whose force is
// bounded by Fc, so a joint that should stick creeps at a small velocity under any torque below
// Fc, and a sliding joint feels Fc once the constraint saturates (docs/mujoco.md has the
// measurement, mujoco_friction_probe below makes it).
//
// MuJoCo is optional at build time: mujoco_available() says whether this build has it.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "rcgain/robot.hpp"
#include "rcgain/simulate.hpp"

namespace rcgain {

struct CaseSimulation;  // case_simulation.hpp: a case's loop, options and scenarios

enum class MujocoIntegrator { Euler, RK4, Implicit };
const char* mujoco_integrator_name(MujocoIntegrator k);
/// "euler", "rk4", "implicit"; false for anything else.
bool mujoco_integrator_from_name(const std::string& s, MujocoIntegrator* out);

/// The longest MuJoCo step the plant takes by default, s: MuJoCo's RK4 at 1e-4 s is within 1e-9
/// rad of rcgain's tight runs without friction (tests/test_mujoco.cpp), so what the comparison
/// shows is the models' difference, not the step's.
constexpr double kMujocoMaxTimestep = 1e-4;
/// The controller's rate for a case that runs it in continuous time (the paper's analysis), Hz:
/// the first of 1, 2, 5 × 10^k Hz from 1 kHz that is at least four times `velocity_loop_min_rate`
/// (max Kd / 2μ, below which the sampled velocity loop is unstable: at four times it the loop's
/// discrete pole is at 1/2, the sampled loop close to the continuous one the analysis is of).
double mujoco_default_rate(double velocity_loop_min_rate);

struct MujocoOptions {
  /// s; 0: the longest step ≤ kMujocoMaxTimestep that divides the control period. Otherwise it
  /// must divide the period (to 1e-9 of it): the torque changes only at the controller's samples.
  double timestep = 0;
  MujocoIntegrator integrator = MujocoIntegrator::RK4;
  /// Use MuJoCo's URDF importer for a URDF robot (false: rcgain's MJCF export for every robot).
  bool prefer_urdf = true;
  bool is_valid(std::string* why = nullptr) const;
};

/// This build has MuJoCo and its module loads; otherwise false and *why says what to do.
bool mujoco_available(std::string* why = nullptr);
/// MuJoCo's version string ("2.2.2"); throws std::runtime_error when unavailable.
std::string mujoco_version();

/// How the plant's model was made.
struct MujocoModelSource {
  std::string kind;    ///< "urdf" (MuJoCo's importer) or "mjcf" (rcgain export-mjcf)
  std::string file;    ///< the robot file
  std::string urdf_refused;  ///< MuJoCo's importer's reason, when a URDF was written as MJCF instead
  std::vector<std::string> notes;  ///< export_mjcf's changes (mjcf.hpp)
  std::string describe() const;
};

/// A robot loaded into MuJoCo. Throws std::runtime_error when MuJoCo is unavailable, InputError
/// (the robot file, the reason) when MuJoCo refuses the model rcgain wrote.
class MujocoPlant {
 public:
  explicit MujocoPlant(const Robot& robot, const MujocoOptions& options = {});
  ~MujocoPlant();
  MujocoPlant(MujocoPlant&&) noexcept;
  MujocoPlant& operator=(MujocoPlant&&) noexcept;
  MujocoPlant(const MujocoPlant&) = delete;
  MujocoPlant& operator=(const MujocoPlant&) = delete;

  const MujocoModelSource& source() const { return source_; }
  int dof() const { return n_; }
  /// What the model file says of joint i (before configure): armature, damping, frictionloss.
  void file_joint(int i, double* armature, double* damping, double* frictionloss) const;
  /// Sets the joints' armature, damping and frictionloss, gravity, the step and the integrator.
  void configure(const std::vector<double>& armature, const std::vector<double>& damping,
                 const std::vector<double>& frictionloss, const Vec3<double>& gravity, double timestep,
                 MujocoIntegrator integrator);
  void set_state(const double* q, const double* qd, double t);
  /// `steps` steps under joint torques tau; false when MuJoCo found a bad number (diverged).
  bool step(const double* tau, int steps = 1);
  void state(double* q, double* qd, double* t) const;
  /// After set_state: M(q) (n×n, column-major as rcgain's mass_matrix; it is symmetric) and
  /// C(q, q̇)q̇ + g(q).
  void mass_bias(std::vector<double>& M, std::vector<double>& bias) const;
  /// After a step: the constraint force on each joint (MuJoCo's frictionloss force).
  void constraint_force(double* f) const;

 private:
  void* handle_ = nullptr;
  const void* api_ = nullptr;
  int n_ = 0;
  MujocoModelSource source_;
};

/// The MuJoCo run of a scenario: its metrics as simulate's (peaks, per-period errors, status;
/// the samples when options.keep_samples), on the same metric grid as rcgain's runs (MuJoCo's
/// state between its steps by cubic Hermite interpolation of q and q̇, error O(h⁴)).
struct MujocoRun {
  SimulationResult result;
  MujocoModelSource source;
  double control_rate = 0;  ///< Hz (the case's; mujoco_default_rate's for a continuous case in verify)
  double timestep = 0;
  int substeps = 0;         ///< MuJoCo steps per control period
};

/// The control rate and MuJoCo step a run takes: o's control rate (1 kHz when continuous;
/// verify sets mujoco_default_rate's), the step per MujocoOptions::timestep. Throws InputError (field "timestep")
/// when a given step does not divide the period.
void mujoco_timing(const SimulationOptions& o, const MujocoOptions& mo, double* rate, double* timestep, int* substeps);

/// Runs scenario `sc` of the case's loop in MuJoCo with cs.plant_robot (the case's robot, or its
/// "plant" file). The repetitive controller is RepetitiveController at the rate mujoco_timing
/// gives. Friction mode Off zeroes damping and frictionloss; Compensated is refused (the
/// repetitive controller does not compensate); the case's tanh smoothing does not apply (MuJoCo
/// has its own law). Disturbance terms are applied at each MuJoCo step's start.
MujocoRun simulate_mujoco(const CaseSimulation& cs, const Scenario& sc, const MujocoOptions& mo = {});

/// MuJoCo's frictionloss against the exact sign law on one joint of inertia `inertia` (no
/// gravity, no damping) with Coulomb friction fc: for each ratio r, the torque r·fc held for
/// `seconds` from rest. A ratio below 1 should stick (the exact law: q̇ = 0); above 1 slide at
/// q̈ = (r − 1)fc/inertia.
struct FrictionProbe {
  double ratio = 0;
  double final_velocity = 0;       ///< MuJoCo's q̇ at the end, rad/s (exact: 0 below 1)
  double exact_velocity = 0;       ///< the sign law's, rad/s
  double friction_force = 0;       ///< MuJoCo's frictionloss force at the end, N m (exact: r·fc below 1, fc above)
};
std::vector<FrictionProbe> mujoco_friction_probe(double fc, double inertia, const std::vector<double>& ratios,
                                                 double seconds, double timestep, MujocoIntegrator integrator);

}  // namespace rcgain
