// Sphere test support: a sphere scene from TOML lines, a simulator without a table, a squash run.
#pragma once

#include <array>
#include <cassert>
#include <string>
#include <vector>

#include "sphere/sphere_sim.hpp"

namespace sphere_test {

inline smatwin::sphere::SphereScene Scene(const std::vector<std::string>& sets = {}) {
  std::string text =
      "[robot]\nkind = \"sphere\"\n[drive]\ntable = \"none.bin\"\npattern = \"none\"\n";
  return smatwin::sphere::ParseSphereScene(text, "test-sphere.toml", sets);
}

// All 22 coils wired to the table's channel order (tools/patterns/sphere.toml).
inline smatwin::sphere::SphereSimulator Sim(const smatwin::sphere::SphereScene& sc) {
  const auto& names = smatwin::sphere::SphereChannelNames();
  return smatwin::sphere::SphereSimulator(sc, names, std::vector<bool>(names.size(), true));
}

inline std::array<double, SMA_MAX_CHANNELS> AllOff() { return {}; }

// Where a run ended: the centre of mass and the result (asserted valid).
struct Outcome {
  smatwin::sphere::Vec3 com;
  smatwin::sphere::SphereResult r;
};

// A scene from `base` then `extra` lines; coils C4 and C5 (squash along z) on for `squash` s,
// then every coil off for `rest` s.
inline Outcome Squash(std::vector<std::string> base, const std::vector<std::string>& extra,
                      double squash, double rest) {
  base.insert(base.end(), extra.begin(), extra.end());
  smatwin::sphere::SphereSimulator sim = Sim(Scene(base));
  sim.Begin(false);
  auto on = AllOff();
  on[4] = on[5] = 1.0;
  if (squash > 0) sim.Advance(squash, on, true);
  if (rest > 0) sim.Advance(rest, AllOff(), true);
  Outcome o{sim.CenterOfMass(), sim.Finish()};
  assert(o.r.valid);
  return o;
}

}  // namespace sphere_test
