// Certified gain sets (data/schema/gainset.schema.json): the gains, the certificate, the solver's
// summary and the verification, as rcgain tune writes them.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rcgain/case.hpp"
#include "rcgain/certificate.hpp"
#include "rcgain/gains.hpp"

namespace rcgain {

/// One input file of a gain set, compared with the SHA-256 the gain set recorded for it.
struct InputCheck {
  std::string role, file;          ///< "case", "robot", "reference"; the file as read now
  std::string recorded, actual;    ///< hex digests (recorded empty: the gain set has none for it)
  bool changed() const { return recorded != actual; }
};

/// A case with the gains to use: its own, or a gain set's.
struct CaseAndGains {
  Case c;
  Gains gains;
  bool from_gainset = false;
  std::vector<InputCheck> inputs;  ///< for a gain set: every input file, checked against its hash
  /// For a gain set: the γ its certificate recorded, and where its constants came from.
  std::optional<double> gamma;
  std::string gamma_constants;
  /// For a gain set: its "status" ("certified", or "failed" for tune's closest attempt) and the
  /// bounds file its certificate names ("" when computed at tune time). A record, never a verdict:
  /// verify and the controllers certify the gains again (recertify below).
  std::string recorded_status, recorded_bounds_file;
  std::string gainset_file;  ///< the gain set read ("" for a case)
  /// A gain set whose record says it is not a result: "status" other than "certified" (tune's
  /// closest attempt).
  bool records_failure() const { return from_gainset && recorded_status != "certified"; }
};

/// How to certify the gains of `cg` again: on the constants its certificate names (a gain set
/// tuned on the case's reported constants, on them), from the bounds file it names when that
/// file is still there (read, checked against the robot's SHA-256, the case's form and coordinates,
/// and spot-checked: bounds_spot_check.hpp), else from the case's own (case_certify_options).
CertifyOptions recertify_options(const CaseAndGains& cg);

/// The gains of `cg` certified again (recertify_options).
Certificate recertify(const CaseAndGains& cg);

/// Thrown when gains that are not certified would be run (a controller made from them) without
/// `allow_uncertified`: the file, and the first failing condition or the record that refuses them.
class UncertifiedGains : public std::runtime_error {
 public:
  explicit UncertifiedGains(const std::string& what) : std::runtime_error(what) {}
};

/// Throws UncertifiedGains (naming the gain set and /status) when `cg` records_failure();
/// `how_to_allow` says how the caller asks to run it anyway ("--allow-uncertified").
void refuse_recorded_failure(const CaseAndGains& cg, const std::string& how_to_allow);

/// Throws UncertifiedGains unless the gains of `cg` are certified now and, for a gain set, its
/// record says "certified" — or `allow_uncertified`.
void require_certified(const CaseAndGains& cg, bool allow_uncertified);

/// Reads a case file, or a gain set (which names its case in "case"). A gain set was certified
/// and verified against the files as they were: when the case, robot or reference file has
/// changed since (its SHA-256 differs from the one recorded), this throws InputError naming the
/// file and both hashes, unless `accept_changed_inputs` (then the checks say "changed").
CaseAndGains load_case_or_gainset(const std::string& path, bool accept_changed_inputs = false,
                                  const RobotReadOptions& robot_options = {});

/// Gains as JSON in the case's "gains" form.
nlohmann::json gains_json(const Gains& g);

}  // namespace rcgain
