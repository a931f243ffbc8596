// Stability on hard cases: explicit steps far too large, stiff coil dashpots, the jump release
// at high bending stiffness, all coils on, a ring pressed into the ground, a long rest.
#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>

#include "twin_test.hpp"

using namespace smatwin;
using namespace smatwin_test;

namespace {

int NewtonFailures(const RunResult& r) {
  for (const auto& w : r.warnings)
    if (w.find("Newton did not converge") != std::string::npos) {
      int n = 0;
      std::sscanf(w.c_str() + w.find(" in ") + 4, "%d", &n);
      return n;
    }
  return 0;
}

// 1 ms is ~10x the explicit limit: both explicit methods must say so and stop (blow-up),
// not hand back a distance.
void test_explicit_dt_far_too_large_warns_and_invalidates() {
  for (const char* integ : {"symplectic_euler", "rk4"}) {
    RunResult r = Run(Scene("test-crawl-0.6.bin", "BF",
                            {std::string("options.integrator = \"") + integ + "\"",
                             "options.dt = \"1 ms\"", "drive.duration = \"2 s\""}));
    Print(integ, r);
    assert(HasWarning(r, "exceeds the explicit stability estimate"));
    assert(!r.valid);
    assert(HasWarning(r, "blow-up") || HasWarning(r, "NaN"));
  }
  // The implicit method at 10x that step is fine.
  RunResult r = Run(
      Scene("test-crawl-0.6.bin", "BF", {"options.dt = \"10 ms\"", "drive.duration = \"2 s\""}));
  Print("implicit_euler 10 ms", r);
  assert(r.valid && r.distance_mm > 10.0);
  std::printf("ok explicit dt too large\n");
}

// Coil dashpots 100x stiffer (c = 1000 N*s/m, b = 10 N*s/m on 0.05 g inner particles): the
// implicit step stays valid at 5 ms and Newton still converges.
void test_stiff_coil_dashpots() {
  RunResult r = Run(Scene("test-crawl-0.6.bin", "BF",
                          {"coils.c = \"1000 N*s/m\"", "coils.b = \"10 N*s/m\"",
                           "options.dt = \"5 ms\"", "drive.duration = \"3 s\""}));
  Print("stiff dashpots", r);
  assert(r.valid);
  assert(NewtonFailures(r) < 10);
  assert(r.max_penetration_mm < 1.0);
  std::printf("ok stiff dashpots\n");
}

// The jump release at k_bend 0.0125 and 0.03 with 600 mN coils: valid, no runaway speed.
void test_jump_release_at_high_bending_stiffness() {
  for (const char* kb : {"0.0125 N*m/rad", "0.03 N*m/rad"}) {
    RunResult r =
        Run(Scene("test-misc.bin", "jump_short",
                  {std::string("shell.k_bend = \"") + kb + "\"", "coils.f_max = \"600 mN\"",
                   "coils.d_on = \"600 mN/s\"", "coils.d_off = \"600 mN/s\"",
                   "options.dt = \"5 ms\"", "drive.duration = \"5 s\""}));
    Print(kb, r);
    assert(r.valid && r.chord);
    assert(NewtonFailures(r) < 10);
  }
  std::printf("ok jump release\n");
}

// All nine coils on at once at 600 mN (the ring is pulled in from every side).
void test_all_coils_on_at_once() {
  RunResult r = Run(
      Scene("test-misc.bin", "all_on",
            {"coils.f_max = \"600 mN\"", "coils.d_on = \"600 mN/s\"", "coils.d_off = \"600 mN/s\"",
             "options.dt = \"5 ms\"", "drive.duration = \"3 s\""}));
  Print("all on", r);
  assert(r.valid && r.chord);
  assert(r.max_penetration_mm < 1.0);
  std::printf("ok all coils on\n");
}

// Started 5 mm (a quarter of the radius) inside the ground: it is pushed out without a
// blow-up and comes to rest where a ring dropped gently does.
void test_ring_pressed_into_the_ground() {
  RunResult pressed = Run(Scene("test-misc.bin", "rest",
                                {"init.lift = \"-5 mm\"", "drive.settle = \"0 s\"",
                                 "options.dt = \"5 ms\"", "drive.duration = \"3 s\""}));
  RunResult gentle =
      Run(Scene("test-misc.bin", "rest",
                {"drive.settle = \"0 s\"", "options.dt = \"5 ms\"", "drive.duration = \"3 s\""}));
  Print("pressed", pressed);
  assert(pressed.valid);
  double dy = pressed.com_end[1] - gentle.com_end[1];
  std::printf("  rest height: pressed %.3f mm, gentle %.3f mm\n", 1e3 * pressed.com_end[1],
              1e3 * gentle.com_end[1]);
  assert(std::fabs(dy) < 5e-4);
  std::printf("ok pressed\n");
}

// 120 s at rest (implicit, 10 ms): once settled (10 s), no drift of the centre of mass and
// no energy growth over the next 110 s.
void test_long_rest_has_no_drift_or_energy_growth() {
  RunResult early =
      Run(Scene("test-misc.bin", "rest", {"options.dt = \"10 ms\"", "drive.duration = \"10 s\""}));
  RunResult r =
      Run(Scene("test-misc.bin", "rest", {"options.dt = \"10 ms\"", "drive.duration = \"120 s\""}));
  Print("rest 120 s", r);
  assert(r.valid);
  double drift = std::hypot(r.com_end[0] - early.com_end[0], r.com_end[1] - early.com_end[1]);
  double e10 = 0, emax = -1e9;
  for (const EnergySample& e : r.energy) {
    double tot = e.kinetic + e.gravity + e.elastic;
    if (std::fabs(e.t - 10.0) < 1e-6) e10 = tot;
    if (e.t > 10.0 - 1e-6) emax = std::max(emax, tot);
  }
  std::printf("  drift from 10 s to 120 s %.3g um, energy growth %.3g pJ\n", 1e6 * drift,
              1e12 * (emax - e10));
  assert(drift < 1e-6);
  assert(emax - e10 < 1e-12);
  std::printf("ok long rest\n");
}

}  // namespace

int main() {
  setvbuf(stdout, nullptr, _IONBF, 0);
  test_explicit_dt_far_too_large_warns_and_invalidates();
  test_stiff_coil_dashpots();
  test_jump_release_at_high_bending_stiffness();
  test_all_coils_on_at_once();
  test_ring_pressed_into_the_ground();
  test_long_rest_has_no_drift_or_energy_growth();
  return 0;
}
