// Sphere scene reader: good scenes read, bad keys and values refused naming file, line, key.
#include <cassert>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "sphere/sphere_scene.hpp"

using namespace smatwin;
using namespace smatwin::sphere;

namespace {

const char* kBase =
    "[robot]\nkind = \"sphere\"\n[drive]\ntable = \"sphere.bin\"\npattern = \"crawl_x\"\n";

std::string Error(const std::string& extra) {
  try {
    ParseSphereScene(std::string(kBase) + extra, "bad.toml");
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

void Refused(const std::string& extra, const std::string& part) {
  std::string e = Error(extra);
  std::printf("  %-44s -> %s\n", extra.substr(0, extra.find('\n', 1)).c_str(), e.c_str());
  assert(!e.empty() && e.find(part) != std::string::npos);
}

void test_good_scene_reads() {
  SphereScene sc = ParseSphereScene(std::string(kBase), "good.toml");
  assert(sc.rings.particles == 32 && sc.coils.f_max == 0.6 && sc.coils.d_on == 0.6);
  SphereScene s2 =
      ParseSphereScene(std::string(kBase), "good.toml",
                       {"robot.start_octant = \"S-1-11\"", "terrain.kind = \"slope\"",
                        "terrain.slope = \"10 deg\"", "rings.thickness = \"0.08 mm\""});
  assert(s2.robot.octant[0] == -1 && s2.robot.octant[1] == -1 && s2.robot.octant[2] == 1);
  assert(std::abs(s2.terrain.slope - 10 * M_PI / 180) < 1e-12 && s2.rings.thickness == 0.08e-3);
  // Every shipped sphere scene reads (the planar reader's test skips them).
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(SMATWIN_SCENES)) {
    const std::string f = e.path().filename().string();
    if (e.path().extension() != ".toml" || f.rfind("sphere-", 0) != 0) continue;
    assert(IsSphereSceneFile(e.path().string()));
    SphereScene s = LoadSphereScene(e.path().string());
    assert(!s.name.empty() && !s.drive.pattern.empty());
    ++n;
  }
  assert(n >= 6);
  assert(IsSphereSceneFile(SMATWIN_SCENES "/sphere-transition.toml"));
  assert(!IsSphereSceneFile(SMATWIN_SCENES "/bf-crawl.toml"));
  std::printf("ok good sphere scenes read\n");
}

void test_bad_keys_refused() {
  Refused("[rings]\nradius = \"45 mm\"\nwidth = \"4 mm\"\n",
          "bad.toml:8: rings.width: unknown key");
  Refused("[rings]\nparticles = 30\n", "rings.particles: must be a multiple of 8");
  Refused("[rings]\nyoung = \"200 N/m\"\n", "rings.young: expected \"200 GPa\"");
  Refused("[rings]\nthickness = \"2 mm\"\n", "rings.thickness");
  Refused("[robot]\n", "");  // duplicate table header is a TOML error
  Refused("[terrain]\nkind = \"rough\"\n", "terrain.kind: expected flat or slope");
  Refused("[options]\nintegrator = \"rk4\"\n", "options.integrator: the sphere integrates");
  Refused("[options]\nfidelity = \"lumped\"\n", "options.fidelity");
  Refused("[shell]\nparticles = 32\n", "unknown table [shell]");
  Refused("[coils]\nf_max = \"600 mN/s\"\n", "coils.f_max: expected \"150 mN\"");
  Refused("[contact]\nhub_radius = \"30 mm\"\n",
          "contact.hub_radius: value \"30 mm\" is out of range");
  Refused("[contact]\nring_gap = \"3 N/m\"\n", "contact.ring_gap: expected");
  Refused("[contact]\nhub = 1\n", "contact.hub: expected true or false");
  Refused("[options]\nstep_tol = \"-1 um\"\n", "options.step_tol");
  Refused("[options]\nkrylov = \"yes\"\n", "options.krylov: expected true or false");
  Refused("[options]\nkrylov_tol = 0.9\n", "options.krylov_tol");
  Refused("[options]\nkrylov_refactor = 12\n", "options.krylov_refactor");
  Refused("[options]\nstep_tol = \"10 ms\"\n", "options.step_tol: expected");
  Refused("[options]\nstep_tol = \"10 um\"\ndt = \"5 ms\"\ndt_min = \"6 ms\"\n",
          "options.dt_min: the shortest adaptive step is longer than options.dt");
  {  // the [contact] keys and the bdf2 integrator reach the scene
    SphereScene sc = ParseSphereScene(std::string(kBase), "good.toml",
                                      {"contact.hub_radius = \"8 mm\"", "contact.rings = false",
                                       "options.integrator = \"bdf2\""});
    assert(std::fabs(sc.contact.hub_radius - 8e-3) < 1e-12 && !sc.contact.rings && sc.bdf2);
  }
  {  // adaptive steps: off by default, on with a tolerance
    SphereScene sc = ParseSphereScene(std::string(kBase), "good.toml");
    assert(sc.step_tol == 0.0);
    sc = ParseSphereScene(std::string(kBase), "good.toml",
                          {"options.step_tol = \"20 um\"", "options.dt_min = \"0.1 ms\""});
    assert(std::fabs(sc.step_tol - 20e-6) < 1e-15 && std::fabs(sc.dt_min - 1e-4) < 1e-15);
    sc = ParseSphereScene(
        std::string(kBase), "good.toml",
        {"options.krylov = true", "options.krylov_tol = 1e-3", "options.krylov_refactor = 5"});
    assert(sc.krylov && sc.krylov_tol == 1e-3 && sc.krylov_refactor == 5);
  }
  std::string e;
  try {
    ParseSphereScene(std::string(kBase), "bad.toml", {"robot.start_octant = \"S121\""});
  } catch (const std::exception& x) {
    e = x.what();
  }
  assert(e.find("robot.start_octant") != std::string::npos);
  std::printf("ok bad sphere keys refused, naming the key\n");
}

}  // namespace

int main() {
  setvbuf(stdout, nullptr, _IONBF, 0);
  test_good_scene_reads();
  test_bad_keys_refused();
  return 0;
}
