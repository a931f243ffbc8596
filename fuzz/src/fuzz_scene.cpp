// Fuzz target: the twin's scene parser (ParseScene): rejects with std::runtime_error, or accepts
// a scene whose every number is finite and within the ranges the reader promises.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <vector>

#include "scene.hpp"

namespace {

void Require(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz: property failed: accepted scene has %s\n", what);
    std::abort();
  }
}

bool Finite(double x) { return std::isfinite(x); }

// What an accepted scene guarantees the model (scene.hpp, scene_parse.cpp ranges).
void CheckAccepted(const smatwin::SceneDef& sc) {
  const auto& sh = sc.shell;
  Require(sh.particles >= 8 && sh.particles <= 256 && sh.particles % 8 == 0, "bad particles");
  Require(Finite(sh.radius) && sh.radius > 0, "non-finite or zero radius");
  Require(Finite(sh.mass) && sh.mass > 0, "non-finite or zero mass");
  Require(Finite(sh.k_stretch) && Finite(sh.b_stretch) && Finite(sh.k_bend) && Finite(sh.b_bend),
          "a non-finite shell parameter");
  const auto& co = sc.coils;
  Require(co.segments >= 1 && co.segments <= 8, "bad segments");
  Require(
      Finite(co.inner_mass) && co.inner_mass > 0 && Finite(co.centre_mass) && co.centre_mass > 0,
      "a non-positive coil mass");
  Require(Finite(co.k) && Finite(co.b) && Finite(co.c) && co.c > 0 && Finite(co.k_memory) &&
              Finite(co.slider_limit) && Finite(co.max_contraction) && Finite(co.d_on) &&
              Finite(co.d_off) && Finite(co.f_max),
          "a non-finite coil parameter");
  Require(co.labels.size() == 8, "labels not 8 long");
  const auto& te = sc.terrain;
  Require(Finite(te.slope) && Finite(te.step_x) && Finite(te.step_height) &&
              Finite(te.step_width) && te.step_width > 0 && Finite(te.profile_x0) &&
              Finite(te.profile_dx) && te.profile_dx > 0 && Finite(te.k) && Finite(te.b) &&
              Finite(te.mu_static) && Finite(te.mu_kinetic) && Finite(te.k_tangent) &&
              Finite(te.b_tangent) && Finite(te.smooth),
          "a non-finite terrain parameter");
  Require(te.mu_kinetic <= te.mu_static, "mu_kinetic above mu_static");
  for (double h : te.profile) Require(Finite(h), "a non-finite profile height");
  if (te.kind == smatwin::TerrainKind::kRough) Require(te.profile.size() >= 2, "short profile");
  Require(Finite(sc.drive.settle) && Finite(sc.drive.duration) && sc.drive.duration > 0,
          "bad drive times");
  const auto& op = sc.options;
  Require(Finite(op.dt) && op.dt > 0, "non-positive dt");
  Require(Finite(op.newton_tol) && op.newton_tol > 0 && op.newton_max_iter >= 1,
          "bad Newton options");
  Require(Finite(op.gravity) && Finite(op.max_penetration) && Finite(op.max_speed) &&
              Finite(op.traj_interval) && op.traj_interval > 0 && Finite(op.settle_drag),
          "a non-finite option");
  Require(Finite(sc.init.x) && Finite(sc.init.angle) && Finite(sc.init.lift),
          "a non-finite init value");
}

}  // namespace

// Input: the scene text; after a NUL byte, each further NUL-separated piece is an override
// line ("table.key = value", as `smatwin run --set`).
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string all(reinterpret_cast<const char*>(data), size);
  const size_t nul = all.find('\0');
  const std::string text = all.substr(0, nul);
  std::vector<std::string> overrides;
  if (nul != std::string::npos) {
    size_t at = nul + 1;
    while (at <= all.size()) {
      const size_t next = all.find('\0', at);
      overrides.push_back(
          all.substr(at, next == std::string::npos ? std::string::npos : next - at));
      if (next == std::string::npos) break;
      at = next + 1;
    }
  }
  try {
    const smatwin::SceneDef sc = smatwin::ParseScene(text, "fuzz.toml", overrides);
    CheckAccepted(sc);
  } catch (const std::runtime_error& e) {
    // The documented rejection: a message naming the file (or the override) first.
    const std::string msg = e.what();
    if (msg.rfind("fuzz.toml", 0) != 0 && msg.rfind("--set ", 0) != 0) {
      std::fprintf(stderr, "fuzz: rejection does not name the file: %s\n", msg.c_str());
      std::abort();
    }
  }
  // Any other exception type escapes and libFuzzer reports it as a crash (std::terminate).
  return 0;
}
