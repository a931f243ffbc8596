// smatwin run|ensemble|check on a sphere scene (main.cpp dispatches here on robot.kind).
#pragma once

#include <string>
#include <vector>

#include "sim.hpp"
#include "sphere/sphere_sim.hpp"

namespace smatwin {
namespace sphere {

struct CliArgs {
  std::string cmd, scene, traj, table, tables;
  std::vector<std::string> sets;
  int n = 8;
  std::string spread_angle = "0.5 deg", spread_start = "20 ms";
};

int SphereMain(const CliArgs& a);
// The metrics the planar result carries (smatwin replay prints them): com_*[0] is x, com_*[1]
// the height z.
RunResult ToPlanarResult(const SphereResult& s);
// The run's JSON object (keys of the planar run where they mean the same).
std::string SphereResultJson(const SphereScene& sc, const std::string& table,
                             const SphereResult& r);

}  // namespace sphere
}  // namespace smatwin
