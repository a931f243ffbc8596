// Reduced fidelity against the full model on the same scene: lumped coils and PWM averaging.
#include <cassert>
#include <cmath>
#include <cstdio>

#include "twin_test.hpp"

using namespace smatwin;
using namespace smatwin_test;

namespace {

// Massless inner coil particles: 16 fewer particles, distance within 2 % of the full model.
void test_lumped_coils_stay_close_to_the_full_model() {
  RunResult full = Run(Scene("test-crawl-0.6.bin", "BF", {"options.dt = \"5 ms\""}));
  RunResult lump = Run(Scene("test-crawl-0.6.bin", "BF",
                             {"options.dt = \"5 ms\"", "options.fidelity = \"lumped\""}));
  Print("full", full);
  Print("lumped", lump);
  assert(lump.valid && lump.particles == full.particles - 16);
  double rel = lump.distance_mm / full.distance_mm - 1.0;
  std::printf("  lumped vs full: %+.2f %%\n", 100 * rel);
  assert(std::fabs(rel) < 0.02);
  std::printf("ok lumped\n");
}

// PWM averaging is exact for full duty, and at 50 % duty it keeps eq. (5)'s mean force rate
// (zero with D_on = D_off) while taking one interval per period instead of two.
void test_pwm_average_matches_full_duty_and_mean_rate() {
  RunResult full = Run(Scene("test-misc.bin", "pulse_A", {"drive.duration = \"2 s\""}));
  RunResult avg = Run(Scene("test-misc.bin", "pulse_A",
                            {"drive.duration = \"2 s\"", "options.fidelity = \"pwm_average\""}));
  assert(std::fabs(full.distance_mm - avg.distance_mm) < 1e-9);
  RunResult half = Run(Scene("test-misc.bin", "half_A", {"drive.duration = \"1 s\""}));
  RunResult half_avg =
      Run(Scene("test-misc.bin", "half_A",
                {"drive.duration = \"1 s\"", "options.fidelity = \"pwm_average\""}));
  std::printf("  50 %% duty: max force full %.3f mN, averaged %.3f mN; steps %ld vs %ld\n",
              half.max_coil_force_mN, half_avg.max_coil_force_mN, half.steps, half_avg.steps);
  assert(half_avg.max_coil_force_mN < 1e-9);  // mean rate 0: F stays at 0
  assert(half.max_coil_force_mN > 0.5);       // the pulses do lift it a little
  assert(half_avg.steps < half.steps);
  std::printf("ok pwm average\n");
}

}  // namespace

int main() {
  setvbuf(stdout, nullptr, _IONBF, 0);
  test_lumped_coils_stay_close_to_the_full_model();
  test_pwm_average_matches_full_duty_and_mean_rate();
  return 0;
}
