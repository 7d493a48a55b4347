// Prints M33 of the paper arm through the installed library.
#include <cstdio>

#include <rcgain/dynamics.hpp>
#include <rcgain/robot.hpp>

int main(int argc, char** argv) {
  if (argc < 2) return 2;
  rcgain::Robot r = rcgain::load_robot(argv[1]);
  rcgain::Model m = rcgain::build_model(r);
  rcgain::Data d(r.dof());
  double q[3] = {0.1, 0.2, 0.3};
  const auto& M = rcgain::mass_matrix(m, d, q);
  std::printf("%.12f\n", M[8]);
  return 0;
}
