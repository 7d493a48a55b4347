// The sampled controller class (controller.hpp), the sampled-data simulation and verification
// at a control rate.
#include <cmath>
#include <filesystem>
#include <complex>
#include <cstdio>
#include <limits>
#include <random>

#include <gtest/gtest.h>
#include <Eigen/Eigenvalues>
#include <unsupported/Eigen/MatrixFunctions>

#include "rcgain/control_law.hpp"
#include "rcgain/controller.hpp"
#include "rcgain/dynamics.hpp"
#include "rcgain/error.hpp"
#include "rcgain/gainset.hpp"
#include "rcgain/io.hpp"
#include "rcgain/l2_measure.hpp"
#include "rcgain/case_simulation.hpp"
#include "rcgain/simulate.hpp"
#include "rcgain/verify.hpp"
#include "test_paper_case.hpp"
#include "test_util.hpp"

namespace rcgain {
namespace {

ControllerOptions every(double T) {
  ControllerOptions o;
  o.sample_time = T;
  return o;
}

Reference constant_reference(int n, double omega) {
  Reference r;
  r.omega = omega;
  r.a0.assign(n, 0.1);
  return r;
}

Gains bank_gains(int n, int N) {
  Gains g;
  g.alpha = 1.7;
  g.Kp.assign(n, 30);
  g.Kd.assign(n, 4);
  g.kD1 = 0.5;
  g.KI.assign(n, 2);
  g.N = N;
  for (int k = 0; k < N; ++k) g.Q.push_back(std::vector<double>(n, 1.5 + 0.25 * k));
  return g;
}

// With q fixed off a constant reference, w2 = α q̃ is constant and (12)–(13) have the closed form
// z0 = w t, z_k = Qk w (1 − cos Ωt)/Ω², ż_k = Qk w sin(Ωt)/Ω; u follows (11) at each sample.
TEST(Controller, OscillatorBankIsExactForAHeldInput) {
  const int n = 2, N = 3;
  const double omega = 2.3, T = 1e-3;
  Gains g = bank_gains(n, N);
  RepetitiveController ctl(g, constant_reference(n, omega), every(T));
  const std::vector<double> q{0.4, -0.3}, qd{0, 0};
  const long J = 2500;
  const double* u = nullptr;
  for (long j = 0; j < J; ++j) u = ctl.update(q.data(), qd.data());
  // u was computed from the states at t = (J − 1)T; the states are now at JT
  for (int i = 0; i < n; ++i) {
    const double e = q[i] - 0.1, w = g.alpha * e;
    double mem = g.KI[i] * w * (J - 1) * T;
    for (int k = 0; k < N; ++k) {
      const double W = (k + 1) * omega, t = J * T, tm = (J - 1) * T;
      EXPECT_NEAR(ctl.z()[k * n + i], g.Q[k][i] * w * (1 - std::cos(W * t)) / (W * W), 1e-12);
      EXPECT_NEAR(ctl.zd()[k * n + i], g.Q[k][i] * w * std::sin(W * t) / W, 1e-12);
      mem += g.Q[k][i] * g.Q[k][i] * w * std::sin(W * tm) / W;
    }
    EXPECT_NEAR(ctl.z0()[i], w * J * T, 1e-12);
    EXPECT_NEAR(u[i], -g.Kp[i] * e - mem, 1e-10);
  }
  EXPECT_NEAR(ctl.time(), J * T, 1e-15);
}

// A second algorithm: the zero-order-hold discretisation by the matrix exponential of the
// augmented system [[A, B], [0, 0]]·T (Van Loan), applied to a random input sequence.
TEST(Controller, OscillatorBankMatchesTheMatrixExponential) {
  const int n = 1, N = 4;
  const double omega = 1.3, T = 2e-3;
  Gains g = bank_gains(n, N);
  Reference ref = constant_reference(n, omega);
  RepetitiveController ctl(g, ref, every(T));
  // state s = [z0, z_1, ż_1, ..., z_N, ż_N], input w2
  const int m = 1 + 2 * N;
  Eigen::MatrixXd aug = Eigen::MatrixXd::Zero(m + 1, m + 1);
  aug(0, m) = 1;
  for (int k = 0; k < N; ++k) {
    const double W = (k + 1) * omega;
    aug(1 + 2 * k, 2 + 2 * k) = 1;
    aug(2 + 2 * k, 1 + 2 * k) = -W * W;
    aug(2 + 2 * k, m) = g.Q[k][0];
  }
  const Eigen::MatrixXd Phi = (aug * T).exp();
  Eigen::VectorXd s = Eigen::VectorXd::Zero(m);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> U(-1, 1);
  double worst = 0;
  for (int j = 0; j < 400; ++j) {
    const double q = 0.1 + U(rng), qd = U(rng);
    const double w2 = qd + g.alpha * (q - 0.1);
    ctl.update(&q, &qd);
    s = Phi.topLeftCorner(m, m) * s + Phi.topRightCorner(m, 1) * w2;
    worst = std::max(worst, std::fabs(ctl.z0()[0] - s[0]));
    for (int k = 0; k < N; ++k) {
      worst = std::max(worst, std::fabs(ctl.z()[k] - s[1 + 2 * k]));
      worst = std::max(worst, std::fabs(ctl.zd()[k] - s[2 + 2 * k]));
    }
  }
  EXPECT_LT(worst, 1e-12);
}

// A measurement that is not finite, or a finite one whose torque overflows (1e308 · Kp), is
// refused with nullptr and leaves the controller exactly as it was: its next torque is the one a
// twin that never saw the bad sample gives.
TEST(Controller, RefusesNonFiniteMeasurementsAndOverflowUnchanged) {
  const int n = 2, N = 3;
  Gains g = bank_gains(n, N);
  RepetitiveController ctl(g, constant_reference(n, 2.3), every(1e-3)), twin(g, constant_reference(n, 2.3), every(1e-3));
  const std::vector<double> q0{0.12, 0.09}, qd0{0.3, -0.2}, q1{0.11, 0.1}, qd1{-0.1, 0.05};
  ctl.update(q0.data(), qd0.data());
  twin.update(q0.data(), qd0.data());
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  const std::vector<std::pair<std::vector<double>, std::vector<double>>> bad{
      {{nan, 0.1}, qd0}, {q0, {0.0, inf}}, {{-inf, 0.1}, qd0}, {{1e308, 0.1}, qd0}, {q0, {-1e308, 1e308}}};
  for (const auto& [q, qd] : bad) {
    EXPECT_EQ(ctl.update(q.data(), qd.data()), nullptr) << q[0] << " " << qd[1];
    EXPECT_EQ(ctl.samples(), 1);
    EXPECT_EQ(ctl.z0(), twin.z0());
    EXPECT_EQ(ctl.z(), twin.z());
    EXPECT_EQ(ctl.zd(), twin.zd());
  }
  const double* u = ctl.update(q1.data(), qd1.data());
  const double* v = twin.update(q1.data(), qd1.data());
  ASSERT_NE(u, nullptr);
  for (int i = 0; i < n; ++i) {
    EXPECT_EQ(u[i], v[i]);
    EXPECT_TRUE(std::isfinite(u[i]));
  }
  // the largest finite measurement that does not overflow is served: Kp 30 · 1e306 is finite
  const std::vector<double> big{1e306, 0.1};
  EXPECT_NE(ctl.update(big.data(), qd1.data()), nullptr);
}

TEST(Controller, ClampPidResetAndBadSampleTime) {
  const int n = 2;
  Gains g = bank_gains(n, 2);
  ControllerOptions o;
  o.torque_limits = {1.0, 100.0};
  RepetitiveController ctl(g, constant_reference(n, 1.0), o);
  const std::vector<double> q{0.5, 0.2}, qd{0.3, -0.1};
  const double* u = ctl.update(q.data(), qd.data());
  // at rest: u = −Kp e − Kd ė − kD1‖ė‖ė (11)
  const double nu = std::hypot(qd[0], qd[1]);
  const double raw1 = -30 * 0.1 - 4 * -0.1 - 0.5 * nu * -0.1;
  EXPECT_DOUBLE_EQ(u[0], -1.0);
  EXPECT_TRUE(ctl.clamped(0));
  EXPECT_NEAR(u[1], raw1, 1e-14);
  EXPECT_FALSE(ctl.clamped(1));
  ctl.reset(0.0);
  EXPECT_EQ(ctl.samples(), 0);
  EXPECT_EQ(ctl.z0()[0], 0.0);
  o.law = Law::PID;
  o.torque_limits.clear();
  RepetitiveController pid(g, constant_reference(n, 1.0), o);
  EXPECT_EQ(pid.oscillators(), 0);
  EXPECT_NEAR(pid.update(q.data(), qd.data())[0], -30 * 0.4 - 4 * 0.3, 1e-14);  // no kD1 term
  for (double bad : {0.0, -1e-3, std::nan(""), std::numeric_limits<double>::infinity()}) {
    o.sample_time = bad;
    EXPECT_THROW(RepetitiveController(g, constant_reference(n, 1.0), o), std::invalid_argument);
  }
}

struct PaperLoop {
  Case c = test::paper_case();
  CaseSimulation cs = case_simulation(c);
  SimulationResult run(double rate, double t_end) {
    SimulationOptions o = cs.options;
    o.control_rate = rate;
    o.t_end = t_end;
    o.rtol = 1e-9;
    o.atol = 1e-11;
    Scenario sc = scenario_state("moving", "moving", cs.loop.reference);
    return simulate(cs.loop, sc, o);
  }
};

// Zero-order hold is first order in T: the sampled loop converges to the continuous one with
// an error that halves with the sample time.
TEST(SampledData, ConvergesToTheContinuousLoopAtFirstOrder) {
  PaperLoop p;
  const double t_end = 2 * M_PI;  // one period
  SimulationResult cont = p.run(0, t_end);
  ASSERT_TRUE(cont.ok());
  std::vector<double> d;
  for (double rate : {8000.0, 16000.0, 32000.0}) {
    SimulationResult s = p.run(rate, t_end);
    ASSERT_TRUE(s.ok()) << rate << " " << s.message;
    EXPECT_EQ(s.control_samples, static_cast<long>(std::floor(t_end * rate)) + 1);  // t = 0, T, ..., < t_end
    d.push_back(max_position_difference(cont, s));
  }
  const double order1 = std::log2(d[0] / d[1]), order2 = std::log2(d[1] / d[2]);
  std::printf("max |q_sampled - q_continuous|: %.3e %.3e %.3e rad; orders %.3f %.3f\n", d[0], d[1], d[2], order1, order2);
  EXPECT_NEAR(order1, 1.0, 0.2) << d[0] << " " << d[1];
  EXPECT_NEAR(order2, 1.0, 0.2) << d[1] << " " << d[2];
  EXPECT_LT(d[2], 1e-4);
}

// The paper's gains at 1 kHz: Kd T / λmin(M) ≈ 7 on the path, the sampled velocity loop is
// unstable (measured: divergence within 6 ms); at 4 kHz (≈ 1.8) it holds.
TEST(SampledData, PaperGainsDivergeAt1kHzWithAClearStatus) {
  PaperLoop p;
  SimulationResult s = p.run(1000, 1.0);
  EXPECT_EQ(s.status, "diverged");
  EXPECT_LT(s.t_final, 0.01);
  EXPECT_NE(s.message.find("sampled at 1000 Hz"), std::string::npos) << s.message;
  EXPECT_NE(s.message.find(">= 2, the sampled velocity loop is unstable"), std::string::npos) << s.message;
  SimulationResult ok = p.run(4000, 2.0);
  EXPECT_TRUE(ok.ok()) << ok.message;
}

TEST(SampledData, VerifyAtTheRateFailsWhereTheContinuousLoopPasses) {
  Case c = test::paper_case();
  VerifyOptions vo;
  vo.check_agreement = false;
  vo.control_rate = 1000;
  VerifyReport r = verify(c, c.gains, vo);
  ASSERT_FALSE(r.scenarios.empty());
  EXPECT_EQ(r.scenarios.front().status, "diverged");
  EXPECT_FALSE(r.pass());
  EXPECT_EQ(r.timing, "sampled at 1000 Hz (zero-order hold)");
  vo.control_rate = 0;
  EXPECT_EQ(verify(c, c.gains, vo).timing, "continuous");
}

/// tune's γ end of the paper case (within the torque limits; passes at 1 kHz).
Gains paper_gamma_end_gains(const Case& c) {
  Gains g = c.gains;
  g.alpha = 0.994568;
  g.Kp.assign(3, 2803.7);
  g.Kd.assign(3, 119.462);
  g.kD1 = 16.0389;
  return g;
}

/// The damping's rate rk4_step takes, by a second algorithm: the eigenvalues of M(q0)⁻¹D0 from the
/// general (non-symmetric) eigensolver on the product, D0 = Kd + φ + kD1(‖v‖I + vvᵀ/‖v‖) at the
/// scenario's initial velocity error v (its Jacobian), against the path's (λM{Kd} + φ)/μ.
/// At the state (q, velocity error v).
double loop_damping_rate_at(const CaseSimulation& cs, const Gains& g, const double* q, const Eigen::VectorXd& v, double mu,
                            double phi) {
  const int n = cs.loop.plant_model.n;
  const double nrm = v.norm();
  Eigen::MatrixXd D = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < n; ++i) D(i, i) = g.Kd[i] + phi + g.kD1 * nrm;
  if (nrm > 0) D += (g.kD1 / nrm) * v * v.transpose();
  Data data(n);
  const std::vector<double>& Mq = mass_matrix(cs.loop.plant_model, data, q);
  const Eigen::MatrixXd M = Eigen::Map<const Eigen::MatrixXd>(Mq.data(), n, n);
  const Eigen::VectorXcd ev = Eigen::EigenSolver<Eigen::MatrixXd>(M.inverse() * D).eigenvalues();
  double top = 0;
  for (int i = 0; i < n; ++i) top = std::max(top, ev[i].real());
  return std::max(top, (*std::max_element(g.Kd.begin(), g.Kd.end()) + phi) / mu);
}

double loop_damping_rate(const CaseSimulation& cs, const Gains& g, const Scenario& sc, double mu, double phi) {
  const int n = cs.loop.plant_model.n;
  std::vector<double> q(n), vr(n);
  cs.loop.reference.eval(0.0, q.data(), vr.data(), static_cast<double*>(nullptr));
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) v[i] = sc.qd0[i] - vr[i];
  return loop_damping_rate_at(cs, g, sc.q0.data(), v, mu, phi);
}

