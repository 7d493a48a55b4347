// Embedding rcgain's controller the way a robot's 1 kHz control loop runs it.
//
//   embed_controller GAINSET_OR_CASE [seconds]
//
// Builds the RepetitiveController from a gain set written by `rcgain tune` (or a case's own
// gains) at the case's control rate (1 kHz when the case names none), then runs the loop a real
// controller runs: read q, q̇; u = controller.update(q, q̇); hold u for one sample. The "robot"
// here is rcgain's rigid-body model integrated with RK4 substeps (no friction); on hardware the
// three marked lines are the robot's interface. Prints the tracking error once per period.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <vector>

#include "rcgain/case.hpp"
#include "rcgain/controller.hpp"
#include "rcgain/forward_dynamics.hpp"
#include "rcgain/gainset.hpp"
#include "rcgain/model.hpp"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: embed_controller GAINSET_OR_CASE [seconds]\n");
    return 2;
  }
  try {
    const rcgain::CaseAndGains cg = rcgain::load_case_or_gainset(argv[1]);
    const double rate = cg.c.control_rate > 0 ? cg.c.control_rate : 1000.0;
    const double seconds = argc > 2 ? std::atof(argv[2]) : 3 * cg.c.reference.period();
    rcgain::ControllerOptions co;
    co.sample_time = 1 / rate;
    for (const auto& j : cg.c.robot.joints) co.torque_limits.push_back(j.torque_limit ? *j.torque_limit : 1e300);
    rcgain::RepetitiveController controller(cg.gains, cg.c.reference, co);  // allocates here, never in update()

    const rcgain::Model plant = rcgain::build_model(cg.c.robot);
    rcgain::ForwardDynamicsWorkspace ws(plant.n);
    const int n = plant.n;
    std::vector<double> q(n), qd(n, 0.0), qdd(n), qr(n), x(2 * n), y(2 * n), a(2 * n), b(2 * n), c(2 * n), d(2 * n);
    cg.c.reference.eval(0.0, q.data(), static_cast<double*>(nullptr), static_cast<double*>(nullptr));  // start at rest on q_d(0)
    auto plant_rate = [&](const double* state, const double* u, double* out) {
      forward_dynamics(plant, ws, state, state + n, u, qdd.data());
      for (int i = 0; i < n; ++i) {
        out[i] = state[n + i];
        out[n + i] = qdd[i];
      }
    };
    const int substeps = 4;
    const double h = co.sample_time / substeps;
    const long per_period = std::lround(cg.c.reference.period() * rate);
    const long samples = std::lround(seconds * rate);
    double period_max = 0;
    std::printf("controller at %g Hz, %d joints, %d oscillators\n", rate, n, controller.oscillators());
    for (long j = 0; j < samples; ++j) {
      const double t = controller.time();
      cg.c.reference.eval(t, qr.data(), static_cast<double*>(nullptr), static_cast<double*>(nullptr));
      double e2 = 0;
      for (int i = 0; i < n; ++i) e2 += (q[i] - qr[i]) * (q[i] - qr[i]);
      period_max = std::max(period_max, std::sqrt(e2));
      const double* u = controller.update(q.data(), qd.data());  // robot: read q, q̇ -> controller
      if (u == nullptr) {  // a measurement that is not finite: the controller refused it unchanged
        std::fprintf(stderr, "non-finite measurement at t = %g s; stopping\n", t);
        return 1;
      }
      // robot: apply u and hold it for one sample (here RK4 substeps of the model)
      for (int s = 0; s < substeps; ++s) {
        for (int i = 0; i < n; ++i) {
          x[i] = q[i];
          x[n + i] = qd[i];
        }
        plant_rate(x.data(), u, a.data());
        for (int i = 0; i < 2 * n; ++i) y[i] = x[i] + 0.5 * h * a[i];
        plant_rate(y.data(), u, b.data());
        for (int i = 0; i < 2 * n; ++i) y[i] = x[i] + 0.5 * h * b[i];
        plant_rate(y.data(), u, c.data());
        for (int i = 0; i < 2 * n; ++i) y[i] = x[i] + h * c[i];
        plant_rate(y.data(), u, d.data());
        for (int i = 0; i < n; ++i) {
          q[i] = x[i] + h / 6 * (a[i] + 2 * b[i] + 2 * c[i] + d[i]);
          qd[i] = x[n + i] + h / 6 * (a[n + i] + 2 * b[n + i] + 2 * c[n + i] + d[n + i]);
        }
      }
      if (!std::isfinite(q[0]) || std::fabs(q[0]) > 1e6) {
        std::printf("diverged at t = %.4f s\n", t);
        return 1;
      }
      if ((j + 1) % per_period == 0) {
        std::printf("period %ld: max |q - q_d| = %.4e rad\n", (j + 1) / per_period, period_max);
        period_max = 0;
      }
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "embed_controller: %s\n", e.what());
    return 2;
  }
}
