// The sampled repetitive controller (controller.hpp).
#include "rcgain/controller.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "rcgain/error.hpp"
#include "rcgain/gainset.hpp"

namespace rcgain {

RepetitiveController::RepetitiveController(const Gains& gains, const Reference& reference, const ControllerOptions& o)
    : gains_(gains), reference_(reference), law_(o.law), n_(reference.dof()),
      N_(o.law == Law::Repetitive ? gains.N : 0), T_(o.sample_time), t0_(o.t0), limits_(o.torque_limits) {
  if (!(T_ > 0) || !std::isfinite(T_)) throw std::invalid_argument("controller: the sample time must be positive and finite");
  if (static_cast<int>(gains_.Kp.size()) != n_ || static_cast<int>(gains_.Kd.size()) != n_ ||
      static_cast<int>(gains_.KI.size()) != n_ || static_cast<int>(gains_.Q.size()) < N_)
    throw std::invalid_argument("controller: the gains and the reference have different numbers of joints");
  for (int k = 0; k < N_; ++k)
    if (static_cast<int>(gains_.Q[k].size()) != n_) throw std::invalid_argument("controller: Q has the wrong size");
  if (!limits_.empty() && static_cast<int>(limits_.size()) != n_)
    throw std::invalid_argument("controller: one torque limit per joint");
  for (int k = 0; k < N_; ++k) {
    const double W = (k + 1) * reference_.omega, c = std::cos(W * T_), s = std::sin(W * T_);
    cos_.push_back(c);
    sin_over_.push_back(s / W);
    one_minus_cos_over2_.push_back((1 - c) / (W * W));
    omega_sin_.push_back(W * s);
  }
  for (auto* v : {&z0_, &qr_, &vr_, &e_, &ed_, &raw_, &u_, &memory_, &z0_next_, &raw_next_, &memory_next_}) v->assign(n_, 0.0);
  z_.assign(static_cast<std::size_t>(N_) * n_, 0.0);
  zd_ = z_;
  z_next_ = z_;
  zd_next_ = z_;
}

void RepetitiveController::reset(double t0) noexcept {
  std::fill(z0_.begin(), z0_.end(), 0.0);
  std::fill(z_.begin(), z_.end(), 0.0);
  std::fill(zd_.begin(), zd_.end(), 0.0);
  t0_ = t0;
  j_ = 0;
}

void RepetitiveController::reset(double t0, const double* z0, const double* z, const double* zd) noexcept {
  std::copy(z0, z0 + n_, z0_.begin());
  std::copy(z, z + z_.size(), z_.begin());
  std::copy(zd, zd + zd_.size(), zd_.begin());
  t0_ = t0;
  j_ = 0;
}

const double* RepetitiveController::update(const double* q, const double* qd) noexcept {
  const int n = n_;
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(q[i]) || !std::isfinite(qd[i])) return nullptr;
  reference_.eval(time(), qr_.data(), vr_.data(), static_cast<double*>(nullptr));
  for (int i = 0; i < n; ++i) {
    e_[i] = q[i] - qr_[i];
    ed_[i] = qd[i] - vr_[i];
  }
  // the update is made in the *_next_ buffers and committed only when all of it is finite
  bool finite = true;
  control_torque(gains_, law_, n, e_.data(), ed_.data(), z0_.data(), zd_.data(), raw_next_.data(), memory_next_.data());
  for (int i = 0; i < n; ++i) finite = finite && std::isfinite(raw_next_[i]);
  // the bank over [t_j, t_j + T] with w2 held (exact)
  const double a = gains_.alpha;
  for (int i = 0; i < n; ++i) {
    const double w2 = ed_[i] + a * e_[i];
    z0_next_[i] = z0_[i] + T_ * w2;
    finite = finite && std::isfinite(z0_next_[i]);
    for (int k = 0; k < N_; ++k) {
      const std::size_t at = static_cast<std::size_t>(k) * n + i;
      const double z = z_[at], zd = zd_[at], qw = gains_.Q[k][i] * w2;
      z_next_[at] = cos_[k] * z + sin_over_[k] * zd + one_minus_cos_over2_[k] * qw;
      zd_next_[at] = -omega_sin_[k] * z + cos_[k] * zd + sin_over_[k] * qw;
      finite = finite && std::isfinite(z_next_[at]) && std::isfinite(zd_next_[at]);
    }
  }
  if (!finite) return nullptr;
  // swaps of equal-sized vectors: no allocation
  z0_.swap(z0_next_);
  z_.swap(z_next_);
  zd_.swap(zd_next_);
  raw_.swap(raw_next_);
  memory_.swap(memory_next_);
  for (int i = 0; i < n; ++i) u_[i] = limits_.empty() ? raw_[i] : std::max(-limits_[i], std::min(limits_[i], raw_[i]));
  ++j_;
  return u_.data();
}

RepetitiveController controller_from_file(const std::string& path, double sample_time, Law law, bool clamp,
                                          bool allow_uncertified) {
  CaseAndGains cg = load_case_or_gainset(path);
  require_certified(cg, allow_uncertified);
  ControllerOptions o;
  o.law = law;
  if (sample_time > 0) o.sample_time = sample_time;
  else if (cg.c.control_rate > 0) o.sample_time = 1 / cg.c.control_rate;
  else throw InputError(path, "/control/rate", "no control rate: the case names none and no sample time was given");
  if (clamp)
    for (const JointDesc& j : cg.c.robot.joints)
      o.torque_limits.push_back(j.torque_limit ? *j.torque_limit : std::numeric_limits<double>::infinity());
  return RepetitiveController(cg.gains, cg.c.reference, o);
}

}  // namespace rcgain