TEST(SampledData, RK4CrossCheckStepsOverThePlantAloneWhenTheControllerIsSampled) {
  Case c = test::paper_case();
  const Gains g = paper_gamma_end_gains(c);
  CaseSimulation cs = case_simulation(c);
  const Scenario& sc = cs.scenarios.front();
  const double mu = min_inertia_along(cs.loop.plant_model, cs.loop.reference, 24);
  // continuous: the loop's rate ρ = max(λmax(M(q0)⁻¹D0), (λM{Kd} + Fv)/μ) + √(λM{Kp}/μ) + Nω
  const double rho = loop_damping_rate(cs, g, sc, mu, 5) + std::sqrt(2803.7 / mu) + g.N * c.reference.omega;
  EXPECT_NEAR(rk4_step(cs, g, sc), std::min(cs.rk4_dt, 1 / rho), 1e-15);
  EXPECT_LT(rk4_step(cs, g, sc), 2e-4);
  // sampled: the torque is held, RK4 integrates the plant, whose rate is the friction's Fv/μ (5/0.137)
  cs.options.control_rate = 1000;
  EXPECT_DOUBLE_EQ(rk4_step(cs, g, sc), std::min(cs.rk4_dt, mu / 5));
  cs.options.friction_smoothing = 1e-3;  // then Fc/ε adds 5000 1/s of slope
  EXPECT_NEAR(rk4_step(cs, g, sc), mu / (5 + 5 / 1e-3), 1e-15);
  // and the sampled verification's cross-check agrees at that step
  VerifyOptions vo;
  vo.control_rate = 1000;
  const VerifyReport r = verify(c, g, vo);
  ASSERT_FALSE(r.scenarios.empty());
  EXPECT_TRUE(r.scenarios.front().agreement_checked);
  // (the first reach, 2/ρ: it agrees, so there is no retry at 1/ρ)
  EXPECT_DOUBLE_EQ(r.scenarios.front().rk4_dt, std::min(case_simulation(c).rk4_dt, kRk4FirstReach * mu / 5));
  EXPECT_FALSE(r.scenarios.front().rk4_retried);
  EXPECT_LT(r.scenarios.front().integrator_difference, 1e-7);
  EXPECT_TRUE(r.pass());
}

