#include "rcgain/gains_json.hpp"
#include "rcgain/gains.hpp"

#include "rcgain/coordinates_json.hpp"

namespace rcgain {

std::vector<double> parse_diagonal(const Field& f, int n) {
  if (f.is_number()) return std::vector<double>(n, f.number());
  std::vector<double> v = f.numbers();
  if (static_cast<int>(v.size()) != n)
    f.fail("must be a number (times the identity) or " + std::to_string(n) + " diagonal values, got " +
           std::to_string(v.size()));
  return v;
}

Gains parse_gains(const Field& f, int n) {
  f.allow_only({"alpha", "Kp", "Kd", "kD1", "KI", "Q", "N", "description", "coordinates", "scaled", "frame"});
  if (auto fr = f.find("frame"); fr && fr->string() != "x" && fr->string() != "joint")
    fr->fail("must be \"joint\" (the default: joint-space gains) or \"x\" (gains in the case's coordinates)");
  Gains g;
  g.alpha = f.at("alpha").positive();
  g.Kp = parse_diagonal(f.at("Kp"), n);
  g.Kd = parse_diagonal(f.at("Kd"), n);
  // (11): Kp and Kd are positive definite diagonal matrices
  for (const char* k : {"Kp", "Kd"})
    for (double x : k[1] == 'p' ? g.Kp : g.Kd)
      if (!(x > 0)) f.at(k).fail(std::string(k) + " must be positive definite: every diagonal entry > 0");
  g.kD1 = f.has("kD1") ? f.at("kD1").nonnegative() : 0.0;
  g.KI = f.has("KI") ? parse_diagonal(f.at("KI"), n) : std::vector<double>(n, 0.0);
  for (std::size_t i = 0; i < g.KI.size(); ++i)
    if (g.KI[i] < 0) f.at("KI").fail("integral gains must be >= 0");
  g.N = f.has("N") ? f.at("N").integer() : 0;
  if (g.N < 0 || g.N > 1000) f.at("N").fail("number of oscillators must be 0..1000");
  if (g.N > 0 && !f.has("Q")) f.fail("\"Q\" is required when N > 0");
  if (f.has("Q")) {
    Field q = f.at("Q");
    if (q.is_array() && q.size() > 0 && q.at(std::size_t{0}).is_array()) {
      if (static_cast<int>(q.size()) != g.N) q.fail("per-oscillator Q needs N = " + std::to_string(g.N) + " diagonals");
      for (std::size_t k = 0; k < q.size(); ++k) g.Q.push_back(parse_diagonal(q.at(k), n));
    } else {
      g.Q.assign(g.N, parse_diagonal(q, n));
    }
    for (const auto& d : g.Q)
      for (double x : d)
        if (x < 0) q.fail("oscillator gains must be >= 0");
  }
  if (auto c = f.find("coordinates")) g.coordinates = resolved_coordinates_field(*c, n);
  return g;
}

Gains joint_space_gains(Gains g, const Coordinates& coordinates) {
  const std::size_t n = g.Kp.size();
  for (std::size_t i = 0; i < n; ++i) {
    const double s = coordinates.s(static_cast<int>(i)), w = 1.0 / (s * s);
    g.Kp[i] *= w;
    g.Kd[i] *= w;
    g.KI[i] *= w;
    for (auto& q : g.Q) q[i] /= s;
  }
  g.coordinates = coordinates;
  return g;
}

CtGains parse_ct_gains(const Field& f, int n) {
  f.allow_only({"Kp", "Kd", "description"});
  return {parse_diagonal(f.at("Kp"), n), parse_diagonal(f.at("Kd"), n)};
}

}  // namespace rcgain
