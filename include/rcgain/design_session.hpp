// The design loop behind `rcgain serve`: one case, its certified constants computed once, and
// requests in JSON answered in JSON — the γ map at a λm{Kp} and kD1 (the paper's Fig. 1), the
// certificate of a gain choice (38)–(40) and (52)–(53), its simulation, the Pareto front
// (pareto.hpp, computed in the background), and writing a chosen gain set as tune writes it.
// Requests are validated like any other input: InputError naming the request and the JSON
// pointer of the bad field. Every method may be called from several threads at once.
#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "rcgain/case.hpp"
#include "rcgain/pareto.hpp"
#include "rcgain/tune.hpp"

namespace rcgain {

struct DesignSessionOptions {
  TuneOptions tune;              ///< constants source, bounds, margins
  std::string out_dir = "out";   ///< where save() writes (the page cannot name another place)
  std::string pareto_file;       ///< a front written by rcgain pareto to show instead of computing one
  bool compute_pareto = true;    ///< without pareto_file: compute the front in the background
  ParetoOptions pareto;          ///< for that computation
  double sim_max_seconds = 5;    ///< wall-clock budget of one simulate() request
};

/// A valid request the session cannot carry out as things stand on the machine: save() when out_dir
/// has become a file or cannot be written. `rcgain serve` answers it 409, not as a bad field (400)
/// nor as a fault of the server (500).
struct DesignStateError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class DesignSession {
 public:
  DesignSession(Case c, DesignSessionOptions options);
  ~DesignSession();  ///< cancels a front still being computed and waits for it
  DesignSession(const DesignSession&) = delete;
  DesignSession& operator=(const DesignSession&) = delete;

  /// The case: joints, torque limits, its gains, the constants, c1, c2, the gain box (with the
  /// control rate's caps), the margins, kc1 (kD1 ≥ α·kc1 is (38)).
  nlohmann::json info() const;
  /// {"kp", "kD1", "alpha": [lo, hi], "kd": [lo, hi], "n"?}: γ on an n×n grid (null where not
  /// certified), (40)'s boundary λm{Kd} = R40(α, λm{Kp}) along α, (38)'s α = kD1/kc1, whether (39)
  /// holds at kp, and contour levels.
  nlohmann::json contour(const nlohmann::json& request) const;
  /// {"alpha", "kp", "kd", "kD1"}: the certificate (certificate_json) with each condition's ratio.
  nlohmann::json certify(const nlohmann::json& request) const;
  /// The same gains simulated on every scenario of the case (its friction and control rate):
  /// metrics per scenario, and the first scenario's |q̃_i|(t) and u_i(t) (at most 1500 samples).
  nlohmann::json simulate(const nlohmann::json& request) const;
  /// {"alpha", "kp", "kd", "kD1", "name"?}: certifies and verifies the gains as tune does (all
  /// scenarios, the RK4 agreement run, the L2 gain measured against γ) and, only when certified
  /// and verified, writes out_dir/NAME.json (default "design_gains"; [A-Za-z0-9_-], at most 64)
  /// atomically; returns {"status", "path"?, "message", "gain_set"}. Throws DesignStateError when
  /// the file cannot be written there.
  nlohmann::json save(const nlohmann::json& request) const;
  /// {"status": "off" | "running" | "ready" | "failed", "message", "points": [...]}.
  nlohmann::json pareto() const;

  /// The JSON API as `rcgain serve` answers it: `route` is "info" or "pareto" (GET; `body`
  /// ignored) or "contour", "certify", "simulate", "save" (POST; `body` the request's JSON text).
  /// Returns the status and the JSON reply: 200 with the method's result; 400 with {"error"} for
  /// a body that is not JSON or a bad field (the JSON pointer named); 409 for DesignStateError; 404
  /// for another route; 500 only for a fault of rcgain's own. Never throws.
  struct Reply {
    int status = 200;
    std::string json;
  };
  Reply answer(const std::string& route, const std::string& body) const;
  /// The routes answer() serves: GET and POST.
  static const std::vector<std::string>& get_routes();
  static const std::vector<std::string>& post_routes();

 private:
  Gains gains_of(const nlohmann::json& request, const std::string& where, bool allow_name) const;

  Case case_;
  DesignSessionOptions options_;
  TuneSetup setup_;
  mutable std::mutex mutex_;  // guards the front's state below
  std::string pareto_status_ = "off", pareto_message_;
  nlohmann::json pareto_points_ = nlohmann::json::array();
  std::atomic<bool> cancel_{false};
  std::thread worker_;
};

}  // namespace rcgain