// The cross-check's RK4 run is first taken at 2/ρ; when it disagrees with the reference it is run
// again at 1/ρ, and the verdict is read from that run. Here both steps are ρ's (the case's rk4_dt
// cap raised above them), and an agreement tolerance below what either step reaches forces the
// retry.
TEST(Verify, RetriesTheRk4CrossCheckAtTheConservativeStep) {
  Case c = test::paper_case();
  const Gains g = paper_gamma_end_gains(c);
  c.simulation["t_end"] = 6.3;
  c.simulation["verify"] = {{"rk4_dt", 0.01}};  // no cap below ρ's steps
  const CaseSimulation cs = case_simulation(c);
  const Scenario& sc = cs.scenarios.front();
  const double dt1 = rk4_step(cs, g, sc), dt2 = rk4_step(cs, g, sc, kRk4FirstReach);
  ASSERT_LT(dt2, cs.rk4_dt);  // so both reaches are set by ρ
  EXPECT_DOUBLE_EQ(dt2, kRk4FirstReach * dt1);
  VerifyOptions vo;
  vo.control_rate = 0;
  const VerifyReport first = verify(c, g, vo);
  const ScenarioVerdict& a = first.scenarios.front();
  ASSERT_TRUE(a.agreement_checked);
  EXPECT_FALSE(a.rk4_retried);
  EXPECT_DOUBLE_EQ(a.rk4_dt, dt2);
  EXPECT_GT(a.integrator_difference, 0);
  // a tolerance the 2/ρ run misses: retried at 1/ρ, whose RK4 is closer to the reference
  c.simulation["verify"] = {{"rk4_dt", 0.01}, {"agreement_tolerance", a.integrator_difference / 2}};
  const VerifyReport again = verify(c, g, vo);
  const ScenarioVerdict& b = again.scenarios.front();
  ASSERT_TRUE(b.agreement_checked);
  EXPECT_TRUE(b.rk4_retried);
  EXPECT_DOUBLE_EQ(b.rk4_dt, dt1);
  EXPECT_LT(b.integrator_difference, a.integrator_difference);  // RK4's error falls with its step
  EXPECT_TRUE(verify_json(again)["scenarios"][0]["rk4_retried"].get<bool>());
  EXPECT_NE(verify_text(again).find("retried at 1/rho"), std::string::npos);
}

