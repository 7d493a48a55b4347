// What tune reports (tune.hpp): the failure's diagnosis in words and the gain set as JSON, the
// edges of the tuning that the CLI, the Python module, pareto and the design page share.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "rcgain/certificate.hpp"
#include "rcgain/gainset.hpp"
#include "rcgain/tune.hpp"
#include "rcgain/verify.hpp"

namespace rcgain {

std::string failure_diagnosis(const TuneResult& r) {
  if (r.diagnosis.infeasible()) return r.diagnosis.text();
  std::string s = "  every necessary condition holds, so none of them is what failed";
  if (!r.have_attempt) return s + "; no gain set was tried\n";
  char head[200];
  std::snprintf(head, sizeof head, "; the closest attempt (alpha %.6g, lambda_min(Kp_x) %.6g, lambda_min(Kd_x) %.6g):\n",
                r.certificate.gains.alpha, r.certificate.gains.kp, r.certificate.gains.kd);
  s += head;
  if (!r.certificate.certified) s += "    - " + certification_check(r.certificate).failing + "\n";
  if (r.verification) {
    const std::string f = r.verification->simulation_failure();
    s += "    - in simulation: " + (f.empty() ? std::string("passes") : f) + "\n";
    if (r.verification->control_rate > 0 && r.verification->velocity_loop_min_rate > 0) {
      char buf[200];
      std::snprintf(buf, sizeof buf, "    - sampled at %.5g Hz: max Kd_x T / (2 mu_x) = %.3g (the velocity loop needs < 1)\n",
                    r.verification->control_rate, r.verification->velocity_loop_min_rate / r.verification->control_rate);
      s += buf;
    }
  }
  return s;
}

nlohmann::json gainset_json(const Case& c, const TuneResult& r) {
  nlohmann::json j;
  j["schema_version"] = 1;
  j["case"] = std::filesystem::absolute(c.file).lexically_normal().string();  // verify reads it from anywhere
  j["gains"] = gains_json(r.gains);
  j["certificate"] = certificate_json(c, r.certificate);
  j["solver"] = {{"name", r.solver.solver},
                 {"status", r.solver.status},
                 {"iterations", r.solver.iterations},
                 {"outer_iterations", r.outer_iterations},
                 {"seconds", r.solver.seconds}};
  nlohmann::json v = r.verification ? verify_json(*r.verification) : nlohmann::json::object();
  nlohmann::json lim = nlohmann::json::array();
  for (double l : r.torque_limits) lim.push_back(std::isfinite(l) ? nlohmann::json(l) : nlohmann::json(nullptr));
  v["torque_limits"] = lim;
  j["verification"] = v;
  j["seconds"] = r.seconds;
  // a failed run writes its closest attempt so a user can see it, marked as such
  j["status"] = r.success ? "certified" : "failed";
  if (!r.success) j["message"] = r.message;
  j["diagnosis"] = r.diagnosis.json();
  j["gain_limits"] = r.gain_caps;
  j["at_box"] = r.at_box;
  j["alpha_floors"] = r.alpha_floors;  // lower ends on alpha tried after the tracking criterion was missed
  return j;
}

}  // namespace rcgain
