// The simulator: the integrators against closed forms, energy conservation of the free robot,
// RK4 against Dormand–Prince on the paper case, the paper's claims as checks of the model, and
// divergence handling.
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>

#include <gtest/gtest.h>

#include "rcgain/dynamics.hpp"
#include "rcgain/ode.hpp"
#include "rcgain/rosenbrock.hpp"
#include "rcgain/case_simulation.hpp"
#include "rcgain/simulate.hpp"
#include "test_util.hpp"

namespace rcgain {
namespace {

// The simulator's sample store: rows read back as written, by index and as a range.
TEST(SampleTable, RowsReadBackAsWritten) {
  SampleTable t;
  EXPECT_TRUE(t.empty());
  EXPECT_EQ(t.size(), 0u);
  t.push_back(std::vector<double>{1, 2, 3});  // fixes the width
  const double row[3] = {4, 5, 6};
  t.push_back(row);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t.columns(), 3u);
  EXPECT_EQ(t[1][2], 6.0);
  EXPECT_EQ(t.front()[0], 1.0);
  EXPECT_EQ(t.back().size(), 3u);
  double sum = 0;
  for (const auto& r : t)
    for (double v : r) sum += v;
  EXPECT_EQ(sum, 21.0);
  EXPECT_EQ(t.nested(), (std::vector<std::vector<double>>{{1, 2, 3}, {4, 5, 6}}));
  SampleTable u(3);
  u.push_back(std::vector<double>{1, 2, 3});
  EXPECT_NE(t, u);
  u.push_back(row);
  EXPECT_EQ(t, u);
  EXPECT_THROW(u.push_back(std::vector<double>{1, 2}), std::invalid_argument);  // a row of the wrong width
  EXPECT_EQ(u.size(), 2u);
}

TEST(Ode, DormandPrinceAndDenseOutputOnTheHarmonicOscillator) {
  OdeRhs f = [](double, const double* x, double* d) {
    d[0] = x[1];
    d[1] = -x[0];
  };
  DormandPrince dp(f, 2, 1e-10, 1e-12);
  std::vector<double> x{1, 0}, dx(2), x1, f1;
  f(0, x.data(), dx.data());
  double t = 0, h = 1e-3, worst = 0, worst_dense = 0;
  while (t < 10) {
    double hn;
    h = std::min(h, 10 - t);
    if (!dp.try_step(t, x, dx, h, x1, f1, &hn)) {
      h = hn;
      continue;
    }
    for (double th : {0.25, 0.5, 0.75}) worst_dense = std::max(worst_dense, std::fabs(dp.dense(th, 0) - std::cos(t + th * h)));
    t += h;
    x = x1;
    dx = f1;
    h = hn;
    worst = std::max(worst, std::fabs(x[0] - std::cos(t)));
  }
  EXPECT_LT(worst, 1e-8);
  EXPECT_LT(worst_dense, 1e-8);
}

TEST(Ode, Rk4IsFourthOrder) {
  OdeRhs f = [](double, const double* x, double* d) {
    d[0] = x[1];
    d[1] = -x[0];
  };
  auto run = [&](double h) {
    std::vector<double> x{1, 0}, x1, k1, s;
    for (int k = 0; k < std::lround(2.0 / h); ++k) {
      rk4_step(f, k * h, x, h, x1, k1, s);
      x = x1;
    }
    return std::fabs(x[0] - std::cos(2.0));
  };
  double e1 = run(0.02), e2 = run(0.01);
  EXPECT_NEAR(e1 / e2, 16.0, 1.0);
}

/// Fixed steps of ROS34PW2 over [0, 2] on the pendulum x'' = −sin x with the given W; the error
/// at t = 2 against a tight Dormand–Prince solution.
double rosenbrock_error(const std::function<void(const double*, double*)>& jac, double h) {
  OdeRhs f = [](double, const double* x, double* d) {
    d[0] = x[1];
    d[1] = -std::sin(x[0]);
  };
  DormandPrince dp(f, 2, 1e-13, 1e-15);
  std::vector<double> x{1.2, 0}, dx(2), x1, f1;
  f(0, x.data(), dx.data());
  double t = 0, hh = 1e-3, hn;
  while (t < 2) {
    hh = std::min(hh, 2 - t);
    if (dp.try_step(t, x, dx, hh, x1, f1, &hn)) {
      t += hh;
      x = x1;
      dx = f1;
    }
    hh = hn;
  }
  const double exact = x[0];
  double W[4];
  WOperator w{[&](double, const double* p, const double*) { jac(p, W); },
              [&](double g, const double* b, double* out) {  // (I − gW)⁻¹ b, 2 × 2
                const double a = 1 - g * W[0], bb = -g * W[1], c = -g * W[2], d = 1 - g * W[3], det = a * d - bb * c;
                out[0] = (d * b[0] - bb * b[1]) / det;
                out[1] = (a * b[1] - c * b[0]) / det;
              },
              nullptr};
  RosenbrockW rw(f, w, 2, 1e10, 1e10);  // tolerances that accept every step
  x = {1.2, 0};
  f(0, x.data(), dx.data());
  const long steps = std::lround(2.0 / h);
  for (long k = 0; k < steps; ++k) {
    EXPECT_TRUE(rw.try_step(k * h, x, dx, h, x1, f1, &hn));
    x = x1;
    dx = f1;
  }
  return std::fabs(x[0] - exact);
}

TEST(Ode, RosenbrockWIsThirdOrderWhateverW) {
  // the exact Jacobian, a wrong constant matrix, and W = 0 (the method turns explicit)
  const std::vector<std::function<void(const double*, double*)>> jacobians = {
      [](const double* x, double* W) { W[0] = 0, W[1] = 1, W[2] = -std::cos(x[0]), W[3] = 0; },
      [](const double*, double* W) { W[0] = -0.3, W[1] = 2, W[2] = -5, W[3] = -1; },
      [](const double*, double* W) { W[0] = W[1] = W[2] = W[3] = 0; }};
  for (const auto& jac : jacobians) {
    const double e1 = rosenbrock_error(jac, 0.02), e2 = rosenbrock_error(jac, 0.01);
    std::printf("ROS34PW2 error ratio h = 0.02 → 0.01: %.3f\n", e1 / e2);
    EXPECT_GT(e1 / e2, 6.5) << e1 << " " << e2;  // 2³ = 8
    EXPECT_LT(e1 / e2, 10.0) << e1 << " " << e2;
  }
}

TEST(Ode, RosenbrockWTakesLongStepsOnAStiffProblem) {
  // Prothero–Robinson: x' = λ(x − sin t) + cos t, λ = −10⁶, x = sin t. An explicit method needs
  // h < 3.3e-6 here; the L-stable method's step follows the smooth solution.
  const double lambda = -1e6;
  OdeRhs f = [&](double t, const double* x, double* d) { d[0] = lambda * (x[0] - std::sin(t)) + std::cos(t); };
  WOperator w{[](double, const double*, const double*) {}, [&](double g, const double* b, double* out) { out[0] = b[0] / (1 - g * lambda); },
              nullptr};
  RosenbrockW rw(f, w, 1, 1e-6, 1e-8);
  std::vector<double> x{0}, dx(1), x1, f1;
  f(0, x.data(), dx.data());
  double t = 0, h = rw.initial_step(0, x, dx, 0.1), hn, worst = 0, worst_dense = 0;
  int steps = 0, tries = 0;
  while (t < 10 && tries < 100000) {
    ++tries;
    h = std::min(h, 10 - t);
    if (rw.try_step(t, x, dx, h, x1, f1, &hn)) {
      worst_dense = std::max(worst_dense, std::fabs(rw.dense(0.5, 0) - std::sin(t + 0.5 * h)));
      t += h;
      x = x1;
      dx = f1;
      ++steps;
      worst = std::max(worst, std::fabs(x[0] - std::sin(t)));
    }
    h = hn;
  }
  EXPECT_NEAR(t, 10.0, 1e-12);
  EXPECT_LT(steps, 2000);
  EXPECT_LT(worst, 1e-5);
  EXPECT_LT(worst_dense, 1e-5);
}

/// A PD loop tracking φ(t) = sin 3t, with a non-stiff nonlinearity that vanishes on the track:
///     q' = v,   v' = −Kp(q − φ) − Kd(v − φ') + φ'' + μ(v² − φ'²)    (exact solution q = φ),
/// by fixed steps h over [0, 2] with W the PD part (μ's term left out, as the simulator's W leaves
/// out C(q, q̇)q̇), with or without ∂f/∂t of W's linear part, Kp φ' + Kd φ'', given to the stepper:
/// the largest |q − φ| at the steps.
double tracking_error(double Kp, double Kd, double mu, double h, bool with_ft) {
  const auto phi = [](double t) { return std::sin(3 * t); };
  const auto d1 = [](double t) { return 3 * std::cos(3 * t); };
  const auto d2 = [](double t) { return -9 * std::sin(3 * t); };
  OdeRhs f = [&](double t, const double* x, double* d) {
    d[0] = x[1];
    d[1] = -Kp * (x[0] - phi(t)) - Kd * (x[1] - d1(t)) + d2(t) + mu * (x[1] * x[1] - d1(t) * d1(t));
  };
  double t_point = 0;
  WOperator w{[&](double t, const double*, const double*) { t_point = t; },
              [&](double g, const double* b, double* out) {  // (I − gW)⁻¹ b with W = [0 1; −Kp −Kd]
                const double det = 1 + g * Kd + g * g * Kp;
                out[0] = ((1 + g * Kd) * b[0] + g * b[1]) / det;
                out[1] = (b[1] - g * Kp * b[0]) / det;
              },
              nullptr};
  if (with_ft)
    w.time_derivative = [&](double* ft) {
      ft[0] = 0;
      ft[1] = Kp * d1(t_point) + Kd * d2(t_point);
      return true;
    };
  RosenbrockW rw(f, w, 2, 1e10, 1e10);  // every step accepted
  std::vector<double> x{0, 3}, dx(2), x1, f1;
  f(0, x.data(), dx.data());
  double hn, worst = 0;
  const long steps = std::lround(2.0 / h);
  for (long k = 0; k < steps; ++k) {
    EXPECT_TRUE(rw.try_step(k * h, x, dx, h, x1, f1, &hn));
    x = x1;
    dx = f1;
    worst = std::max(worst, std::fabs(x[0] - phi((k + 1) * h)));
  }
  return worst;
}

TEST(Ode, RosenbrockWWithTheTimeDerivativeKeepsItsOrderAndTheStiffAccuracy) {
  // Non-stiff gains: ∂f/∂t is W's column for t, so the order is 3 with it as without it.
  for (bool ft : {false, true}) {
    const double e1 = tracking_error(1, 1, 1, 0.02, ft), e2 = tracking_error(1, 1, 1, 0.01, ft);
    std::printf("Kp = Kd = 1, f_t %s: error ratio h = 0.02 -> 0.01: %.3f\n", ft ? "given" : "left out", e1 / e2);
    EXPECT_GT(e1 / e2, 6.5) << e1 << " " << e2;
    EXPECT_LT(e1 / e2, 10.0) << e1 << " " << e2;
  }
  // The paper's gains (Kd/M ≈ 10³ s⁻¹, hλ ≈ −10 at h = 0.01). On the linear loop (μ = 0) f_t cancels
  // from the result; with the nonlinearity, the stages' arguments, which the stiff loop otherwise
  // pulls off the track, are evaluated near it: without f_t the nonlinearity cost a factor of 250
  // in accuracy and an order (ratio 3.8 for halved steps).
  const double lin_without = tracking_error(1200, 983, 0, 0.01, false), lin_with = tracking_error(1200, 983, 0, 0.01, true);
  EXPECT_NEAR(lin_with, lin_without, 1e-6 * lin_without);  // to rounding (measured 1e-9 relative)
  const double without = tracking_error(1200, 983, 10, 0.01, false), with = tracking_error(1200, 983, 10, 0.01, true);
  std::printf("Kp = 1200, Kd = 983, mu = 10, h = 0.01: error %.3e without f_t, %.3e with it (linear loop: %.3e)\n",
              without, with, lin_with);
  EXPECT_LT(with, without / 100);    // measured 2.9e-7 against 6.2e-5
  EXPECT_LT(with, 1.5 * lin_with);   // measured 2.9e-7 against 2.5e-7
}

/// An undamped oscillator p'' = −Ω²p started at amplitude A, by ROS34PW2 with its exact W, from
/// t = 0 to 20: the accepted steps and the largest deviation of the energy amplitude from A. With
/// `amplitude` the error norm refers rtol to the amplitude √(v² + Ω²p²) (set_error_scale).
std::pair<int, double> oscillator_run(bool amplitude) {
  const double om = 12, A = 0.03;
  OdeRhs f = [&](double, const double* x, double* d) {
    d[0] = x[1];
    d[1] = -om * om * x[0];
  };
  WOperator w{[](double, const double*, const double*) {}, [&](double g, const double* b, double* out) {
                const double det = 1 + g * g * om * om;  // (I − gW)⁻¹ with W = [0 1; −Ω² 0]
                out[0] = (b[0] + g * b[1]) / det;
                out[1] = (b[1] - g * om * om * b[0]) / det;
              },
              nullptr};
  RosenbrockW rw(f, w, 2, 1e-6, 1e-8);
  if (amplitude)
    rw.set_error_scale([&](const double* x0, const double* x1, double* sc) {
      const double a = std::sqrt(std::max(x0[1] * x0[1] + om * om * x0[0] * x0[0], x1[1] * x1[1] + om * om * x1[0] * x1[0]));
      sc[0] = a / om;
      sc[1] = a;
    });
  std::vector<double> x{0, A}, dx(2), x1, f1;
  f(0, x.data(), dx.data());
  double t = 0, h = rw.initial_step(0, x, dx, 0.1), hn, worst = 0;
  int steps = 0;
  for (int tries = 0; t < 20 && tries < 1000000; ++tries) {
    h = std::min(h, 20 - t);
    if (rw.try_step(t, x, dx, h, x1, f1, &hn)) {
      t += h;
      x = x1;
      dx = f1;
      ++steps;
      worst = std::max(worst, std::fabs(std::sqrt(x[1] * x[1] + om * om * x[0] * x[0]) - A));
    }
    h = hn;
  }
  EXPECT_NEAR(t, 20.0, 1e-12);
  return {steps, worst};
}

TEST(Ode, RosenbrockWErrorScaleRefersRtolToTheOscillationsAmplitude) {
  // Per component, rtol refers to values that pass through zero twice a cycle, where the test
  // becomes atol alone; against the amplitude it is rtol throughout: fewer steps, the same control
  // of the error relative to the oscillation.
  const auto [plain_steps, plain_dev] = oscillator_run(false);
  const auto [amp_steps, amp_dev] = oscillator_run(true);
  std::printf("oscillator at 12 rad/s, amplitude 0.03: %d steps (per component) against %d (amplitude); amplitude error %.2e, %.2e\n",
              plain_steps, amp_steps, plain_dev, amp_dev);
  EXPECT_LT(amp_steps, 0.9 * plain_steps);  // measured 6380 against 7417
  EXPECT_LT(amp_dev, 1.5 * plain_dev);       // measured 1.13e-5 against 8.7e-6 (0.04 % of A over 38 cycles)
  EXPECT_LT(amp_dev, 1e-3 * 0.03);
}

/// A closed loop whose controller does nothing: the free robot.
ClosedLoop free_robot(const Robot& robot) {
  ClosedLoop L;
  L.controller_model = L.plant_model = build_model(robot);
  const int n = robot.dof();
  L.reference.omega = 1;
  L.reference.a0.assign(n, 0.0);
  L.gains.Kp.assign(n, 0.0);
  L.gains.Kd.assign(n, 0.0);
  L.gains.KI.assign(n, 0.0);
  L.torque_limits.assign(n, 1e300);
  return L;
}

class EnergyConservation : public ::testing::TestWithParam<std::string> {};

TEST_P(EnergyConservation, FreeMotionKeepsKineticEnergy) {
  Robot robot = load_robot(test::data_path(GetParam()));
  ClosedLoop L = free_robot(robot);
  const int n = robot.dof();
  std::mt19937 rng(9);
  Scenario s;
  s.q0 = test::random_vector(rng, n, -1, 1);
  s.qd0 = test::random_vector(rng, n, -1, 1);
  Data data(n);
  const double K0 = kinetic_energy(L.plant_model, data, s.q0.data(), s.qd0.data());
  for (Integrator ig : {Integrator::Dopri5, Integrator::RosenbrockW}) {
    SimulationOptions o;
    o.controller = ControllerKind::None;
    o.friction = FrictionMode::Off;
    o.gravity = false;
    o.integrator = ig;
    o.rtol = 1e-12;
    o.atol = 1e-14;
    o.t_end = 10;
    o.samples_per_period = 100;
    SimulationResult r = simulate(L, s, o);
    ASSERT_TRUE(r.ok()) << r.message;
    std::vector<double> q(r.final_state.begin(), r.final_state.begin() + n), qd(r.final_state.begin() + n, r.final_state.end());
    const double K1 = kinetic_energy(L.plant_model, data, q.data(), qd.data());
    EXPECT_NEAR(K1 / K0, 1.0, 1e-8) << integrator_name(ig);
    EXPECT_GT(std::fabs(q[n - 1] - s.q0[n - 1]), 0.1);  // it did move
  }
}

INSTANTIATE_TEST_SUITE_P(Robots, EnergyConservation, ::testing::Values("robots/puma560.json", "robots/paper-3dof.json"),
                         [](const auto& pinfo) { return pinfo.index == 0 ? std::string("puma560") : std::string("paper"); });

struct Paper {
  Case c = load_case(test::data_path("cases/paper.json"));
  CaseSimulation cs = case_simulation(c);
  SimulationResult run(ControllerKind k, FrictionMode f, int N = -1, Integrator ig = Integrator::Dopri5, double dt = 1e-4) {
    SimulationOptions o = cs.options;
    o.controller = k;
    o.friction = f;
    o.integrator = ig;
    o.dt = dt;
    return simulate(loop(N), cs.scenarios.front(), o);
  }
  /// The case's loop with N oscillators, each with the case's first Q (N < 0: the case's own bank).
  ClosedLoop loop(int N) const {
    ClosedLoop L = cs.loop;
    if (N >= 0) {
      L.gains.Q.assign(N, L.gains.Q.front());
      L.gains.N = N;
    }
    return L;
  }
  /// The case's options on Dormand–Prince at rtol 1e-11, atol 1e-13: what accuracy is measured against.
  SimulationOptions tight() const {
    SimulationOptions o = cs.options;
    o.integrator = Integrator::Dopri5;
    o.rtol = 1e-11;
    o.atol = 1e-13;
    return o;
  }
};

TEST(PaperCase, Rk4AndDormandPrinceAgree) {
  Paper p;
  SimulationOptions o = p.cs.options;
  o.integrator = Integrator::Dopri5;
  o.rtol = 1e-10;
  o.atol = 1e-12;
  SimulationResult a = simulate(p.cs.loop, p.cs.scenarios.front(), o);
  o.integrator = Integrator::RK4;
  o.dt = 5e-5;
  SimulationResult b = simulate(p.cs.loop, p.cs.scenarios.front(), o);
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_EQ(a.t.size(), b.t.size());
  EXPECT_LT(max_position_difference(a, b), 1e-6);
  EXPECT_NEAR(a.t_final, 50.0, 1e-9);
}

TEST(PaperCase, RosenbrockWAgreesWithTightDormandPrinceInAFifthOfTheSteps) {
  Paper p;
  SimulationResult ref = simulate(p.cs.loop, p.cs.scenarios.front(), p.tight());
  SimulationResult rw = p.run(ControllerKind::RC, FrictionMode::On, -1, Integrator::RosenbrockW);
  SimulationResult dp = p.run(ControllerKind::RC, FrictionMode::On, -1, Integrator::Dopri5);
  ASSERT_TRUE(ref.ok() && rw.ok() && dp.ok());
  ASSERT_EQ(ref.t.size(), rw.t.size());
  // measured 2.0e-7 at rtol 1e-6 (5.3e-7 before ∂f/∂t joined the stages; Dormand–Prince at rtol
  // 1e-6: 1.3e-9 since break-aways are located events)
  EXPECT_LT(max_position_difference(ref, rw), 4e-7);
  // measured 5997 against 103300 (10535 before ∂f/∂t and the bank's memory-relative scale, 18468
  // before the bank's free motion was taken exactly)
  EXPECT_LT(12 * rw.steps, dp.steps);
}

TEST(PaperCase, AnOscillatorsErrorIsMeasuredAgainstTheMemoryItMoves) {
  // Oscillators of harmonics the tracking error hardly contains have small amplitudes; measured
  // against them alone their errors set most of the steps (FreeBank::bank_scale), so the steps grew
  // with the bank (N = 3 → 24: 7201 → 15476, 2.15×) while q was no better for it (N = 3 missed
  // 1e-6 rad: 1.7e-6). Against the joint's largest memory term: 4849 → 7597 (1.57×), q within
  // 3.0e-7 and 1.3e-7 rad of Dormand–Prince at rtol 1e-11.
  Paper p;
  long steps[2];
  int at = 0;
  for (int N : {3, 24}) {
    SimulationResult rw = p.run(ControllerKind::RC, FrictionMode::On, N, Integrator::RosenbrockW);
    SimulationResult ref = simulate(p.loop(N), p.cs.scenarios.front(), p.tight());
    ASSERT_TRUE(rw.ok() && ref.ok());
    const double e = max_position_difference(rw, ref);
    std::printf("N = %d: %ld steps, %.2e rad\n", N, rw.steps, e);
    EXPECT_LT(e, 5e-7) << "N = " << N;
    steps[at++] = rw.steps;
  }
  EXPECT_LT(steps[1], 1.8 * steps[0]);
}

TEST(PaperCase, SmoothedFrictionCostsUnderTwiceTheExactSignAtTheSameAccuracy) {
  // The simulator's step-count target, in step attempts (each costs about the same; wall time is benchmarked):
  // tanh(q̇/ε) at ε = 1e-3 against the exact, event-driven sign, each against Dormand–Prince at
  // rtol 1e-11 on its own friction law, at the same accuracy: the smoothed run's rtol is halved
  // from the exact run's until its error is within 10 % of the exact run's (the steep tanh band
  // costs accuracy at a given rtol: 7.1e-7 against 2.0e-7 rad at rtol 1e-6). W takes the tanh's
  // slope where the step is predicted to end (add_friction_slope); at the step's start it had
  // needed 1.99× the attempts.
  Paper p;
  SimulationOptions o = p.cs.options;  // rosw, rtol 1e-6, atol 1e-8
  SimulationOptions tight = p.tight();
  SimulationResult exact = simulate(p.cs.loop, p.cs.scenarios.front(), o);
  SimulationResult exact_ref = simulate(p.cs.loop, p.cs.scenarios.front(), tight);
  o.friction_smoothing = tight.friction_smoothing = 1e-3;
  SimulationResult smooth_ref = simulate(p.cs.loop, p.cs.scenarios.front(), tight);
  ASSERT_TRUE(exact.ok() && exact_ref.ok() && smooth_ref.ok());
  const double e_exact = max_position_difference(exact, exact_ref);
  SimulationResult smooth;
  double e_smooth = 0;
  for (int halvings = 0; halvings < 4; ++halvings, o.rtol /= 2) {
    smooth = simulate(p.cs.loop, p.cs.scenarios.front(), o);
    ASSERT_TRUE(smooth.ok());
    e_smooth = max_position_difference(smooth, smooth_ref);
    if (e_smooth < 1.1 * e_exact) break;
  }
  const long a_exact = exact.steps + exact.rejected, a_smooth = smooth.steps + smooth.rejected;
  std::printf("exact sign: %ld attempts, %.2e rad; tanh, eps = 1e-3, rtol %.3g: %ld attempts, %.2e rad (%.2fx)\n",
              a_exact, e_exact, o.rtol, a_smooth, e_smooth, static_cast<double>(a_smooth) / a_exact);
  EXPECT_LT(e_exact, 1e-6);                 // measured 2.0e-7
  EXPECT_LT(e_smooth, 1.1 * e_exact);       // measured 1.3e-7 at rtol 2.5e-7
  EXPECT_LT(a_smooth, 1.75 * a_exact);      // measured 10118 against 6147 (1.65×)
  EXPECT_EQ(smooth.events, 0);              // no friction events under the smooth law
}

TEST(PaperCase, TheBanksFreeMotionIsExactAtAnyFrequencyAndBankSize) {
  // The Rosenbrock–W stepper takes the oscillators' free rotation in closed form and integrates
  // only their forced part. Here the bank is large (N = 30, up to 75 rad/s), the reference fast
  // (ω = 2.5 rad/s) and the oscillators start moving (amplitudes up to 0.05): q from the stepper
  // against Dormand–Prince at rtol 1e-11 on the same loop, and the peak torques.
  Paper p;
  ClosedLoop L = p.cs.loop;
  const int n = L.plant_model.n, N = 30;
  L.reference.omega = 2.5;
  L.gains.Q.assign(N, std::vector<double>(n, 4.0));
  L.gains.N = N;
  Scenario s = p.cs.scenarios.front();
  std::mt19937 rng(4);
  s.z0 = test::random_vector(rng, n, -0.01, 0.01);
  s.z = test::random_vector(rng, n * N, -0.01, 0.01);
  s.zd = test::random_vector(rng, n * N, -0.05, 0.05);
  SimulationOptions o = p.cs.options;
  o.t_end = 10;
  o.integrator = Integrator::Dopri5;
  o.rtol = 1e-11;
  o.atol = 1e-13;
  const SimulationResult ref = simulate(L, s, o);
  o.integrator = Integrator::RosenbrockW;
  o.rtol = 1e-6;
  o.atol = 1e-8;
  const SimulationResult rw = simulate(L, s, o);
  ASSERT_TRUE(ref.ok() && rw.ok()) << ref.message << rw.message;
  ASSERT_EQ(ref.t.size(), rw.t.size());
  const double dq = max_position_difference(ref, rw);
  double du = 0;  // the peak torques' largest relative difference
  for (int i = 0; i < n; ++i) du = std::max(du, std::fabs(rw.peak_torque[i] - ref.peak_torque[i]) / ref.peak_torque[i]);
  std::printf("N = 30, omega = 2.5: max |q - q_ref| = %.2e rad, peak torques within %.2e, in %ld steps\n", dq, du, rw.steps);
  EXPECT_LT(dq, 2e-6);
  // u = −Kp q̃ − Kd q̃̇ − ...: the torque's error is Kd (983 N·m·s) times q̇'s, whose tolerance
  // rtol refers to the reference's peak velocity (simulate.cpp, Stepper): 1e-6 · 983 · |q̇_d| is
  // about 1e-5 of the 150 N·m peak
  for (int i = 0; i < n; ++i) EXPECT_NEAR(rw.peak_torque[i], ref.peak_torque[i], 2e-5 * ref.peak_torque[i]) << i;
}

/// The paper's claims hold under either adaptive integrator.
class PaperClaims : public ::testing::TestWithParam<Integrator> {};

TEST_P(PaperClaims, ClaimsOfThePaperWithUncompensatedFriction) {
  Paper p;
  const Integrator ig = GetParam();
  SimulationResult rc = p.run(ControllerKind::RC, FrictionMode::On, -1, ig);
  SimulationResult pid = p.run(ControllerKind::PID, FrictionMode::On, -1, ig);
  SimulationResult ct = p.run(ControllerKind::CT, FrictionMode::On, -1, ig);
  SimulationResult ctc = p.run(ControllerKind::CT, FrictionMode::Compensated, -1, ig);
  for (auto* r : {&rc, &pid, &ct, &ctc}) ASSERT_TRUE(r->ok()) << r->message;
  // RC's final-period error at least 10× below PID's
  EXPECT_LT(10 * rc.final_period_max_error, pid.final_period_max_error)
      << rc.final_period_max_error << " vs " << pid.final_period_max_error;
  // PID does not converge to zero: its error levels off
  EXPECT_GT(pid.final_period_max_error, 0.5 * pid.periods[pid.periods.size() - 2].max_error);
  // RC beats computed torque when friction is not compensated
  EXPECT_LT(rc.final_period_max_error, ct.final_period_max_error);
  // computed torque with compensated friction converges fastest
  for (auto* r : {&rc, &pid, &ct}) EXPECT_GT(ctc.convergence_rate, r->convergence_rate);
  EXPECT_LT(ctc.final_period_max_error, 1e-6);
}

TEST_P(PaperClaims, ErrorFallsWithNAndTheRateHardlyChanges) {
  Paper p;
  std::map<int, SimulationResult> r;
  for (int N : {1, 2, 4, 8, 12}) r[N] = p.run(ControllerKind::RC, FrictionMode::On, N, GetParam());
  double prev = 1e9, rmin = 1e9, rmax = 0;
  for (auto& [N, s] : r) {
    ASSERT_TRUE(s.ok());
    EXPECT_LT(s.final_period_max_error, prev) << "N = " << N;
    prev = s.final_period_max_error;
    rmin = std::min(rmin, s.convergence_rate);
    rmax = std::max(rmax, s.convergence_rate);
  }
  EXPECT_LT(r[12].final_period_max_error, r[1].final_period_max_error / 5);
  EXPECT_GT(rmin, 0.0);
  EXPECT_LT(rmax / rmin, 1.5);  // measured: 0.160 … 0.222 1/s
}

INSTANTIATE_TEST_SUITE_P(Integrators, PaperClaims, ::testing::Values(Integrator::Dopri5, Integrator::RosenbrockW),
                         [](const auto& pinfo) { return std::string(integrator_name(pinfo.param)); });

TEST(PaperCase, FrictionEventsNeitherStallNorChatter) {
  Paper p;
  SimulationResult on = p.run(ControllerKind::RC, FrictionMode::On);
  SimulationResult off = p.run(ControllerKind::RC, FrictionMode::Off);
  EXPECT_GT(on.events, 50);                        // velocity reversals were crossed…
  EXPECT_LT(on.events, 400);                       // …once each, not chattered
  EXPECT_LT(on.steps + on.rejected, 1.5 * (off.steps + off.rejected));  // and cost no step-size collapse
}

TEST(PaperCase, AfterAFrictionEventTheStepRestartsNearTheJointsLastRestart) {
  // The step proposed before an event is one for smooth motion; the torque's jump starts a fast
  // transient. Started from it, 232 of the 255 first steps after an event were rejected and 664
  // steps in all (2.6 an event; with ∂f/∂t in the stages, 785 of 6667 attempts); each joint now
  // restarts from at most 1.25 times the first step accepted after its last event (measured: 150
  // rejected, 0.59 an event, of 6147 attempts), at the same accuracy
  // (PaperCase.RosenbrockWAgreesWithTightDormandPrinceInAFifthOfTheSteps).
  Paper p;
  SimulationResult r = p.run(ControllerKind::RC, FrictionMode::On, -1, Integrator::RosenbrockW);
  ASSERT_TRUE(r.ok()) << r.message;
  std::printf("%ld steps, %ld rejected, %ld events\n", r.steps, r.rejected, r.events);
  EXPECT_GT(r.events, 200);
  EXPECT_LT(r.rejected, 0.75 * r.events);
  SimulationResult pid = p.run(ControllerKind::PID, FrictionMode::On, -1, Integrator::RosenbrockW);
  ASSERT_TRUE(pid.ok()) << pid.message;
  std::printf("PID: %ld steps, %ld rejected, %ld events\n", pid.steps, pid.rejected, pid.events);
  EXPECT_LT(pid.rejected, 0.75 * pid.events);  // measured 139 for 255 events (868 without the restarts)
  // Under a sampled controller the steps end at the samples; a step cut short at one is not
  // remembered as a restart (it would hold the next restart of its joint to a sliver): measured
  // 61 steps beyond the 40000 samples, 112 when the cut steps were remembered.
  SimulationOptions o = p.cs.options;
  o.integrator = Integrator::RosenbrockW;
  o.control_rate = 4000;
  o.t_end = 10;
  SimulationResult s = simulate(p.cs.loop, p.cs.scenarios.front(), o);
  ASSERT_TRUE(s.ok()) << s.message;
  std::printf("sampled at 4 kHz: %ld steps for %ld samples, %ld rejected, %ld events\n", s.steps, s.control_samples,
              s.rejected, s.events);
  EXPECT_GT(s.events, 20);
  EXPECT_LT(s.steps - s.control_samples, 2 * s.events);
}

TEST(PaperCase, StuckJointsBreakAwayAtTheInstantTheirHoldReachesFc) {
  // A stuck joint is held exactly within a step and the step is cut where the holding torque
  // reaches ±Fc (a located event, like a velocity reversal): on every sample the friction torque
  // of a joint at rest stays within [−Fc, Fc], and the steps that used to be rejected at the kink
  // are gone (1432 rejected before the event was located, 576 after).
  Paper p;
  SimulationResult r = p.run(ControllerKind::RC, FrictionMode::On);
  ASSERT_TRUE(r.ok()) << r.message;
  const double Fc = 5;  // the case's Coulomb friction (viscous 5 too, times q̇ = 0 while stuck)
  int stuck = 0;
  double worst = 0;
  for (std::size_t s = 1; s < r.t.size(); ++s)
    for (int i = 0; i < 3; ++i)
      if (std::fabs(r.q[s][i] - r.q[s - 1][i]) < 1e-12) {  // at rest over a whole sample interval
        ++stuck;
        worst = std::max(worst, std::fabs(r.disturbance[s][i]));
      }
  EXPECT_GT(stuck, 10);                   // joints do stick in this run
  EXPECT_LE(worst, Fc * (1 + 1e-9));      // and are never held with more than Fc
  EXPECT_LT(r.rejected, 0.05 * r.steps);  // measured 576 of 18468 when break-aways were first located; 146 of 10535 now
  EXPECT_GT(r.events, 200);               // reversals and break-aways: 255
}

TEST(PaperCase, DivergentGainsEndWithAStatusNotNaN) {
  Paper p;
  p.cs.loop.gains.Kd.assign(3, -50.0);
  p.cs.loop.gains.kD1 = 0;
  SimulationResult r = simulate(p.cs.loop, p.cs.scenarios.front(), p.cs.options);
  EXPECT_EQ(r.status, "diverged") << r.message;
  EXPECT_LT(r.t_final, 50.0);
  for (const auto& row : r.q)
    for (double v : row) ASSERT_TRUE(std::isfinite(v));
  for (const auto& row : r.u)
    for (double v : row) ASSERT_TRUE(std::isfinite(v));
}

}  // namespace
}  // namespace rcgain