// Smoothed Coulomb friction under the continuous controller: its tanh's slope Fc/ε (5000 N·m·s at
// ε = 1e-3 on the paper arm, five times its Kd) is part of the loop's rate. The RK4 step once left
// it out (and read kD1's Jacobian as kD1‖v‖, not 2kD1‖v‖): it stepped at the 1e-4 s cap, 1.8 times
// the friction's 2/ρ, and disagreed with the reference by 2.1e-5 rad against the 1e-5 tolerance, so
// the paper's gains failed verify on the cross-check alone.
TEST(Verify, SmoothedFrictionSetsTheRk4CrossChecksStep) {
  Case c = test::paper_case();
  c.simulation["t_end"] = 10;
  c.simulation["friction_smoothing"] = 1e-3;
  const CaseSimulation cs = case_simulation(c);
  const Scenario& sc = cs.scenarios.front();
  const double mu = min_inertia_along(cs.loop.plant_model, cs.loop.reference, 24);
  const Gains& g = c.gains;
  const double rho = loop_damping_rate(cs, g, sc, mu, 5 + 5 / 1e-3) + std::sqrt(g.Kp[0] / mu) + g.N * c.reference.omega;
  EXPECT_GT(loop_damping_rate(cs, g, sc, mu, 5 + 5 / 1e-3), (g.Kd[0] + 5 / 1e-3) / mu);  // kD1's part counts
  EXPECT_NEAR(rk4_step(cs, g, sc), 1 / rho, 1e-15);
  EXPECT_LT(kRk4FirstReach * rk4_step(cs, g, sc), 0.6e-4);  // below the 1e-4 s cap it stepped at
  VerifyOptions vo;
  vo.control_rate = 0;
  const VerifyReport r = verify(c, g, vo);
  ASSERT_EQ(r.scenarios.size(), 1u);
  const ScenarioVerdict& s = r.scenarios.front();
  ASSERT_TRUE(s.agreement_checked);
  EXPECT_NEAR(s.rk4_dt, kRk4FirstReach / rho, 1e-15);  // (the two eigensolvers differ in the last bits)
  EXPECT_LT(s.integrator_difference, 1e-6);
  EXPECT_TRUE(s.agreement_ok);
}

