// Sphere self-contact: the jump squash folds the bottom cap onto the hub, not through it, and
// stays numerically stable at the default step and at 5 ms.
#include <cassert>
#include <cmath>
#include <cstdio>

#include "sphere_test.hpp"

using namespace smatwin;
using namespace smatwin::sphere;

namespace {

constexpr double RATE = 6.0, T2 = 0.5;  // N/s, s

int Channel(const char* name) {
  const auto& names = SphereChannelNames();
  for (size_t c = 0; c < names.size(); ++c)
    if (names[c] == name) return static_cast<int>(c);
  assert(false);
  return -1;
}

// jump_a's first two steps on the robot standing in S11-1 (the z squash with the top cap's
// diagonals, then the z squash with the four B chords), with the coils' force rate raised
// from 0.6 to RATE and the steps shortened (0.5 s, T2) so that the fold the pattern reaches
// in 6 s happens in a short run. Returns the run; `largest_speed` the speed at the end.
SphereResult Squash(bool contact, double dt_ms, double* largest_speed) {
  char dt[48];
  std::snprintf(dt, sizeof dt, "options.dt = \"%g ms\"", dt_ms);
  SphereScene sc = sphere_test::Scene({"robot.start_octant = \"S11-1\"", "drive.settle = \"0.1 s\"",
                                       "drive.duration = \"2 s\"", dt});
  sc.coils.d_on = sc.coils.d_off = RATE;
  sc.contact.hub = sc.contact.rings = contact;
  SphereSimulator sim = sphere_test::Sim(sc);
  sim.Begin(false);
  std::array<double, SMA_MAX_CHANNELS> tip{}, fold{};
  for (const char* c : {"A001", "A00-1", "A101", "A-101", "A011", "A0-11"}) tip[Channel(c)] = 1;
  for (const char* c : {"A001", "A00-1", "B10-1", "B01-1", "B-10-1", "B0-1-1"})
    fold[Channel(c)] = 1;
  sim.Advance(0.5, tip, true);
  // In 50 ms pieces; a run without contact stops once a ring point is within 1 mm of the centre.
  for (int k = 0; k < static_cast<int>(T2 / 0.05 + 0.5); ++k) {
    sim.Advance(0.05, fold, k == 0);
    if (!contact && sim.partial().min_hub_distance_mm < 1.0) break;
  }
  SphereResult r = sim.Finish();
  *largest_speed = sim.state().v.lpNorm<Eigen::Infinity>();
  std::printf(
      "  contact %d, dt %g ms: valid %d, closest ring point to the centre %.2f mm, "
      "speed at the end %.3g m/s, %ld steps, %ld splits, %zu warnings\n",
      contact, dt_ms, r.valid, r.min_hub_distance_mm, *largest_speed, r.steps, r.step_splits,
      r.warnings.size());
  for (const auto& w : r.warnings) std::printf("    %s\n", w.c_str());
  return r;
}

SphereResult with_contact;  // the default-step run, shared by both tests
double with_contact_speed = 0;

void test_the_squash_folds_onto_the_hub_not_through_it() {
  const double hub_mm = 1e3 * SelfContactDef().hub_radius;
  double v = 0;
  // Without self-contact a ring point passes (almost) through the centre particle...
  SphereResult off = Squash(false, 2.0, &v);
  assert(off.min_hub_distance_mm < 1.0);
  // ... with it every ring point stays outside the hub (less the penalty's give, < 0.5 mm).
  SphereResult on = Squash(true, SphereScene().options.dt * 1e3, &v);
  with_contact = on;
  with_contact_speed = v;
  assert(on.valid);
  assert(on.min_hub_distance_mm > hub_mm - 0.5 && on.min_hub_distance_mm < hub_mm + 2.0);
  std::printf("ok the jump squash folds the bottom cap onto the hub, not through it\n");
}

void test_the_squash_is_stable_at_the_default_step_and_at_5_ms() {
  for (double dt_ms : {SphereScene().options.dt * 1e3, 5.0}) {
    double v = with_contact_speed;
    SphereResult r = dt_ms == 5.0 ? Squash(true, dt_ms, &v) : with_contact;
    assert(r.valid && r.newton_fail * 50 <= r.steps);
    assert(r.max_penetration_mm < 1.0);
    assert(v < 0.5);  // bounded: the folded robot tips onto its side at a fraction of a m/s
  }
  std::printf("ok the jump squash is stable at the default step and at 5 ms\n");
}

}  // namespace

int main() {
  setvbuf(stdout, nullptr, _IONBF, 0);
  test_the_squash_folds_onto_the_hub_not_through_it();
  test_the_squash_is_stable_at_the_default_step_and_at_5_ms();
  return 0;
}
