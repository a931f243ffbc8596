// Sphere test support: a sphere scene from TOML lines, and a simulator without a table.
#pragma once

#include <array>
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

}  // namespace sphere_test
