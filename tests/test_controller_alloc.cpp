// RepetitiveController::update allocates nothing (controller.hpp's real-time promise): every
// operator new of this binary is counted while update runs on the Puma560 case's gains.
#include <atomic>
#include <cstdlib>
#include <new>

#include <gtest/gtest.h>

#include "rcgain/case.hpp"
#include "rcgain/controller.hpp"

namespace {
std::atomic<long> g_allocations{0};
std::atomic<bool> g_counting{false};
}  // namespace

void* operator new(std::size_t size) {
  if (g_counting.load()) ++g_allocations;
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace rcgain {
namespace {

TEST(ControllerRealTime, UpdateAllocatesNothing) {
  Case c = load_case(std::string(RCGAIN_DATA_DIR) + "/cases/puma560.json");
  Gains g = c.gains;
  g.N = 6;
  g.Q.assign(6, std::vector<double>(c.robot.dof(), 2.0));
  ControllerOptions o;
  o.torque_limits.assign(c.robot.dof(), 50.0);
  RepetitiveController ctl(g, c.reference, o);
  std::vector<double> q(c.robot.dof(), 0.2), qd(c.robot.dof(), 0.1);
  // the counter works: an allocation while counting is seen
  g_counting = true;
  std::vector<double>* probe = new std::vector<double>(3);
  g_counting = false;
  delete probe;
  ASSERT_GE(g_allocations.load(), 1);
  g_allocations = 0;
  double sum = 0;
  g_counting = true;
  for (int j = 0; j < 5000; ++j) sum += ctl.update(q.data(), qd.data())[0];
  g_counting = false;
  EXPECT_EQ(g_allocations.load(), 0);
  EXPECT_TRUE(std::isfinite(sum));
  EXPECT_EQ(ctl.samples(), 5000);
}

}  // namespace
}  // namespace rcgain
