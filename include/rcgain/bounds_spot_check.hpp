// Constants read from a file are spot-checked against the robot before anything rests on them.
// A bounds file is data a user can edit: a kM lowered by hand together with its `attained` is
// still a well-formed file, and a certificate computed from it would be a certificate for another
// robot. So each constant's quantity is evaluated where the file says it is attained (its at_q,
// at its payload mass) and at a fixed set of further postures, in double precision from the
// automatic-differentiation derivatives (derivatives.hpp) — not from the trigonometric polynomials
// the searches bound, so a wrong search is caught as well as a wrong file. The value at at_q must
// match `attained`, and no value may lie beyond the bound. A spot check can refuse a file; it
// cannot prove one (only the search does): a bound lowered where no checked posture reaches it
// passes, and says nothing about how the file was made.
#pragma once

#include <string>
#include <vector>

#include "rcgain/bounds.hpp"
#include "rcgain/derivatives.hpp"
#include "rcgain/model.hpp"

namespace rcgain {

/// The quantity constant `name` bounds (constant_definition) at posture q, in double precision:
/// kg, kM, kc1, kc2 in `form` (the paper's n^k·max|entry| or the Frobenius norm of the tensor), of
/// the model in `coords` (entries weighted by the product of s over their indices, M_x = S M S);
/// λmax of S M S for lambda_max_M and λmin for lambda_min_M.
double constant_quantity_at(const std::string& name, const Model& model, DynamicsDerivatives<double>& der,
                            const std::vector<double>& q, BoundForm form, const Coordinates& coords);

/// The postures the spot check visits besides each constant's at_q: q = 0 and
/// kSpotCheckPostures − 1 points of a Kronecker (golden-ratio) sequence over [−π, π]ⁿ, the same on
/// every call (a check that a user can reproduce).
constexpr int kSpotCheckPostures = 8;
std::vector<std::vector<double>> spot_check_postures(int n);

/// Refuses (InputError naming `file` and /constants/NAME) constants that the robot contradicts:
/// a value at at_q that differs from `attained` by more than 1e-6 relative (plus the constant's
/// absolute floor), or a value at any checked posture and payload-mass end above an upper bound
/// (below λm{M}'s lower bound) by more than the same. The tolerance is far above the rounding of
/// either evaluation (about 1e-13 relative) and far below any edit that matters.
void spot_check_bounds(const BoundsReport& bounds, const Robot& robot, const std::string& file);

}  // namespace rcgain
