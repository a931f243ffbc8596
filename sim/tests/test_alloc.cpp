// A step allocates nothing: the number of heap allocations of a run does not grow with the
// number of steps (global operator new counted; implicit and explicit integrators).
#include <cassert>
#include <cstdio>

#include "count_allocs.hpp"
#include "twin_test.hpp"

using namespace smatwin;
using namespace smatwin_test;

namespace {

long AllocsOfRun(const std::vector<std::string>& sets) {
  SceneDef sc = Scene("test-crawl-0.6.bin", "BF", sets);
  Simulator sim(sc, "");
  long before = g_allocs;
  RunResult r = sim.Run(true);
  assert(r.valid);
  return g_allocs - before;
}

void test_allocations_do_not_grow_with_steps() {
  for (const char* integ : {"implicit_euler", "symplectic_euler"}) {
    std::string dt = std::string(integ) == "implicit_euler" ? "5 ms" : "50 us";
    std::vector<std::string> base = {std::string("options.integrator = \"") + integ + "\"",
                                     "options.dt = \"" + dt + "\""};
    auto with = [&](const char* dur) {
      auto v = base;
      v.push_back(std::string("drive.duration = \"") + dur + "\"");
      return v;
    };
    long a1 = AllocsOfRun(with("1 s")), a2 = AllocsOfRun(with("3 s"));
    std::printf("  %s: %ld allocations for 1 s, %ld for 3 s\n", integ, a1, a2);
    // Three times the steps, the same allocations: none happens inside the step loop.
    assert(a2 == a1);
  }
  std::printf("ok no allocation per step\n");
}

}  // namespace

int main() {
  setvbuf(stdout, nullptr, _IONBF, 0);
  test_allocations_do_not_grow_with_steps();
  return 0;
}
