// Tests of ground contact: the normal force never pulls, static friction holds on a 20 degree
// slope when mu_s > tan(20 deg), kinetic friction sets the sliding acceleration otherwise.
#include <cassert>
#include <cmath>
#include <cstdio>

#include "forces.hpp"
#include "model.hpp"
#include "scene.hpp"

using namespace smatwin;

namespace {

Model SlopeModel(double mu_s, double mu_k, double slope_deg) {
  char text[512];
  std::snprintf(text, sizeof text,
                "[drive]\ntable = \"x.bin\"\npattern = \"p\"\n[terrain]\nkind = \"slope\"\n"
                "slope = \"%g deg\"\nmu_static = %g\nmu_kinetic = %g\n",
                slope_deg, mu_s, mu_k);
  SceneDef sc = ParseScene(text, "contact.toml");
  return CompileModel(sc, {"A"}, {true});
}

// One particle (P0) on the terrain, the others lifted out of reach: explicit steps with gravity.
struct Particle {
  Vec q, v;
  std::vector<Anchor> anchors;
};

Particle Place(const Model& m, double along) {
  Particle p;
  p.q = m.q0;
  for (int i = 0; i < m.n; ++i) p.q[2 * i + 1] += 1.0;  // everything far above the ground
  TerrainSample ts = m.terrain.At(along);
  // At the depth where the normal force carries the weight's normal component, at rest.
  const TerrainDef& td = m.terrain.def();
  double w = m.mass[0] * 9.81 * ts.n.y();
  double depth = std::sqrt(2 * td.smooth * w / td.k);
  if (depth > td.smooth) depth = w / td.k + 0.5 * td.smooth;
  Vec2 x = Vec2(along, ts.h) - depth * ts.n;
  p.q.segment<2>(0) = x;
  p.v = Vec::Zero(2 * m.n);
  p.anchors.assign(m.n_shell, Anchor());
  for (int i = 0; i < m.n_shell; ++i) p.anchors[i].a = P(p.q, i);
  return p;
}

void Step(const Model& m, Particle& p, double h) {
  Vec f = Vec::Zero(2 * m.n);
  ForceOut out;
  out.f = &f;
  ContactForces(m, p.q, p.v, p.anchors, true, out);
  double mass = m.mass[0];
  Vec2 a = f.segment<2>(0) / mass + Vec2(0, -9.81);
  p.v.segment<2>(0) += h * a;
  p.q.segment<2>(0) += h * p.v.segment<2>(0);
  UpdateAnchors(m, p.q, p.v, p.anchors);
}

void test_normal_force_never_pulls() {
  Model m = SlopeModel(0.5, 0.3, 0.0);
  Particle p = Place(m, 0.0);
  p.q[1] = -1e-4;  // 0.1 mm deep
  p.v[1] = 2.0;    // leaving fast: k*depth + b*rate < 0
  Vec f = Vec::Zero(2 * m.n);
  ForceOut out;
  out.f = &f;
  ContactForces(m, p.q, p.v, p.anchors, true, out);
  std::printf("  fast separation: normal force %.3g N (spring alone would give %.3g N)\n", f[1],
              1000 * 1e-4);
  assert(f[1] == 0.0);
  p.v[1] = -0.01;  // pressing in: it pushes
  f.setZero();
  ContactForces(m, p.q, p.v, p.anchors, true, out);
  assert(f[1] > 0.0);
  std::printf("ok never pulls\n");
}

// On 20 degrees, tan = 0.364: mu_s = 0.5 holds the particle (creep below 1 um in 1 s);
// mu_s = mu_k = 0.3 lets it slide at g (sin - 0.3 cos).
void test_stick_and_slip_on_20_degrees() {
  const double h = 2e-6;
  Model stick = SlopeModel(0.5, 0.3, 20.0);
  Particle p = Place(stick, 0.0);
  Vec2 x0 = P(p.q, 0);
  for (int k = 0; k < 200000; ++k) Step(stick, p, h);  // 0.4 s
  double moved = (P(p.q, 0) - x0).norm();
  std::printf("  mu_s 0.5: moved %.3g um in 0.4 s\n", 1e6 * moved);
  assert(moved < 2e-6);

  Model slip = SlopeModel(0.3, 0.3, 20.0);
  p = Place(slip, 0.0);
  for (int k = 0; k < 50000; ++k) Step(slip, p, h);  // 0.1 s to reach steady sliding
  TerrainSample ts = slip.terrain.At(p.q[0]);
  double v1 = P(p.v, 0).dot(ts.t);
  for (int k = 0; k < 100000; ++k) Step(slip, p, h);  // 0.2 s more
  double v2 = P(p.v, 0).dot(ts.t);
  double acc = (v2 - v1) / 0.2;
  double th = 20.0 * M_PI / 180.0;
  double expect = -9.81 * (std::sin(th) - 0.3 * std::cos(th));
  std::printf("  mu 0.3: acceleration along the slope %.4f m/s^2, Coulomb %.4f m/s^2\n", acc,
              expect);
  assert(std::fabs(acc - expect) < 0.02 * std::fabs(expect));
  std::printf("ok stick-slip\n");
}

// Step and rough terrains: heights and normals of the piecewise-linear profile.
void test_step_and_rough_terrain_profiles() {
  SceneDef sc = ParseScene(
      "[drive]\ntable = \"x.bin\"\npattern = \"p\"\n[terrain]\nkind = \"step\"\n"
      "step_x = \"30 mm\"\nstep_height = \"4 mm\"\nstep_width = \"2 mm\"\n",
      "step.toml");
  Terrain t;
  t.Build(sc.terrain);
  assert(t.At(0.0).h == 0.0 && t.At(0.0).n.y() == 1.0);
  assert(std::fabs(t.At(0.05).h - 0.004) < 1e-15);
  TerrainSample face = t.At(0.030);
  assert(std::fabs(face.h - 0.002) < 1e-12);
  assert(face.n.x() < -0.8);  // the face looks back toward the approaching ring
  sc = ParseScene(
      "[drive]\ntable = \"x.bin\"\npattern = \"p\"\n[terrain]\nkind = \"rough\"\n"
      "profile = [\"0 mm\", \"1 mm\", \"0 mm\"]\nprofile_x0 = \"0 mm\"\n"
      "profile_dx = \"10 mm\"\n",
      "rough.toml");
  t.Build(sc.terrain);
  assert(std::fabs(t.At(0.005).h - 0.0005) < 1e-15);
  assert(std::fabs(t.At(0.015).h - 0.0005) < 1e-15);
  assert(t.At(0.005).n.x() < 0 && t.At(0.015).n.x() > 0);
  std::printf("ok terrain profiles\n");
}

}  // namespace

int main() {
  setvbuf(stdout, nullptr, _IONBF, 0);
  test_normal_force_never_pulls();
  test_stick_and_slip_on_20_degrees();
  test_step_and_rough_terrain_profiles();
  return 0;
}
