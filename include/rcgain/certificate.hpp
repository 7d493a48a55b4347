// The stability certificate of a gain set (docs/method.md): c1, c2 from the bound constants and the
// reference (18), conditions (38)–(40) with margins (and the positive definiteness of (52) they imply), and the L2 gain γ, δ of (52)–(53).
// Every comparison is made in interval arithmetic: a condition holds only when it holds for the
// rounded-outward values, and γ is an upper bound.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rcgain/bounds.hpp"
#include "rcgain/case.hpp"
#include "rcgain/l2_gain.hpp"
#include "rcgain/reference.hpp"

namespace rcgain {

enum class ConstantsSource { Certified, Reported };

/// One constant as the certificate uses it.
struct UsedConstant {
  std::string name;
  double value = 0;       ///< the value used (an upper bound)
  std::string source;     ///< "certified" (branch and bound), "reported" (the case), "derived" (from others)
  std::optional<BoundConstant> bound;  ///< the search result when certified
};

struct Condition {
  std::string id;         ///< "38", "39", "40"; "52pd": (52) positive definite, implied by (39)–(40)
  std::string statement;  ///< the inequality in words
  double lhs = 0, rhs = 0;
  bool holds = false;
  double margin() const { return lhs - rhs; }
  double ratio() const { return lhs / rhs; }
};

struct Certificate {
  ConstantsSource source = ConstantsSource::Certified;
  std::vector<UsedConstant> constants;  ///< kg, kM, kc1, kc2, lambda_max_M, c1, c2
  SupNorm qd_dot, qd_ddot;
  GainScalars gains;
  std::vector<Condition> conditions;    ///< 38, 39, 40, 52pd
  bool certified = false;
  std::string failing;                  ///< first failing condition, when not certified
  std::optional<double> gamma, delta;
  std::array<double, 3> gamma_gradient{0, 0, 0};
  std::string bounds_file;  ///< the `--bounds` file the certified constants came from ("" computed here)
  /// The coordinates x = S⁻¹q the certificate is in: constants of S M S, norms of S⁻¹q_d, gains
  /// λm{S Kp S}, λm{S Kd S} (coordinates.hpp).
  Coordinates coordinates;

  /// Every certified constant met its tolerance (sound either way: an incomplete one is only looser).
  bool bounds_complete() const;
  /// Names of the certified constants that stopped before their tolerance.
  std::vector<std::string> incomplete_bounds() const;

  /// The form of the certified constants kg, kM, kc1, kc2 (none for reported constants).
  std::optional<BoundForm> form() const;
  double value(const std::string& name) const;
  const Condition& condition(const std::string& id) const;
  DesignScalars design() const;
};

struct CertifyOptions {
  ConstantsSource source = ConstantsSource::Certified;
  BoundsOptions bounds;  ///< for the bounds computed here (no `given_bounds`); its form is `form`'s
  /// The form of kg, kM, kc1, kc2 (bounds.hpp); unset: the case's "bounds_form". Given bounds must
  /// be in it.
  std::optional<BoundForm> form;
  /// Certified constants computed before (`rcgain bounds --json`, read by load_bounds_file, which
  /// checks the robot's SHA-256); used instead of a new search. `bounds_file` names it in reports.
  std::optional<BoundsReport> given_bounds;
  std::string bounds_file;
};

/// Options that take the case's own certified constants (Case::bounds, its "bounds" file) when it
/// names them, else a search with BoundsOptions' defaults.
CertifyOptions case_certify_options(const Case& c);

/// The constants for a case: certified by branch and bound, or as the case reports them (with c1,
/// c2 derived from reported kg, kM, kc1, kc2 and the certified reference norms when not reported).
std::vector<UsedConstant> design_constants(const Case& c, const CertifyOptions& options, SupNorm* qd_dot = nullptr,
                                           SupNorm* qd_ddot = nullptr);

/// Checks the conditions and evaluates γ for gains against given constants.
Certificate certify_gains(std::vector<UsedConstant> constants, const GainScalars& gains, ConstantsSource source);

/// The whole certificate of a case's gains.
Certificate certify(const Case& c, const CertifyOptions& options);

/// Scalars α, λm{Kp_x}, λm{Kd_x}, kD1 of a gain set in its coordinates (λm{S Kp S} rounded down;
/// with S = I the joint-space λm{Kp}, λm{Kd}).
GainScalars gain_scalars(const Gains& g);

/// Bounds fit a certificate when they hold `form` and were computed for `coordinates`' S;
/// otherwise InputError naming `file` and the field (/form, /coordinates).
void check_bounds_fit(const BoundsReport& b, BoundForm form, const Coordinates& coordinates, const std::string& file);

/// The certificate as JSON (data/schema/certificate.schema.json).
nlohmann::json certificate_json(const Case& c, const Certificate& cert);

/// A readable certificate.
std::string certificate_text(const Case& c, const Certificate& cert);

}  // namespace rcgain