TEST(StepSchedule, StepsAndLookups) {
  StepSchedule s;
  EXPECT_DOUBLE_EQ(s.at(3.0, 1e-3), 1e-3);  // empty: the cap throughout
  EXPECT_DOUBLE_EQ(s.steps(2.0, 1e-3), 2000);
  s.t = {0.0, 1.0, 1.5};
  s.dt = {1e-3, 4e-3, 2e-3};
  EXPECT_DOUBLE_EQ(s.at(0.0, 1.0), 1e-3);
  EXPECT_DOUBLE_EQ(s.at(0.999, 1.0), 1e-3);
  EXPECT_DOUBLE_EQ(s.at(1.0, 1.0), 4e-3);
  EXPECT_DOUBLE_EQ(s.at(7.0, 1.0), 2e-3);
  EXPECT_DOUBLE_EQ(s.at(1.2, 3e-3), 3e-3);                  // capped
  EXPECT_NEAR(s.steps(2.0, 1.0), 1000 + 125 + 250, 1e-9);   // 1 s at 1 ms, 0.5 s at 4 ms, 0.5 s at 2 ms
  EXPECT_NEAR(s.steps(1.25, 1.0), 1000 + 62.5, 1e-9);       // cut at t_end
  EXPECT_NEAR(s.steps(2.0, 3e-3), 1000 + 500.0 / 3 + 250, 1e-9);
}

// An RK4 run steps by its schedule: the step count is the schedule's, the state agrees with RK4 at
// the schedule's smallest step, and a malformed schedule is refused.
TEST(StepSchedule, Rk4RunStepsByIt) {
  const CaseSimulation cs = case_simulation(test::paper_case());
  SimulationOptions o = cs.options;
  o.t_end = 2;
  o.integrator = Integrator::RK4;
  o.dt = 1e-3;
  o.friction = FrictionMode::Off;
  o.rk4_schedule.t = {0.0, 1.0};
  o.rk4_schedule.dt = {5e-5, 1e-4};
  const Scenario& sc = cs.scenarios.front();
  const SimulationResult a = simulate(cs.loop, sc, o);
  ASSERT_TRUE(a.ok()) << a.message;
  EXPECT_NEAR(static_cast<double>(a.steps), 20000 + 10000, 2);
  o.rk4_schedule = {};
  o.dt = 5e-5;
  const SimulationResult b = simulate(cs.loop, sc, o);
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b.steps, 40000);
  EXPECT_LT(max_position_difference(a, b), 1e-8);  // RK4's error at these steps is far below
  for (const auto& bad : {StepSchedule{{0.0, 1.0}, {1e-4}}, StepSchedule{{0.5}, {1e-4}}, StepSchedule{{0.0, 1.0, 0.5}, {1e-4, 1e-4, 1e-4}},
                          StepSchedule{{0.0}, {0.0}}}) {
    o.rk4_schedule = bad;
    EXPECT_THROW(simulate(cs.loop, sc, o), InputError);
  }
}

// verify's RK4 cross-check steps at 2/ρ(t) along the run (rk4_schedule): ρ at every metric sample
// of the run, here recomputed by the second algorithm (the general eigensolver on M(q)⁻¹D at the
// run's q and q̃̇), each window of kRk4ScheduleWindow samples stepping at the largest ρ over it and
// its neighbours, never below the start's step. On the Panda from rest the kD1 term is stiff at the
// start only: the schedule takes under 0.8 of the start's step count over the run. A run far from
// the truth (rtol 0.3) cannot shrink the steps below the start's.
TEST(Verify, Rk4ScheduleFollowsTheRunsOwnVelocityError) {
  // the Panda case in joint coordinates (S = I), its gains as joint-space numbers
  nlohmann::json doc = nlohmann::json::parse(read_file(test::data_path("cases/panda.json")));
  doc.erase("coordinates");
  doc.erase("bounds");
  const Case c = case_from_json(doc, "panda-joint.json", test::data_path("cases"));
  CaseSimulation cs = case_simulation(c);
  cs.options.control_rate = 0;
  const Gains& g = c.gains;
  const Scenario& sc = cs.scenarios.front();
  ASSERT_EQ(sc.name, "rest");
  SimulationOptions o = cs.options;
  o.peak_search = false;
  const SimulationResult run = simulate(cs.loop, sc, o);
  ASSERT_TRUE(run.ok()) << run.message;
  const StepSchedule s = rk4_schedule(cs, g, sc, run, kRk4FirstReach);
  ASSERT_EQ(s.t.size(), s.dt.size());
  ASSERT_GT(s.t.size(), 1u);
  EXPECT_EQ(s.t.front(), 0.0);
  const int n = cs.loop.plant_model.n;
  const double mu = min_inertia_along(cs.loop.plant_model, cs.loop.reference, 24);
  double phi = 0;
  for (int i = 0; i < n; ++i) phi = std::max(phi, cs.options.Fv[i]);  // exact Coulomb: a located event, not a rate
  const double stiff = std::sqrt(*std::max_element(g.Kp.begin(), g.Kp.end()) / mu) + g.N * c.reference.omega;
  std::vector<double> rho(run.t.size());
  Eigen::VectorXd e(n);
  for (std::size_t k = 0; k < run.t.size(); ++k) {
    for (int i = 0; i < n; ++i) e[i] = run.error_rate[k][i];
    rho[k] = loop_damping_rate_at(cs, g, run.q[k].data(), e, mu, phi) + stiff;
  }
  const std::size_t W = kRk4ScheduleWindow;
  const double start = rk4_step(cs, g, sc, kRk4FirstReach);
  for (std::size_t w0 = 0; w0 < run.t.size(); w0 += W) {
    const std::size_t lo = w0 >= W ? w0 - W : 0, hi = std::min(run.t.size(), w0 + 2 * W);
    const double expect =
        std::max(start, std::min(cs.rk4_dt, kRk4FirstReach / *std::max_element(rho.begin() + lo, rho.begin() + hi)));
    EXPECT_NEAR(s.at(w0 == 0 ? 0.0 : run.t[w0], cs.rk4_dt), expect, 1e-9 * expect) << "window at t = " << run.t[w0];
  }
  // the start's step at the start (its window holds the start's ρ); far fewer steps over the run
  EXPECT_NEAR(s.at(0.0, cs.rk4_dt), start, 1e-12 * start);
  const double t_end = cs.options.t_end;
  std::printf("Panda rest: RK4 %.0f steps by the schedule, %.0f at the start's %.3e s\n", s.steps(t_end, cs.rk4_dt),
              t_end / start, start);
  EXPECT_LT(s.steps(t_end, cs.rk4_dt), 0.8 * t_end / start);
  // a run far from the truth: its q̃̇ asks for far smaller steps, the floor holds them at the start's
  SimulationOptions loose = o;
  loose.rtol = 0.3;
  loose.atol = 1e-2;
  loose.t_end = 5;
  const SimulationResult wrong = simulate(cs.loop, sc, loose);
  const StepSchedule w = rk4_schedule(cs, g, sc, wrong, kRk4FirstReach);
  EXPECT_DOUBLE_EQ(*std::min_element(w.dt.begin(), w.dt.end()), start);
  // under a sampled controller RK4 integrates the plant alone: one step, rk4_step's
  cs.options.control_rate = 1000;
  const StepSchedule sampled = rk4_schedule(cs, g, sc, run, kRk4FirstReach);
  ASSERT_EQ(sampled.t.size(), 1u);
  EXPECT_DOUBLE_EQ(sampled.dt.front(), rk4_step(cs, g, sc, kRk4FirstReach));
}

}  // namespace
}  // namespace rcgain

