// Cheap reproductions of the paper: BF (and BG) crawl forward, BF near 260 mm in 10 s at 0.6 s
// steps. The jump comparisons, which the twin does not reproduce, are in bench/twin_paper.py.
#include <cassert>
#include <cmath>
#include <cstdio>

#include "twin_test.hpp"

using namespace smatwin;
using namespace smatwin_test;

namespace {

void test_bf_crawls_forward_near_the_paper_distance() {
  RunResult r = Run(Scene("test-crawl-0.6.bin", "BF", {"options.dt = \"5 ms\""}));
  Print("BF 0.6 s", r);
  assert(r.valid);
  // Paper: 260 mm (hardware, and the simulation agrees); one coil pitch per step: 262 mm.
  std::printf("  %.1f mm vs the paper's 260 mm (%+.1f %%)\n", r.distance_mm,
              100 * (r.distance_mm / 260.0 - 1));
  assert(r.distance_mm > 200.0 && r.distance_mm < 280.0);
  assert(!r.chord && r.coils == 8);  // coil I is not built: the crawl never drives it
  std::printf("ok BF 0.6 s\n");
}

void test_bg_also_crawls_forward() {
  // BG at 0.6 s: a different, slower gait; it must still move forward (paper Fig. 7).
  RunResult r = Run(Scene("test-crawl-0.6.bin", "BG", {"options.dt = \"5 ms\""}));
  Print("BG 0.6 s", r);
  assert(r.valid && r.distance_mm > 0.0);
  std::printf("ok BG 0.6 s\n");
}

}  // namespace

int main() {
  setvbuf(stdout, nullptr, _IONBF, 0);
  test_bf_crawls_forward_near_the_paper_distance();
  test_bg_also_crawls_forward();
  return 0;
}
