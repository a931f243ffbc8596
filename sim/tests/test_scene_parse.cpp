// Tests of the scene reader: units, defaults, overrides and errors that name file:line: key.
#include <cassert>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "scene.hpp"

using namespace smatwin;

namespace {

const char* kMin = "[drive]\ntable = \"t.bin\"\npattern = \"BF\"\n";

std::string ErrorOf(const std::string& text) {
  try {
    ParseScene(text, "scene.toml");
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

void test_units_are_converted_to_si() {
  SceneDef s = ParseScene(std::string(kMin) +
                              "[shell]\nradius = \"45 mm\"\nmass = \"3 g\"\nk_bend = \"10.5 "
                              "mN*m/rad\"\n[options]\ndt = \"500 us\"\n[terrain]\nkind = "
                              "\"slope\"\nslope = \"20 deg\"\n",
                          "scene.toml");
  assert(std::fabs(s.shell.radius - 0.045) < 1e-15);
  assert(std::fabs(s.shell.mass - 0.003) < 1e-15);
  assert(std::fabs(s.shell.k_bend - 0.0105) < 1e-15);
  assert(std::fabs(s.options.dt - 5e-4) < 1e-15);
  assert(std::fabs(s.terrain.slope - 20 * M_PI / 180) < 1e-15);
  std::printf("ok units\n");
}

void test_defaults_are_the_paper_parameters() {
  SceneDef s = ParseScene(kMin, "scene.toml");
  assert(s.shell.particles == 32 && s.shell.radius == 0.020 && s.shell.k_stretch == 500.0);
  assert(s.coils.k == 50.0 && s.coils.c == 10.0 && s.coils.f_max == 0.150);
  assert(s.terrain.k == 1000.0 && s.terrain.mu_static == 0.5 && s.terrain.mu_kinetic == 0.3);
  std::printf("ok defaults\n");
}

void test_errors_name_file_line_and_key() {
  std::string e = ErrorOf(std::string(kMin) + "[options]\n\ndt = 0.001\n");
  std::printf("  %s\n", e.c_str());
  assert(e == "scene.toml:6: options.dt: expected a duration like \"1 ms\"");
  e = ErrorOf(std::string(kMin) + "[options]\ndt = \"1 kg\"\n");
  assert(e.find("scene.toml:5: options.dt: expected a duration like \"1 ms\", got \"1 kg\"") == 0);
  e = ErrorOf(std::string(kMin) + "[shell]\nk_bnd = \"1 N*m/rad\"\n");
  assert(e == "scene.toml:5: shell.k_bnd: unknown key");
  e = ErrorOf(std::string(kMin) + "[shel]\n");
  assert(e ==
         "scene.toml: unknown table [shel] (this scene has scene, shell, coils, terrain, drive, "
         "options, init)");
  e = ErrorOf(std::string(kMin) + "[coils]\nchord = \"maybe\"\n");
  assert(e.find("coils.chord: expected") != std::string::npos);
  e = ErrorOf("[drive]\ntable = \"t.bin\"\n");
  assert(e.find("drive.pattern: missing") != std::string::npos);
  e = ErrorOf(std::string(kMin) + "[terrain]\nmu_static = 0.2\nmu_kinetic = 0.3\n");
  assert(e.find("terrain.mu_kinetic: must not exceed") != std::string::npos);
  e = ErrorOf(std::string(kMin) + "[options]\ndt = \"1 ms\"\ndt = \"2 ms\"\n");
  assert(e == "scene.toml:6: options.dt: defined twice");
  e = ErrorOf(std::string(kMin) + "[options]\ndt = \"1 ms\" junk\n");
  assert(e == "scene.toml:5: unexpected text after value");
  e = ErrorOf(std::string(kMin) + "[options]\nintegrator = \"euler\"\n");
  assert(e.find("options.integrator: expected \"symplectic_euler\"") != std::string::npos);
  std::printf("ok errors\n");
}

void test_overrides_replace_keys() {
  SceneDef s = ParseScene(std::string(kMin) + "[options]\ndt = \"1 ms\"\n", "scene.toml",
                          {"options.dt = \"5 ms\"", "coils.slider_limit = \"62.5 N\""});
  assert(std::fabs(s.options.dt - 5e-3) < 1e-15);
  assert(std::fabs(s.coils.slider_limit - 62.5) < 1e-12);
  bool threw = false;
  try {
    ParseScene(kMin, "scene.toml", {"options.dtt = \"5 ms\""});
  } catch (const std::runtime_error& e) {
    threw = std::string(e.what()).find("options.dtt: unknown key") != std::string::npos;
  }
  assert(threw);
  std::printf("ok overrides\n");
}

// smatwin --dt "1ms" is an override: its error names the override, not line 1 of the file.
void test_an_override_error_names_the_override_not_the_file() {
  std::string e;
  try {
    ParseScene(std::string(kMin) + "[options]\ndt = \"1 ms\"\n", "scene.toml",
               {"options.dt = \"1ms\""});
  } catch (const std::runtime_error& ex) {
    e = ex.what();
  }
  assert(e ==
         "--set options.dt = \"1ms\": options.dt: expected a duration like "
         "\"1 ms\", got \"1ms\"");
  try {
    ParseScene(kMin, "scene.toml", {"options.dtt = \"5 ms\""});
  } catch (const std::runtime_error& ex) {
    e = ex.what();
  }
  assert(e == "--set options.dtt = \"5 ms\": options.dtt: unknown key");
  std::printf("ok override errors\n");
}

void test_quantity_needs_exactly_one_space_and_a_known_unit() {
  bool ok = false;
  assert(std::fabs(ParseQuantity("20 mm", "length", &ok) - 0.02) < 1e-15 && ok);
  ParseQuantity("20mm", "length", &ok);
  assert(!ok);
  ParseQuantity("20", "length", &ok);
  assert(!ok);
  ParseQuantity("20 furlong", "length", &ok);
  assert(!ok);
  ParseQuantity("0.1 N*s/m", "damping", &ok);
  assert(ok);
  std::printf("ok quantities\n");
}

// Every shipped scene reads without error (the tables they name are built by sim_tables).
void test_shipped_scenes_parse() {
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(SMATWIN_SCENES)) {
    if (e.path().extension() != ".toml") continue;
    // Sphere scenes ([robot] kind = "sphere") have their own reader: test_sphere_scene.
    if (e.path().filename().string().rfind("sphere-", 0) == 0) continue;
    SceneDef s = LoadScene(e.path().string());
    assert(!s.name.empty() && !s.drive.table.empty() && !s.drive.pattern.empty());
    std::printf("  %s: %s, pattern %s, dt %g s\n", e.path().filename().c_str(), s.name.c_str(),
                s.drive.pattern.c_str(), s.options.dt);
    ++n;
  }
  assert(n >= 4);
  std::printf("ok shipped scenes\n");
}

// A NaN passes every range check (its comparisons are false) and converting it to int is
// undefined: nan and inf are numbers but never integers (found by fuzz_scene).
void test_nan_and_inf_are_not_integers() {
  for (const char* v : {"nan", "-nan", "inf", "+inf"}) {
    std::string e = ErrorOf(std::string(kMin) + "[shell]\nparticles = " + v + "\n");
    assert(e == "scene.toml:5: shell.particles: expected an integer");
  }
  std::printf("ok nan and inf are not integers\n");
}

}  // namespace

int main() {
  setvbuf(stdout, nullptr, _IONBF, 0);
  test_units_are_converted_to_si();
  test_defaults_are_the_paper_parameters();
  test_errors_name_file_line_and_key();
  test_overrides_replace_keys();
  test_an_override_error_names_the_override_not_the_file();
  test_quantity_needs_exactly_one_space_and_a_known_unit();
  test_shipped_scenes_parse();
  test_nan_and_inf_are_not_integers();
  return 0;
}