namespace rcgain {
namespace {

// One joint turning about the vertical (no gravity), inertia I, friction off, no oscillators,
// kD1 ≈ 0: the loop is linear, I q̃̈ + Kd q̃̇ + Kp q̃ = w, and the map w → y1 = q̃̇ + αq̃ is
// G(s) = (s + α)/(I s² + Kd s + Kp). A sine's measured ratio tends to |G(iν)| (transients decay
// at Kd/2I = 5 1/s over a horizon of ≥ 6 s), and every ratio stays below the certificate's γ
// (kg = kM = kc1 = kc2 = 0: γ = (a2 + α² a1)/(a1 a2), a1 = Kd − αI, a2 = αKp).
TEST(L2Gain, MeasuredRatiosMatchTheTransferFunctionAndStayBelowGamma) {
  const std::string robot = test::private_temp("one_joint") + ".json";
  write_file_atomic(robot, R"({"schema_version": 1, "name": "one", "convention": "standard-dh", "gravity": [0, 0, -9.81],
    "joints": [{"name": "j", "type": "revolute", "dh": {"d": 0, "a": 0, "alpha": 0, "offset": 0},
      "link": {"mass": 0, "com": [0, 0, 0], "inertia": {"xx": 0.25, "yy": 0.25, "zz": 0.5, "xy": 0, "yz": 0, "xz": 0}}}]})");
  nlohmann::json doc = {{"robot", robot},
                        {"reference", {{"omega", 1.0}, {"a0", {0.2}}, {"harmonics", nlohmann::json::array()}}},
                        {"gains", {{"alpha", 2.0}, {"Kp", 50}, {"Kd", 5}, {"kD1", 1e-9}, {"KI", 0}, {"Q", 0}, {"N", 0}}},
                        {"simulation", {{"friction", {{"viscous", 0}, {"coulomb", 0}}}, {"rtol", 1e-9}, {"atol", 1e-11}}}};
  Case c = case_from_json(doc, "<one-joint>");
  const double I = 0.5, a = 2, Kp = 50, Kd = 5;
  const double a1 = Kd - a * I, a2 = a * Kp, gamma = (a2 + a * a * a1) / (a1 * a2);
  CertifyOptions co;
  co.bounds.tolerance = 1e-9;
  Certificate cert = certify(c, co);
  ASSERT_TRUE(cert.certified);
  EXPECT_NEAR(*cert.gamma, gamma, 1e-6 * gamma);
  CaseSimulation cs = case_simulation(c);
  L2MeasureOptions mo;
  mo.frequencies = {1.0, 5.0, 9.0, 10.0, 12.0, 30.0};
  mo.amplitude = 1.0;
  L2Measurement m = measure_l2_gain(cs, *cert.gamma, mo);
  ASSERT_EQ(m.experiments.size(), 8u);  // friction, six sines, step
  for (std::size_t k = 0; k < mo.frequencies.size(); ++k) {
    const double nu = mo.frequencies[k];
    const std::complex<double> s(0, nu);
    const double G = std::abs((s + a) / (I * s * s + Kd * s + Kp));
    const L2Experiment& e = m.experiments[1 + k];
    EXPECT_EQ(e.status, "completed");
    EXPECT_NEAR(e.ratio, G, 0.05 * G) << e.name;
    EXPECT_LT(e.ratio, gamma) << e.name;
    EXPECT_NEAR(e.residual_norm, 0.0, 1e-9);  // a constant reference needs no feedforward here
  }
  EXPECT_TRUE(m.ok());
  EXPECT_EQ(m.experiments.front().w_norm, 0.0);  // no friction: nothing drives the loop
  // a γ below the measured ratios is a failed certificate
  L2Measurement low = m;
  low.gamma = 0.5 * m.max_ratio();
  EXPECT_FALSE(low.ok());
  std::remove(robot.c_str());
}

// The paper's gains with the paper's (reported) constants, and verify failing when the measured
// ratio exceeds the γ it is held to.
TEST(L2Gain, PaperGainsMeasuredBelowTheReportedGammaAndVerifyFailsAboveIt) {
  Case c = test::paper_case();
  VerifyOptions vo;
  vo.check_agreement = false;
  vo.initial = "moving";
  vo.measure_l2 = true;
  vo.certificate = certify(c, test::reported());  // γ 0.040033
  VerifyReport r = verify(c, c.gains, vo);
  ASSERT_TRUE(r.l2);
  EXPECT_NEAR(r.l2->gamma, 0.040033, 1e-6);  // held to the certificate's γ
  EXPECT_TRUE(r.l2->ok());
  EXPECT_TRUE(r.pass());
  const double mr = r.l2->max_ratio();
  EXPECT_GT(mr, 1e-4);  // measured 1.7e-3: γ is about 23× the largest ratio
  EXPECT_LT(mr, r.l2->gamma / 10);
  vo.certificate->gamma = 0.5 * mr;
  VerifyReport bad = verify(c, c.gains, vo);
  EXPECT_FALSE(bad.l2->ok());
  EXPECT_FALSE(bad.pass());
}

}  // namespace
}  // namespace rcgain

