// Sphere geometry: particle counts, shared axial points, coil lengths, masses, and the ring
// stiffness calibration (in-plane and out-of-plane against the Kirchhoff strip ring).
#include <cassert>
#include <cmath>
#include <cstdio>

#include "sphere/sphere_hinge.hpp"
#include "sphere_test.hpp"

using namespace smatwin;
using namespace smatwin::sphere;

namespace {

void test_counts_and_sharing() {
  SphereScene sc = sphere_test::Scene();
  SphereModel m = CompileSphere(sc, SphereChannelNames(), {});
  assert(m.n_shell == 90);         // 3 * 32 - 6 shared axial points
  assert(m.n == 90 + 1 + 22 * 2);  // shell, centre, two inner particles per coil
  assert(m.coils.size() == 22 && m.segs.size() == 66);
  for (int k = 0; k < 6; ++k) {
    int rings = 0;
    for (int r = 0; r < 3; ++r)
      for (int p : m.ring[r]) rings += p == m.axial[k];
    assert(rings == 2);  // every axial point is shared by exactly two rings
  }
  // The 12 diagonal points lie on exactly one ring each, at 45 degrees between axial points.
  int diagonals = 0;
  for (const SphereCoil& c : m.coils) {
    if (c.chord) continue;
    const int nz = (c.dir[0] != 0) + (c.dir[1] != 0) + (c.dir[2] != 0);
    if (nz != 2) continue;
    ++diagonals;
    int rings = 0;
    for (int r = 0; r < 3; ++r)
      for (int j = 0; j < m.N; ++j)
        if (m.ring[r][j] == c.end0) rings++, assert(j % (m.N / 8) == 0 && j % (m.N / 4) != 0);
    assert(rings == 1);
  }
  assert(diagonals == 12);
  std::printf("ok 90 shell particles, axial points shared by two rings, 12 diagonals\n");
}

void test_coil_lengths_and_channels() {
  SphereScene sc = sphere_test::Scene();
  SphereModel m = CompileSphere(sc, SphereChannelNames(), {});
  for (size_t k = 0; k < m.coils.size(); ++k) {
    const SphereCoil& c = m.coils[k];
    assert(std::fabs(c.length - 0.045) < 1e-9);  // spokes and jump chords: 45 mm
    assert(c.name == SphereChannelNames()[k] && c.channel == static_cast<int>(k));
  }
  // The jump square: B10-1 from the end of A10-1 to the end of A01-1.
  const SphereCoil& b = m.coils[18];
  assert(b.name == "B10-1" && b.end0 == m.PointAt(1, 0, -1) && b.end1 == m.PointAt(0, 1, -1));
  double mt = 0;
  for (double x : m.pmass) mt += x;
  assert(std::fabs(mt - 5e-3) < 1e-6);  // 5 g in all (the budget in docs/model-sphere.md)
  // A driven channel without a coil is refused, naming the channel.
  bool threw = false;
  try {
    CompileSphere(sc, {"A100", "X9"}, {true, true});
  } catch (const std::exception& e) {
    threw = std::string(e.what()).find("\"X9\"") != std::string::npos;
  }
  assert(threw);
  std::printf("ok coils 45 mm, wired by channel name, 5 g\n");
}

// Energy of the hinges of ring C1 (x-y) for a displacement field, relative to rest.
double RingEnergy(const SphereModel& m, double W, bool out_of_plane) {
  const double R = m.scene.rings.radius;
  Vec q = m.q0;
  // Body coordinates for the whole shell (the hinges' axis term reads the poles off ring C1).
  for (int p = 0; p < m.n_shell; ++p) q.segment<3>(3 * p) = m.body0.segment<3>(3 * p);
  for (int j = 0; j < m.N; ++j) {  // body coordinates: ring C1 of the undeformed robot
    const double p = 2 * M_PI * j / m.N;
    Vec3 x(R * std::cos(p), R * std::sin(p), 0);
    if (out_of_plane) {
      x.z() += W * std::cos(2 * p);
    } else {  // inextensional in-plane mode 2: u_r = W cos 2p, u_t = -W/2 sin 2p
      x += W * std::cos(2 * p) * Vec3(std::cos(p), std::sin(p), 0) -
           0.5 * W * std::sin(2 * p) * Vec3(-std::sin(p), std::cos(p), 0);
    }
    q.segment<3>(3 * m.ring[0][j]) = x;
  }
  double e = 0;
  for (const Hinge& h : m.hinges) {
    if (h.ring != 0) continue;
    double th, ps;
    HingeAngles(m, q, h, &th, &ps);
    e += 0.5 * m.k_in * (th - h.theta0) * (th - h.theta0) + 0.5 * m.k_out * ps * ps;
  }
  return e;
}

void test_ring_stiffness_matches_the_strip() {
  SphereScene sc = sphere_test::Scene();
  SphereModel m = CompileSphere(sc, SphereChannelNames(), {});
  const double R = sc.rings.radius, W = 1e-4 * R;
  // Kirchhoff: in-plane mode 2, (pi / 2 R^3) EI (n^2 - 1)^2 W^2.
  const double kin = M_PI / (2 * R * R * R) * m.ei_in * 9 * W * W;
  const double ein = RingEnergy(m, W, false);
  const double kout =
      M_PI / (2 * R * R * R) * m.ei_out * m.gj * 4 * 9 / (m.ei_out + 4 * m.gj) * W * W;
  const double eout = RingEnergy(m, W, true);
  std::printf("  mode 2 in-plane %.4g J (Kirchhoff %.4g), out-of-plane %.4g J (Kirchhoff %.4g)\n",
              ein, kin, eout, kout);
  assert(std::fabs(ein / kin - 1) < 0.05);
  assert(std::fabs(eout / kout - 1) < 0.01);
  assert(eout > 3 * ein);  // the strip ring is stiffer out of its plane
  // Without the out-of-plane term the hinge gives the saddle (almost) no stiffness.
  SphereScene iso = sphere_test::Scene({"rings.out_of_plane = 0.0"});
  SphereModel mi = CompileSphere(iso, SphereChannelNames(), {});
  assert(RingEnergy(mi, W, true) < 0.01 * eout);
  std::printf("ok ring stiffness: in-plane and out-of-plane modes match the strip ring\n");
}

}  // namespace

int main() {
  setvbuf(stdout, nullptr, _IONBF, 0);
  test_counts_and_sharing();
  test_coil_lengths_and_channels();
  test_ring_stiffness_matches_the_strip();
  return 0;
}
