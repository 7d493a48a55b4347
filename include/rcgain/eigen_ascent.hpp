// A local climb of the mass matrix's extreme eigenvalue: the attained side of the eigenvalue
// searches (bounds.hpp).
//
// A branch and bound closes when its upper bound is within tolerance of the best value attained.
// Box centres approach a maximiser only as fast as the boxes shrink, so on a 7-joint arm the best
// centre stayed 1.7 % under the true λmax{M} long after the upper bound was far tighter; a climb
// from each new best centre removes that part of the gap at the cost of a few hundred mass
// matrices.
#ifndef RCGAIN_EIGEN_ASCENT_HPP
#define RCGAIN_EIGEN_ASCENT_HPP

#include <vector>

#include "rcgain/dynamics.hpp"
#include "rcgain/model.hpp"

namespace rcgain {

/// The extreme eigenvalue of S M(q) S: λmax (top) or −λmin (so that both are maximised). `scale`:
/// S's diagonal (coordinates.hpp; empty: S = I).
double extreme_eigenvalue(const Model& model, DataTpl<double>& data, const std::vector<double>& q, bool top,
                          const std::vector<double>& scale = {});

/// Compass search from q for a local maximum of extreme_eigenvalue over joints 1..n−1 (M does not
/// depend on joint 0): steps of 1/16 rad along each joint, halved when no step improves, down to
/// 1e-8 rad. Moves q to the best point found (each joint wrapped to [−π, π]) and returns its value,
/// never less than the start's.
double climb_extreme_eigenvalue(const Model& model, DataTpl<double>& data, std::vector<double>& q, bool top,
                                const std::vector<double>& scale = {});

}  // namespace rcgain

#endif