namespace rcgain {
namespace {

// The paper's gains started on the trajectory: the lowest rate that passes sits just above the
// necessary ZOH condition rate > Kd/(2μ) (measured 3608 Hz against 3588 Hz).
TEST(SampledData, LowestPassingRateOfThePaperGainsSitsAtTheVelocityLoopLimit) {
  Case c = test::paper_case();
  VerifyOptions vo;
  vo.initial = "moving";
  LowestRate lr = lowest_passing_rate(c, c.gains, vo, 2000, 8000, 0.01);
  ASSERT_TRUE(lr.found);
  EXPECT_FALSE(lr.lo_passes);
  vo.control_rate = lr.pass_rate;
  vo.check_agreement = false;
  const VerifyReport at = verify(c, c.gains, vo);
  EXPECT_TRUE(at.pass());
  const double need = at.velocity_loop_min_rate;  // 982.98 / (2 μ)
  EXPECT_NEAR(need, 982.98 / (2 * at.path_min_inertia), 1e-9 * need);
  EXPECT_GE(lr.pass_rate, need);
  EXPECT_LE(lr.pass_rate, 1.02 * need);
  EXPECT_LT(lr.fail_rate, lr.pass_rate);
  EXPECT_GE(lr.fail_rate * 1.01, lr.pass_rate * (1 - 1e-12));  // bracket to 1 %
  EXPECT_NE(lr.fail_reason.find("diverged"), std::string::npos) << lr.fail_reason;
}

TEST(SampledData, CliVerifyAtARateAndTheLowestRate) {
  const std::filesystem::path dir = test::private_temp("verify_rate");
  std::filesystem::create_directories(dir);
  const std::string json = (dir / "v.json").string();
  test::CliRun r = test::rcgain_cli("verify " + test::data_path("cases/paper.json") +
                                        " --rate 1000 --no-agreement --no-l2 --json " + json, dir);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.out.find("controller sampled at 1000 Hz (zero-order hold)"), std::string::npos) << r.out;
  const nlohmann::json j = nlohmann::json::parse(read_file(json));
  EXPECT_EQ(j["timing"], "sampled at 1000 Hz (zero-order hold)");
  EXPECT_EQ(j["scenarios"][0]["status"], "diverged");
  for (const char* bad : {"--rate -1", "--rate nan", "--rate 2e6", "--lowest-rate --rate-range 9:3", "--initial sideways"}) {
    std::filesystem::remove(json);
    test::CliRun b = test::rcgain_cli("verify " + test::data_path("cases/paper.json") + " " + bad + " --json " + json, dir);
    EXPECT_EQ(b.code, 2) << bad;
    EXPECT_FALSE(std::filesystem::exists(json)) << bad;
    EXPECT_NE(b.err.find(std::string(bad).find("range") != std::string::npos ? "--rate-range"
                         : std::string(bad).find("initial") != std::string::npos ? "--initial"
                                                                                : "--rate"),
              std::string::npos)
        << bad << ": " << b.err;
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace rcgain

namespace rcgain {
namespace {

TEST(Controller, FromAGainSetFileAndItsBadInput) {
  const std::filesystem::path dir = test::private_temp("ctl_gainset");
  std::filesystem::create_directories(dir);
  const std::string gs = (dir / "g.json").string();
  const std::string case_file = test::data_path("cases/puma560.json");
  const Case c = load_case(case_file);
  nlohmann::json j = {{"case", case_file},
                      {"gains", gains_json(c.gains)},
                      {"certificate", {{"inputs", {{"sha256", c.sha256}}}, {"certified", true}, {"gamma", 0.1}}}};
  write_file_atomic(gs, j.dump());
  RepetitiveController ctl = controller_from_file(gs, 0, Law::Repetitive, true);
  EXPECT_DOUBLE_EQ(ctl.sample_time(), 1e-3);  // the case's control.rate
  EXPECT_EQ(ctl.oscillators(), c.gains.N);
  j["gains"].erase("Kd");
  write_file_atomic(gs, j.dump());
  try {
    controller_from_file(gs);
    ADD_FAILURE() << "a gain set without Kd was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), gs);
    EXPECT_EQ(e.pointer(), "/gains/Kd");
  }
  // a case with no rate and no sample time given
  try {
    controller_from_file(test::data_path("cases/paper.json"));
    ADD_FAILURE() << "no rate accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.pointer(), "/control/rate");
  }
  std::filesystem::remove_all(dir);
}

// The agreement check compares the run the verdict is read from (the case's integrator and
// tolerances) with the Dormand–Prince reference, not only RK4 with it: the difference equals one
// computed here from two independent simulate() calls, and a loose run fails the check although
// RK4 and Dormand–Prince still agree with each other.
// The Dormand–Prince reference is four orders tighter than the agreement it checks (at most
// 1e-9), and that is tight enough: on the paper case its q is within 1e-4 of the agreement
// tolerance of a run at 1e-12 (measured: 9e-13 rad over 50 s; here 10 s).
TEST(Verify, TheReferenceIsFourOrdersInsideTheAgreementTolerance) {
  EXPECT_DOUBLE_EQ(reference_rtol(1e-5), 1e-9);
  EXPECT_DOUBLE_EQ(reference_rtol(1e-3), 1e-9);
  EXPECT_DOUBLE_EQ(reference_rtol(1e-7), 1e-11);
  const Case c = test::paper_case();
  CaseSimulation cs = case_simulation(c);
  SimulationOptions o = cs.options;
  o.t_end = 10;
  o.peak_search = false;
  o.integrator = Integrator::Dopri5;
  o.rtol = reference_rtol(cs.agreement_tolerance);
  o.atol = 1e-2 * o.rtol;
  const SimulationResult ref = simulate(cs.loop, cs.scenarios.front(), o);
  o.rtol = 1e-12;
  o.atol = 1e-14;
  const SimulationResult tight = simulate(cs.loop, cs.scenarios.front(), o);
  ASSERT_TRUE(ref.ok() && tight.ok());
  const double d = max_position_difference(ref, tight);
  EXPECT_LT(d, 1e-4 * cs.agreement_tolerance);
  EXPECT_GT(d, 0.0);  // two different runs: a difference that is not measured would read 0
  EXPECT_LT(ref.steps, tight.steps);
}

TEST(Verify, TheVerdictsOwnRunIsComparedWithTheReference) {
  Case c = test::paper_case();
  VerifyOptions vo;
  vo.measure_l2 = false;
  const VerifyReport r = verify(c, c.gains, vo);
  ASSERT_EQ(r.scenarios.size(), 1u);
  const ScenarioVerdict& v = r.scenarios.front();
  ASSERT_TRUE(v.agreement_checked);
  CaseSimulation cs = case_simulation(c);
  SimulationOptions o = cs.options;
  o.controller = ControllerKind::RC;
  const SimulationResult run = simulate(cs.loop, cs.scenarios.front(), o);
  o.integrator = Integrator::Dopri5;
  o.rtol = reference_rtol(cs.agreement_tolerance);
  o.atol = 1e-2 * o.rtol;
  const SimulationResult ref = simulate(cs.loop, cs.scenarios.front(), o);
  ASSERT_TRUE(run.ok() && ref.ok());
  EXPECT_DOUBLE_EQ(v.run_difference, max_position_difference(run, ref));
  EXPECT_GT(v.run_difference, 1e-8);  // rosw at rtol 1e-6: measured 1.7e-7 rad
  EXPECT_LT(v.run_difference, 1e-6);
  EXPECT_TRUE(v.agreement_ok);  // (the paper's own gains fail on its torque limits, not here)
  EXPECT_NE(verify_text(r).find("this run vs Dormand-Prince: max difference"), std::string::npos);
  EXPECT_TRUE(verify_json(r)["scenarios"][0]["run_dopri5_max_difference"].is_number());

  c.simulation["rtol"] = 0.3;  // a run far from its reference
  c.simulation["atol"] = 1e-2;
  const VerifyReport loose = verify(c, c.gains, vo);
  const ScenarioVerdict& w = loose.scenarios.front();
  ASSERT_TRUE(w.agreement_checked);
  EXPECT_LT(w.integrator_difference, w.agreement_tolerance);  // RK4 and Dormand-Prince still agree
  EXPECT_GT(w.run_difference, w.agreement_tolerance);
  EXPECT_FALSE(w.agreement_ok);
  EXPECT_FALSE(w.simulation_pass());
  const std::string text = verify_text(loose);
  EXPECT_NE(text.find("this run vs Dormand-Prince"), std::string::npos);
  EXPECT_NE(text.find("NOT MET"), std::string::npos);
}

}  // namespace
}  // namespace rcgain
