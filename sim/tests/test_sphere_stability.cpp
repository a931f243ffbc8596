// Sphere on hard cases: dropped from 20 mm with all 22 coils driven at once to 600 mN, and
// with the steel's own stretch stiffness (E A / l): the run stays valid, bounded, lands.
#include <cassert>
#include <cmath>
#include <cstdio>

#include "sphere_test.hpp"

using namespace smatwin;
using namespace smatwin::sphere;

namespace {

void Hard(const std::vector<std::string>& extra, const char* name) {
  std::vector<std::string> sets = {"robot.lift = \"20 mm\"", "drive.settle = \"0 s\"",
                                   "drive.duration = \"2 s\"", "options.dt = \"5 ms\""};
  sets.insert(sets.end(), extra.begin(), extra.end());
  SphereScene sc = sphere_test::Scene(sets);
  SphereSimulator sim = sphere_test::Sim(sc);
  sim.Begin(false);
  std::array<double, SMA_MAX_CHANNELS> on{};
  for (int c = 0; c < 22; ++c) on[c] = 1.0;
  const double z0 = sim.CenterOfMass().z();
  bool ok = sim.Advance(1.2, on, true);
  ok = ok && sim.Advance(0.8, sphere_test::AllOff(), true);
  SphereResult r = sim.Finish();
  std::printf(
      "  %s: valid %d, max force %.0f mN, penetration %.3g mm, COM z %.1f -> %.1f mm, "
      "%ld steps, %ld splits, %zu warnings\n",
      name, r.valid, r.max_coil_force_mN, r.max_penetration_mm, 1e3 * z0,
      1e3 * sim.CenterOfMass().z(), r.steps, r.step_splits, r.warnings.size());
  for (const auto& w : r.warnings) std::printf("    %s\n", w.c_str());
  assert(ok && r.valid);
  assert(r.max_coil_force_mN > 599);
  assert(r.max_penetration_mm < 1.0);
  // It fell and came to rest on the ground: no energy from nowhere.
  const double z1 = sim.CenterOfMass().z();
  assert(z1 < z0 && z1 > 0.02);
  const SphereState& s = sim.state();
  std::printf("    largest speed at the end %.3g m/s\n", s.v.lpNorm<Eigen::Infinity>());
  assert(s.v.lpNorm<Eigen::Infinity>() < 0.5);
}

void test_drop_with_all_coils_on() {
  Hard({}, "penalty stretch");
  Hard({"rings.k_stretch = \"auto\""}, "steel stretch E A / l");
  std::printf("ok drop with all coils at 600 mN stays valid, bounded and lands\n");
}

}  // namespace

int main() {
  setvbuf(stdout, nullptr, _IONBF, 0);
  test_drop_with_all_coils_on();
  return 0;
}
