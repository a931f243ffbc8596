// Tests of the SMA coil model: eq. (5) ramp under PWM, return to natural length after cooling,
// no ratchet over crawl cycles, the slider readings and the contraction stop.
#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>

#include "forces.hpp"
#include "twin_test.hpp"

using namespace smatwin;
using namespace smatwin_test;

namespace {

// Largest coil length difference to the same ring left at rest, relative to natural length
// (at rest the soft rubber ring sags under its weight, so coils are not exactly natural).
double MaxRel(const RunResult& r, const RunResult& rest) {
  double worst = 0;
  for (size_t c = 0; c < r.coil_len_end.size(); ++c)
    worst = std::max(worst,
                     std::fabs(r.coil_len_end[c] - rest.coil_len_end[c]) / r.coil_len_natural[c]);
  return worst;
}
double MinXdRatio(const RunResult& r) {
  double lo = 1e9;
  for (size_t k = 0; k < r.xd_end.size(); ++k) lo = std::min(lo, r.xd_end[k] / r.xd_natural[k]);
  return lo;
}

// Full duty for 1 s reaches D_on * 1 s = F_max; eq. (5) as printed ramps down while the
// voltage is low, so 50 % duty with D_on = D_off holds the force near zero.
void test_force_ramp_follows_eq5_under_pwm() {
  RunResult full = Run(Scene("test-misc.bin", "pulse_A", {"drive.duration = \"1 s\""}));
  RunResult half = Run(Scene("test-misc.bin", "half_A", {"drive.duration = \"1 s\""}));
  Print("pulse_A 1 s", full);
  Print("half_A 1 s", half);
  assert(std::fabs(full.max_coil_force_mN - 150.0) < 1e-6);
  assert(half.max_coil_force_mN < 5.0);  // 5 ms high (+0.75 mN), 5 ms low (-0.75 mN)
  std::printf("ok ramp: 100%% duty %.1f mN, 50%% duty %.2f mN\n", full.max_coil_force_mN,
              half.max_coil_force_mN);
}

// A coil pulsed for 1 s and left to cool for 5 s is back at its natural length.
void test_coil_returns_to_natural_length_after_cooling() {
  RunResult r = Run(Scene("test-misc.bin", "pulse_A", {"drive.duration = \"6 s\""}));
  RunResult rest = Run(Scene("test-misc.bin", "rest", {"drive.duration = \"6 s\""}));
  Print("pulse_A then cool", r);
  assert(r.valid);
  std::printf("  coil A %.3f mm of %.3f mm, worst coil %.2f %%, dashpots >= %.3f of natural\n",
              1e3 * r.coil_len_end[0], 1e3 * r.coil_len_natural[0], 100 * MaxRel(r, rest),
              MinXdRatio(r));
  assert(MaxRel(r, rest) < 0.01);
  assert(MinXdRatio(r) > 0.99);
  std::printf("ok natural length\n");
}

// Two BF cycles and 5 s of rest: no coil is left shorter (no ratchet) with the default
// reading; the literal reading (B = 62.5 N, slider holding a cold coil) does ratchet.
void test_crawl_cycles_do_not_ratchet_the_coils() {
  RunResult r = Run(Scene("test-misc.bin", "bf_twice", {"drive.duration = \"10 s\""}));
  RunResult rest = Run(Scene("test-misc.bin", "rest", {"drive.duration = \"10 s\""}));
  Print("bf_twice + rest (default)", r);
  assert(r.valid);
  std::printf("  default: worst coil length error %.2f %%, dashpots >= %.3f\n",
              100 * MaxRel(r, rest), MinXdRatio(r));
  assert(MaxRel(r, rest) < 0.01 && MinXdRatio(r) > 0.99);
  RunResult lit = Run(Scene(
      "test-misc.bin", "bf_twice",
      {"drive.duration = \"10 s\"", "coils.slider_limit = \"62.5 N\"", "coils.cold = \"hold\""}));
  Print("bf_twice + rest (literal B = 62.5 N, cold hold)", lit);
  std::printf("  literal: worst coil length error %.2f %%, dashpots >= %.3f\n",
              100 * MaxRel(lit, rest), MinXdRatio(lit));
  assert(lit.valid);
  assert(MinXdRatio(lit) < 0.8);  // the slider never lets the shortened dashpots re-extend
  std::printf("ok ratchet\n");
}

// With the active force in the dashpot branch, no segment contracts below x_v^init minus
// what its Voigt spring yields to the tension: all coils on at 600 mN stay above that bound.
void test_contraction_stop_bounds_the_coil_length() {
  RunResult r = Run(
      Scene("test-misc.bin", "all_on_8",
            {"drive.duration = \"2 s\"", "coils.f_max = \"600 mN\"", "coils.d_on = \"600 mN/s\"",
             "coils.d_off = \"600 mN/s\"", "shell.k_bend = \"0.0015 N*m/rad\""}));
  Print("all_on_8 at 600 mN", r);
  assert(r.valid);
  double shortest = 1e9;
  for (size_t c = 0; c < r.coil_len_end.size(); ++c)
    shortest = std::min(shortest, r.coil_len_end[c] / r.coil_len_natural[c]);
  std::printf("  shortest coil %.3f of natural (stop at 0.5 of natural at zero load)\n", shortest);
  assert(shortest > 0.45);
  RunResult par = Run(
      Scene("test-misc.bin", "all_on_8",
            {"drive.duration = \"2 s\"", "coils.f_max = \"600 mN\"", "coils.d_on = \"600 mN/s\"",
             "coils.d_off = \"600 mN/s\"", "coils.active = \"parallel\"", "options.dt = \"1 ms\"",
             "options.newton_split = 0"}));
  double par_short = 1e9;
  for (size_t c = 0; c < par.coil_len_end.size(); ++c)
    par_short = std::min(par_short, par.coil_len_end[c] / par.coil_len_natural[c]);
  std::printf("  parallel reading: shortest coil %.3f of natural (valid=%d)\n", par_short,
              par.valid);
  assert(!par.valid || par_short < shortest);
  assert(!par.valid || par_short > 0.05 || HasWarning(par, "collapsed"));
  std::printf("ok contraction stop\n");
}

// The two slider readings differ on a warm coil stretched beyond its natural length: with
// B = 62.5 mN its dashpot yields (re-extends), with 62.5 N it holds.
void test_slider_limit_readings() {
  CoilParams cp{50.0, 0.1, 10.0, 0.0625, 0.15, 0.15, 0.15, 50.0, true, true, ColdMode::kRecover,
                true};
  CoilSeg sg{0, 1, 0, 0.01, 0.0};
  sg.xd0 = 0.01;  // natural length 20 mm, dashpot half of it
  // Warm (F = 50 mN), Voigt stretched by 8 mm: tension 400 mN, net on the dashpot 350 mN,
  // above B x / x_v^init = 156 mN for B = 62.5 mN, far below it for 62.5 N.
  SegEval mn = CoilSegment(cp, sg, 0.025, 0.0, 0.007, 0.05);
  cp.slider = 62.5;
  SegEval n = CoilSegment(cp, sg, 0.025, 0.0, 0.007, 0.05);
  std::printf("  dashpot rate: B = 62.5 mN %.4g m/s, B = 62.5 N %.4g m/s\n", mn.xd_rate, n.xd_rate);
  assert(mn.xd_rate > 0.0 && n.xd_rate == 0.0);
  // Compression always slides (eq. 4, f <= 0), whatever B.
  SegEval c = CoilSegment(cp, sg, 0.015, 0.0, 0.01, 0.05);
  assert(c.xd_rate < 0.0);
  std::printf("ok slider readings\n");
}

}  // namespace

int main() {
  setvbuf(stdout, nullptr, _IONBF, 0);
  test_force_ramp_follows_eq5_under_pwm();
  test_coil_returns_to_natural_length_after_cooling();
  test_crawl_cycles_do_not_ratchet_the_coils();
  test_contraction_stop_bounds_the_coil_length();
  test_slider_limit_readings();
  return 0;
}
