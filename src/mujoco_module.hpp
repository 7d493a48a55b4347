// The interface between the library's MuJoCo plant (mujoco_plant.cpp) and the module
// rcgain_mujoco.so (mujoco_module.cpp) that holds MuJoCo: MuJoCo is loaded only by the processes
// that simulate in it (module_loader.hpp says why). The module is a thin layer over MuJoCo's C
// API; everything rcgain decides (the model's source, the friction, the controller loop, the
// metrics) is in the library.
//
// Both sides are built together from this header; the module says which build of it it was
// compiled against (mujoco_module_abi) and the loader refuses a copy whose answer differs.
#pragma once

#include <string>

namespace rcgain::detail {

/// What the plant is set to after loading, overriding what the file says: rcgain's friction and
/// armature (the case's, which may differ from the robot file's), gravity, the step.
struct MjPlantSettings {
  int n = 0;
  const double* armature = nullptr;      ///< n values
  const double* damping = nullptr;       ///< n values, viscous friction
  const double* frictionloss = nullptr;  ///< n values, Coulomb friction
  double gravity[3] = {0, 0, -9.81};
  double timestep = 1e-4;
  int integrator = 1;  ///< mjINT_EULER 0, mjINT_RK4 1, mjINT_IMPLICIT 2
};

/// The module's functions. `plant` is the module's handle (a model and its data).
struct MjApi {
  /// Loads a URDF or MJCF file (path) or MJCF text (xml, path then only names it), with contacts
  /// and joint limits disabled (rcgain's model has neither). nullptr and *error on failure.
  void* (*open)(const char* path, const char* xml, std::string* error);
  void (*close)(void* plant);
  /// The number of degrees of freedom (nv) and of hinge joints; joint k's name.
  int (*dof)(void* plant);
  const char* (*joint_name)(void* plant, int k);
  /// What the file says of joint k: armature, damping, frictionloss.
  void (*joint_params)(void* plant, int k, double* armature, double* damping, double* frictionloss);
  /// Applies settings (and mj_setConst: the constraint scaling depends on the armature).
  void (*configure)(void* plant, const MjPlantSettings* s);
  /// State (qpos, qvel, time) set, and mj_forward.
  void (*set_state)(void* plant, const double* q, const double* qd, double t);
  /// `steps` steps under the generalised force tau (qfrc_applied). Returns false when MuJoCo
  /// warned of a bad number in qpos, qvel or qacc (it then resets the state: the run diverged).
  bool (*step)(void* plant, const double* tau, int steps);
  void (*state)(void* plant, double* q, double* qd, double* t);
  /// After set_state: M(q) (n×n, row-major, with the armature) and the bias C(q, q̇)q̇ + g(q).
  void (*mass_bias)(void* plant, double* M, double* bias);
  /// After a step: the constraint force on each dof (the frictionloss rows), qfrc_constraint.
  void (*constraint_force)(void* plant, double* f);
  const char* (*version)();
};

using MjApiFn = const MjApi* (*)();
inline constexpr const char* kMujocoModuleFile = "rcgain_mujoco.so";
inline constexpr const char* kMujocoApiSymbol = "rcgain_mujoco_api";
inline constexpr const char* kMujocoAbiSymbol = "rcgain_mujoco_abi";

inline std::string mujoco_module_abi() {
  return std::string("rcgain ") + RCGAIN_VERSION + ", MjApi " + std::to_string(sizeof(MjApi)) + ", MjPlantSettings " +
         std::to_string(sizeof(MjPlantSettings))
#if defined(__GLIBCXX__)
         + ", libstdc++ " + std::to_string(__GLIBCXX__)
#endif
      ;
}

}  // namespace rcgain::detail
