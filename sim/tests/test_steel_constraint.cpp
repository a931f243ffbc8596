// Tests of the spring-steel ring and of options.stretch = "constraint" (edge-length projection).
#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "forces.hpp"
#include "model.hpp"
#include "scene.hpp"
#include "sim.hpp"
#include "twin_test.hpp"

using namespace smatwin;
using namespace smatwin_test;

namespace {

const std::string kSteel = std::string(SMATWIN_SCENES) + "/steel-fig8.toml";

// The shipped steel scene (docs/model-steel.md) on a synthetic test table.
SceneDef Steel(const std::string& pattern, std::vector<std::string> sets) {
  sets.insert(sets.begin(),
              {"drive.table = \"" + std::string(SMATWIN_TEST_TABLES) + "/test-misc.bin\"",
               "drive.pattern = \"" + pattern + "\""});
  return LoadScene(kSteel, sets);
}

std::string Stretch(const char* mode) { return std::string("options.stretch = \"") + mode + "\""; }

std::string ErrorOf(const std::string& text) {
  try {
    ParseScene(text, "scene.toml");
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

double TotalEnergy(const EnergySample& e) { return e.kinetic + e.gravity + e.elastic; }

void test_stretch_option_default_and_bad_values_name_the_key() {
  const std::string base = "[drive]\ntable = \"t.bin\"\npattern = \"BF\"\n[options]\n";
  assert(ParseScene(base, "scene.toml").options.stretch == StretchMode::kSpring);
  assert(ParseScene(base + "stretch = \"constraint\"\n", "scene.toml").options.stretch ==
         StretchMode::kConstraint);
  std::string e = ErrorOf(base + "stretch = \"rigid\"\n");
  std::printf("  %s\n", e.c_str());
  assert(e ==
         "scene.toml:5: options.stretch: expected \"spring\" or \"constraint\", got \"rigid\"");
  e = ErrorOf(base + "stretch = 1\n");
  assert(e == "scene.toml:5: options.stretch: expected a string");
  e = ErrorOf(base + "constraint_tol = \"0 m\"\n");
  assert(e.find("scene.toml:5: options.constraint_tol: value \"0 m\" is out of range") == 0);
  e = ErrorOf(base + "constraint_tol = 1e-9\n");
  assert(e.find("options.constraint_tol: expected \"20 mm\"") != std::string::npos);
  e = ErrorOf(base + "constraint_max_iter = 0\n");
  assert(e.find("options.constraint_max_iter: expected an integer in 1..100") != std::string::npos);
  // The steel shell's E A / l (1.8e7 N/m) is accepted; the shipped scenes load.
  assert(LoadScene(kSteel).shell.k_stretch > 1e7);
  assert(LoadScene(std::string(SMATWIN_SCENES) + "/steel-fig19.toml").drive.pattern ==
         "jump_fig19");
  std::printf("ok stretch option\n");
}

// One projection of a randomly disturbed ring: every edge back within the tolerance, no edge
// stretching rate left, and the impulses (pairs along the edges) change neither the linear
// momentum nor the centre of mass; the velocity step keeps the angular momentum too.
void test_projection_restores_lengths_and_conserves_momentum() {
  SceneDef sc = Steel("rest", {Stretch("constraint")});
  const std::vector<std::string> ch = {"A", "B", "C", "D", "E", "F", "G", "H", "I"};
  Model m = CompileModel(sc, ch, std::vector<bool>(9, true));
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 1.0);
  Vec q = m.q0, v = Vec::Zero(2 * m.n);
  for (int d = 0; d < 2 * m.n; ++d) q[d] += 1e-3 * noise(rng), v[d] = 0.5 * noise(rng);
  auto momentum = [&](const Vec& x) {
    Vec2 p(0, 0);
    for (int k = 0; k < m.n; ++k) p += m.mass[2 * k] * P(x, k);
    return p;
  };
  auto angular = [&](const Vec& x, const Vec& u) {
    double l = 0;
    for (int k = 0; k < m.n; ++k) {
      Vec2 r = P(x, k), w = P(u, k);
      l += m.mass[2 * k] * (r.x() * w.y() - r.y() * w.x());
    }
    return l;
  };
  StretchProjector proj;
  proj.Resize(static_cast<int>(m.springs.size()));
  const Vec2 c0 = momentum(q), p0 = momentum(v);
  assert(MaxEdgeError(m, q) > 1e-4);  // really disturbed (edges 8.8 mm, noise 1 mm)
  double err = 1;
  int it = proj.Project(m, q, v, 1e-12, 50, &err);
  std::printf("  projection: %d Newton iterations, edge error left %.2e m\n", it, err);
  assert(it > 0 && it <= 10);
  assert(err <= 1e-12 && MaxEdgeError(m, q) <= 1e-12);
  double rate = 0;
  for (const Spring& s : m.springs) {
    Vec2 e = (P(q, s.j) - P(q, s.i)).normalized();
    rate = std::max(rate, std::fabs((P(v, s.j) - P(v, s.i)).dot(e)));
  }
  assert(rate < 1e-12);
  assert((momentum(q) - c0).norm() < 1e-15);  // kg*m: the centre of mass has not moved
  assert((momentum(v) - p0).norm() < 1e-15);  // kg*m/s
  // A velocity step alone: impulses along the current edges keep the angular momentum.
  for (int d = 0; d < 2 * m.n; ++d) v[d] += 0.5 * noise(rng);
  const double l0 = angular(q, v);
  const Vec2 p1 = momentum(v);
  proj.ProjectVelocity(m, q, v);
  std::printf("  velocity step: angular momentum %.3e -> %.3e kg*m^2/s\n", l0, angular(q, v));
  assert(std::fabs(angular(q, v) - l0) < 1e-15 * std::max(1.0, std::fabs(l0)) + 1e-18);
  assert((momentum(v) - p1).norm() < 1e-15);
  std::printf("ok projection\n");
}

// All nine coils at 600 mN pull the ring in from every side: with the constraint every edge
// stays within options.constraint_tol after every step; with the stiff steel spring (E A / l)
// the edges stretch by about F / k, far below a micrometre.
void test_constraint_keeps_edge_lengths_under_load() {
  for (const char* integ : {"implicit_euler", "symplectic_euler"}) {
    const bool ie = std::string(integ) == "implicit_euler";
    RunResult r = Run(Steel(
        "all_on",
        {Stretch("constraint"), std::string("options.integrator = \"") + integ + "\"",
         ie ? "options.dt = \"1 ms\"" : "options.dt = \"25 us\"", "drive.duration = \"2 s\""}));
    Print(integ, r);
    std::printf("  max edge error %.3g m, projection iterations %ld, failures %ld\n",
                r.max_edge_error, r.constraint_iters, r.constraint_failures);
    assert(r.valid && r.chord && r.max_coil_force_mN > 599);
    assert(r.constraint_failures == 0);
    assert(r.max_edge_error <= 1e-9);
  }
  RunResult s = Run(Steel("all_on", {Stretch("spring"), "drive.duration = \"2 s\""}));
  Print("spring", s);
  std::printf("  spring: max edge error %.3g m\n", s.max_edge_error);
  assert(s.valid && s.max_edge_error < 1e-6 && s.constraint_iters == 0);
  std::printf("ok edge lengths under load\n");
}

// Without gravity and far from the ground every force is internal (coils, shell, projection):
// the centre of mass must not move while the coils deform the ring, with both treatments.
void test_internal_forces_keep_the_centre_of_mass() {
  for (const char* mode : {"spring", "constraint"}) {
    RunResult r = Run(
        Steel("all_on", {Stretch(mode), "options.gravity = \"0 m/s^2\"", "init.lift = \"0.5 m\"",
                         "drive.settle = \"0 s\"", "drive.duration = \"2 s\""}));
    Print(mode, r);
    double dx = r.com_end[0] - r.com_start[0], dy = r.com_end[1] - r.com_start[1];
    std::printf("  %s: centre of mass moved %.3g m while the coils pulled\n", mode,
                std::hypot(dx, dy));
    assert(r.valid && r.max_coil_force_mN > 599);
    assert(std::hypot(dx, dy) < 1e-9);
  }
  std::printf("ok centre of mass\n");
}

// On a flat (an edge at the bottom, half a pitch turned) the stiff ring at rest stays at rest:
// no drift from 2 s to 6 s and no energy growth, with both treatments.
void test_steel_ring_at_rest_stays_at_rest() {
  for (const char* mode : {"spring", "constraint"}) {
    const std::vector<std::string> sets = {Stretch(mode), "init.angle = \"5.625 deg\"",
                                           "options.dt = \"2 ms\""};
    std::vector<std::string> s2 = sets, s6 = sets;
    s2.push_back("drive.duration = \"2 s\"");
    s6.push_back("drive.duration = \"6 s\"");
    RunResult early = Run(Steel("rest", s2)), r = Run(Steel("rest", s6));
    Print(mode, r);
    double drift = std::hypot(r.com_end[0] - early.com_end[0], r.com_end[1] - early.com_end[1]);
    double e_first = TotalEnergy(r.energy.front()), e_max = e_first;
    for (const EnergySample& e : r.energy) e_max = std::max(e_max, TotalEnergy(e));
    std::printf("  %s: drift 2-6 s %.3g um, energy growth %.3g nJ\n", mode, 1e6 * drift,
                1e9 * (e_max - e_first));
    assert(r.valid);
    assert(drift < 1e-6);
    assert(e_max - e_first < 1e-9);
  }
  std::printf("ok at rest\n");
}

// Hard cases with both treatments: all nine coils switched on at once and a drop from 50 mm.
// Valid runs, no deep penetration, and the drop does not bounce higher than it fell.
void test_hard_cases_stay_stable_with_both_treatments() {
  for (const char* mode : {"spring", "constraint"}) {
    RunResult all = Run(Steel("all_on", {Stretch(mode), "drive.duration = \"3 s\""}));
    Print(mode, all);
    assert(all.valid && all.max_penetration_mm < 1.0);
    RunResult drop = Run(Steel("rest", {Stretch(mode), "init.lift = \"50 mm\"",
                                        "drive.settle = \"0 s\"", "drive.duration = \"1.5 s\""}));
    Print(mode, drop);
    std::printf("  %s drop: rise above the start %.3f mm, clearance %.2f mm, penetration %.3f mm\n",
                mode, drop.jump_height_mm, drop.clearance_mm, drop.max_penetration_mm);
    assert(drop.valid && drop.max_penetration_mm < 2.0);
    assert(drop.jump_height_mm < 1e-6);                  // never above the release height
    assert(std::fabs(drop.com_end[1] - 0.0446) < 2e-3);  // landed, resting near R
  }
  std::printf("ok hard cases\n");
}

}  // namespace

int main() {
  setvbuf(stdout, nullptr, _IONBF, 0);
  test_stretch_option_default_and_bad_values_name_the_key();
  test_projection_restores_lengths_and_conserves_momentum();
  test_constraint_keeps_edge_lengths_under_load();
  test_internal_forces_keep_the_centre_of_mass();
  test_steel_ring_at_rest_stays_at_rest();
  test_hard_cases_stay_stable_with_both_treatments();
  return 0;
}
