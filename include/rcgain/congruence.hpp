// Rounding-aware congruences VᵀXV in double precision, for enclosures that stay sound.
//
// With u = 2⁻⁵³ and g = (4n + 8)u (n = V.rows()): a product Vᵀ(XV) computed in any order (Eigen's
// blocked kernels included, with or without fused multiply-adds) has every entry within γ_{2n+1}
// (|V|ᵀ|X||V|)_kl of the exact one (an inner and an outer sum of n terms); γ_{2n+1} ≤ g/2 for the
// n ≤ 64 these are used at. A sum of nonnegative terms is computed within the same relative
// error. Both functions return upper bounds after these errors (and gradual underflow), so that
// the n⁴ interval products of an entrywise interval congruence become three double products.
#pragma once

#include <Eigen/Core>

namespace rcgain {

/// Entrywise upper bounds of |V|ᵀ P |V| for P ≥ 0 entrywise (P may be any m × m, V m × k).
Eigen::MatrixXd abs_congruence_upper(const Eigen::MatrixXd& V, const Eigen::MatrixXd& P);

/// An enclosure of VᵀXV over every X with |X − mid| ≤ rad entrywise: each entry lies in
/// [centre − half, centre + half] (computed outward by the caller or with `lower`/`upper`).
struct CongruenceEnclosure {
  Eigen::MatrixXd centre;  ///< fl(Vᵀ mid V)
  Eigen::MatrixXd half;    ///< ≥ (|V|ᵀ rad |V|) + the rounding of `centre`
  double lower(int k, int l) const;
  double upper(int k, int l) const;
};
CongruenceEnclosure congruence_enclosure(const Eigen::MatrixXd& V, const Eigen::MatrixXd& mid, const Eigen::MatrixXd& rad);

}  // namespace rcgain
