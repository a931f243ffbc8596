// Sphere at rest: left alone in S111 it stays in S111 on three points; the octant and the
// body orientation are detected for other start octants and yaws.
#include <cassert>
#include <cmath>
#include <cstdio>

#include "sphere_test.hpp"

using namespace smatwin;
using namespace smatwin::sphere;

namespace {

void test_left_alone_in_s111_stays() {
  SphereScene sc = sphere_test::Scene({"drive.settle = \"0.5 s\"", "options.dt = \"5 ms\""});
  SphereSimulator sim = sphere_test::Sim(sc);
  sim.Begin(false);
  const Pose p0 = sim.CurrentPose();
  assert(OctantName(p0.octant) == "S111" && p0.three_point);
  Vec3 c0 = sim.CenterOfMass();
  assert(sim.Advance(3.0, sphere_test::AllOff(), true));
  SphereResult r = sim.Finish();
  assert(r.valid);
  Vec3 c1 = sim.CenterOfMass();
  std::printf("  after 3 s: octant %s, three points %d, moved %.3g mm, turned %.3g deg\n",
              OctantName(r.end.octant).c_str(), r.end.three_point, 1e3 * (c1 - c0).norm(),
              r.rotation_deg);
  assert(OctantName(r.end.octant) == "S111" && r.end.three_point);
  assert((c1 - c0).norm() < 0.2e-3 && r.rotation_deg < 0.5);
  // It stands on the ends of the three diagonal coils that bound the octant.
  assert(r.end.contacts.size() == 3);
  for (const char* n : {"A110", "A101", "A011"}) {
    bool found = false;
    for (const auto& c : r.end.contacts) found = found || c == n;
    assert(found);
  }
  std::printf("ok left alone in S111 it stays in S111 on A110, A101, A011\n");
}

void test_octant_detection() {
  for (const char* oct : {"S-1-11", "S1-1-1", "S-11-1", "S11-1"}) {
    for (double yaw : {0.0, 40.0}) {
      char y[64];
      std::snprintf(y, sizeof y, "robot.start_yaw = \"%g deg\"", yaw);
      SphereScene sc = sphere_test::Scene(
          {std::string("robot.start_octant = \"") + oct + "\"", y, "drive.settle = \"0 s\""});
      SphereSimulator sim = sphere_test::Sim(sc);
      sim.Begin(false);
      Pose p = sim.CurrentPose();
      assert(OctantName(p.octant) == oct && p.three_point);
      // The quaternion maps the body's down direction onto world -z.
      Vec3 down = p.q * p.down_body;
      assert((down - Vec3(0, 0, -1)).norm() < 1e-9);
      Vec3 d(p.octant[0], p.octant[1], p.octant[2]);
      assert((p.down_body - d.normalized()).norm() < 1e-9);
    }
  }
  std::printf("ok octant detection for 4 octants and 2 yaws\n");
}

}  // namespace

int main() {
  setvbuf(stdout, nullptr, _IONBF, 0);
  test_left_alone_in_s111_stays();
  test_octant_detection();
  return 0;
}
