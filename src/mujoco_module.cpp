// rcgain_mujoco.so: MuJoCo behind the interface of mujoco_module.hpp. Loaded by the MuJoCo plant
// (mujoco_plant.cpp) on first use.
#include "mujoco_module.hpp"

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <vector>

#include <mujoco/mujoco.h>

namespace {

struct Plant {
  mjModel* m = nullptr;
  mjData* d = nullptr;
  std::vector<std::string> names;
  ~Plant() {
    if (d) mj_deleteData(d);
    if (m) mj_deleteModel(m);
  }
};

void* open(const char* path, const char* xml, std::string* error) {
  char err[1000] = "";
  mjModel* m = nullptr;
  if (xml) {
    // MJCF text through MuJoCo's virtual file system (mjVFS is 2 MB: on the heap)
    auto vfs = std::make_unique<mjVFS>();
    mj_defaultVFS(vfs.get());
    const std::size_t size = std::strlen(xml);
    if (mj_makeEmptyFileVFS(vfs.get(), "model.xml", static_cast<int>(size)) != 0) {
      *error = "MuJoCo's virtual file system refused the model text";
      return nullptr;
    }
    std::memcpy(vfs->filedata[mj_findFileVFS(vfs.get(), "model.xml")], xml, size);
    m = mj_loadXML("model.xml", vfs.get(), err, sizeof err);
    mj_deleteVFS(vfs.get());
  } else {
    m = mj_loadXML(path, nullptr, err, sizeof err);
  }
  if (!m) {
    *error = err[0] ? err : "MuJoCo could not load the model";
    // MuJoCo's messages run over lines ("Object name = ..., line = ..."): one line
    for (char& c : *error)
      if (c == '\n') c = ' ';
    while (!error->empty() && error->back() == ' ') error->pop_back();
    return nullptr;
  }
  auto p = std::make_unique<Plant>();
  p->m = m;
  // rcgain's model has no contacts and no joint limits (a run that would reach one is rcgain's
  // verdict to make, not a constraint's)
  m->opt.disableflags |= mjDSBL_CONTACT | mjDSBL_LIMIT;
  p->d = mj_makeData(m);
  if (!p->d) {
    *error = "MuJoCo could not allocate the model's data";
    return nullptr;
  }
  for (int j = 0; j < m->njnt; ++j) {
    const char* nm = mj_id2name(m, mjOBJ_JOINT, j);
    p->names.push_back(nm ? nm : "");
  }
  return p.release();
}

void close(void* plant) { delete static_cast<Plant*>(plant); }

int dof(void* plant) { return static_cast<Plant*>(plant)->m->nv; }

const char* joint_name(void* plant, int k) { return static_cast<Plant*>(plant)->names.at(k).c_str(); }

void joint_params(void* plant, int k, double* armature, double* damping, double* frictionloss) {
  const mjModel* m = static_cast<Plant*>(plant)->m;
  *armature = m->dof_armature[k];
  *damping = m->dof_damping[k];
  *frictionloss = m->dof_frictionloss[k];
}

void configure(void* plant, const rcgain::detail::MjPlantSettings* s) {
  auto* p = static_cast<Plant*>(plant);
  mjModel* m = p->m;
  for (int k = 0; k < s->n && k < m->nv; ++k) {
    m->dof_armature[k] = s->armature[k];
    m->dof_damping[k] = s->damping[k];
    m->dof_frictionloss[k] = s->frictionloss[k];
  }
  for (int a = 0; a < 3; ++a) m->opt.gravity[a] = s->gravity[a];
  m->opt.timestep = s->timestep;
  m->opt.integrator = s->integrator;
  mj_setConst(m, p->d);
  mj_resetData(m, p->d);
}

void set_state(void* plant, const double* q, const double* qd, double t) {
  auto* p = static_cast<Plant*>(plant);
  for (int k = 0; k < p->m->nv; ++k) {
    p->d->qpos[k] = q[k];
    p->d->qvel[k] = qd[k];
    p->d->qfrc_applied[k] = 0;
  }
  p->d->time = t;
  mj_forward(p->m, p->d);
}

bool step(void* plant, const double* tau, int steps) {
  auto* p = static_cast<Plant*>(plant);
  for (int k = 0; k < p->m->nv; ++k) p->d->qfrc_applied[k] = tau[k];
  const int bad0 = p->d->warning[mjWARN_BADQPOS].number + p->d->warning[mjWARN_BADQVEL].number +
                   p->d->warning[mjWARN_BADQACC].number;
  for (int s = 0; s < steps; ++s) mj_step(p->m, p->d);
  return p->d->warning[mjWARN_BADQPOS].number + p->d->warning[mjWARN_BADQVEL].number +
             p->d->warning[mjWARN_BADQACC].number == bad0;
}

void state(void* plant, double* q, double* qd, double* t) {
  auto* p = static_cast<Plant*>(plant);
  for (int k = 0; k < p->m->nv; ++k) {
    q[k] = p->d->qpos[k];
    qd[k] = p->d->qvel[k];
  }
  *t = p->d->time;
}

void mass_bias(void* plant, double* M, double* bias) {
  auto* p = static_cast<Plant*>(plant);
  mj_fullM(p->m, M, p->d->qM);
  for (int k = 0; k < p->m->nv; ++k) bias[k] = p->d->qfrc_bias[k];
}

void constraint_force(void* plant, double* f) {
  auto* p = static_cast<Plant*>(plant);
  for (int k = 0; k < p->m->nv; ++k) f[k] = p->d->qfrc_constraint[k];
}

const char* version() { return mj_versionString(); }

// MuJoCo's default handlers print to stdout and append to MUJOCO_LOG.TXT in the working
// directory. Its warnings (a bad number in qacc: the run diverged) are read back by step() from
// mjData::warning, so they are silenced here; its errors are reached only on internal faults (out
// of memory) and cannot unwind through MuJoCo's C frames: they end the process, saying why.
void ignore_warning(const char*) {}
[[noreturn]] void error_to_stderr(const char* msg) {
  std::fprintf(stderr, "rcgain: MuJoCo error: %s\n", msg);
  std::abort();
}

const rcgain::detail::MjApi kApi = {open, close, dof, joint_name, joint_params, configure, set_state,
                                    step, state, mass_bias, constraint_force, version};

}  // namespace

extern "C" __attribute__((visibility("default"))) const char* rcgain_mujoco_abi() {
  static const std::string abi = rcgain::detail::mujoco_module_abi();
  return abi.c_str();
}

extern "C" __attribute__((visibility("default"))) const rcgain::detail::MjApi* rcgain_mujoco_api() {
  mju_user_warning = ignore_warning;
  mju_user_error = error_to_stderr;
  return &kApi;
}
