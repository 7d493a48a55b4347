// The joint count as a compile-time constant, for the short per-joint loops of the simulator and
// the controller: with a run-time bound of a few joints these loops were mostly loop overhead, and
// a gathered out[joint] += term chained every n-th update through a store and a load.
#pragma once

#include <type_traits>

namespace rcgain {

/// f(std::integral_constant<int, n>) for 1 ≤ n ≤ 8 (the arms the per-joint loops are instantiated
/// for), else f(std::integral_constant<int, 0>) (n known only at run time): one dispatch for every
/// instantiated loop. Every branch returns f's result.
template <class F>
decltype(auto) with_joint_count(int n, F&& f) {
  switch (n) {
    case 1: return f(std::integral_constant<int, 1>{});
    case 2: return f(std::integral_constant<int, 2>{});
    case 3: return f(std::integral_constant<int, 3>{});
    case 4: return f(std::integral_constant<int, 4>{});
    case 5: return f(std::integral_constant<int, 5>{});
    case 6: return f(std::integral_constant<int, 6>{});
    case 7: return f(std::integral_constant<int, 7>{});
    case 8: return f(std::integral_constant<int, 8>{});
    default: return f(std::integral_constant<int, 0>{});
  }
}

}  // namespace rcgain
