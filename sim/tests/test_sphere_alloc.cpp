// A sphere step allocates nothing: the heap allocations of a run do not grow with its steps.
#include <cassert>
#include <cstdio>

#include "count_allocs.hpp"
#include "sphere_test.hpp"

using namespace smatwin::sphere;

namespace {

long AllocsOfAdvance(double seconds, const std::vector<std::string>& extra = {}) {
  std::vector<std::string> sets = {"drive.settle = \"0.2 s\"", "options.dt = \"5 ms\"",
                                   "drive.duration = \"2 s\""};
  sets.insert(sets.end(), extra.begin(), extra.end());
  SphereScene sc = sphere_test::Scene(sets);
  SphereSimulator sim = sphere_test::Sim(sc);
  sim.Begin(true);
  auto on = sphere_test::AllOff();
  on[4] = on[5] = 1.0;  // squash along z: coils, contacts and sliders all change branches
  long before = g_allocs;
  sim.Advance(seconds, on, true);
  long n = g_allocs - before;
  SphereResult r = sim.Finish();
  assert(r.valid);
  return n;
}

void test_allocations_do_not_grow_with_steps() {
  long a1 = AllocsOfAdvance(0.3), a2 = AllocsOfAdvance(0.9);
  std::printf("  %ld allocations for 0.3 s, %ld for 0.9 s\n", a1, a2);
  assert(a2 == a1);
  // Adaptive steps (options.step_tol, BDF2): redone steps restore the state without allocating.
  const std::vector<std::string> adaptive = {"options.step_tol = \"20 um\"",
                                             "options.integrator = \"bdf2\""};
  long b1 = AllocsOfAdvance(0.3, adaptive), b2 = AllocsOfAdvance(0.9, adaptive);
  std::printf("  adaptive: %ld allocations for 0.3 s, %ld for 0.9 s\n", b1, b2);
  assert(b2 == b1);
  // Newton-Krylov (options.krylov): GMRES works in a workspace sized at Begin.
  const std::vector<std::string> krylov = {"options.krylov = true", "options.integrator = \"bdf2\"",
                                           "options.dt = \"10 ms\""};
  long c1 = AllocsOfAdvance(0.3, krylov), c2 = AllocsOfAdvance(0.9, krylov);
  std::printf("  Krylov: %ld allocations for 0.3 s, %ld for 0.9 s\n", c1, c2);
  assert(c2 == c1);
  std::printf("ok no allocation per step\n");
}

}  // namespace

int main() {
  setvbuf(stdout, nullptr, _IONBF, 0);
  test_allocations_do_not_grow_with_steps();
  return 0;
}
