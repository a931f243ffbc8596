// Test support: run a scene given as TOML text against the synthetic test tables.
#pragma once

#include <cstdio>
#include <string>
#include <vector>

#include "scene.hpp"
#include "sim.hpp"

namespace smatwin_test {

// The paper's rubber ring with the given drive and extra TOML lines (later keys win).
inline smatwin::SceneDef Scene(const std::string& table, const std::string& pattern,
                               const std::vector<std::string>& sets = {}) {
  std::string text = "[drive]\ntable = \"" + std::string(SMATWIN_TEST_TABLES) + "/" + table +
                     "\"\npattern = \"" + pattern + "\"\n";
  return smatwin::ParseScene(text, "test-scene.toml", sets);
}

inline smatwin::RunResult Run(const smatwin::SceneDef& sc, bool traj = false) {
  smatwin::Simulator sim(sc, "");
  return sim.Run(traj);
}

inline void Print(const char* name, const smatwin::RunResult& r) {
  std::printf(
      "%s: valid=%d distance=%.2f mm climb=%.2f mm jump=%.2f mm clearance=%.2f mm "
      "steps=%ld wall=%.3f s warnings=%zu\n",
      name, r.valid, r.distance_mm, r.climb_mm, r.jump_height_mm, r.clearance_mm, r.steps, r.wall_s,
      r.warnings.size());
  for (const auto& w : r.warnings) std::printf("  warning: %s\n", w.c_str());
}

inline bool HasWarning(const smatwin::RunResult& r, const std::string& part) {
  for (const auto& w : r.warnings)
    if (w.find(part) != std::string::npos) return true;
  return false;
}

}  // namespace smatwin_test
