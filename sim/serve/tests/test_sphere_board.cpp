// The virtual board with a sphere scene: smatwin-22, the sphere table's edges on schedule, and
// the spherical robot moving under the coils the firmware drives (motion frames).
#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>

#include "board_host.hpp"
#include "edges.hpp"
#include "sphere/sphere_scene.hpp"
#include "twin_board.hpp"

extern "C" {
#include "sma/proto.h"
}

using namespace smatwin;
using namespace smatwin::testing;

namespace {

void a_sphere_run_drives_the_sphere() {
  std::ifstream f(SMATWIN_TABLES_DIR "/sphere.bin", std::ios::binary);
  if (!f) {
    std::puts("skip: sphere.bin not built (target sim_tables)");
    return;
  }
  std::vector<uint8_t> t((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  sphere::SphereScene ss = sphere::LoadSphereScene(SMATWIN_SCENES "/sphere-transition.toml");
  TwinBoardOptions o;
  o.channels = 22;
  o.motion_ticks = 100;
  TwinBoard b(SceneDef(), o, &ss);
  assert(std::string(b.board().name) == "smatwin-22" && b.sphere_robot() != nullptr);
  Host h{b};
  assert(h.Call(SMA_MSG_CONNECT).payload[0] == 0);
  Upload(h, t);
  assert(h.Call(SMA_MSG_TELEMETRY_CFG, {3}).payload[0] == 0);
  assert(h.Call(SMA_MSG_RUN, {0}).payload[0] == 0);  // S111_to_S-1-11
  PumpFor(b, h, 30000);                              // 3 s: step 1 (squash along z) and step 2
  const RunCapture cap = Capture(h.other);
  const std::vector<Edge>& seen = cap.edges;
  const std::vector<MotionSample>& motion = cap.motion;
  const uint32_t start = cap.start;
  sma_table tab{};
  sma_error err{};
  assert(sma_table_validate(&tab, t.data(), static_cast<uint32_t>(t.size()), &err) == SMA_OK);
  std::vector<Edge> want = ScheduleEdges(tab, 0, start, b.now());
  assert(start > 0 && !seen.empty());
  assert(CompareEdges(want, seen, b.now(), EndMode::kNatural, 22).match);
  assert(motion.size() >= 299 && motion.front().force.size() == 22);
  // The coils of the pattern's first step (whatever the pattern source says) pull; the
  // others do not; the robot moves.
  const sma_pattern& pat = tab.patterns[0];
  std::vector<bool> first(22, false);
  for (int c = 0; c < 22; ++c)
    first[c] = sma_step_duty(&tab, pat.first_step, static_cast<uint8_t>(c)) != 0;
  double on_min = 1e9, off_max = 0, moved = 0;
  for (int c = 0; c < 22; ++c) {
    double fc = 0;
    for (size_t i = 0; i < motion.size() && motion[i].tick <= start + 15000; ++i)
      fc = std::max(fc, motion[i].force[c]);
    if (first[c])
      on_min = std::min(on_min, fc);
    else
      off_max = std::max(off_max, fc);
  }
  for (const MotionSample& m : motion)
    moved =
        std::max(moved, std::hypot(m.com_x - motion.front().com_x, m.com_y - motion.front().com_y));
  std::printf(
      "  step-1 coils pull at least %.0f mN, the others at most %.0f mN; COM moved up to "
      "%.2f mm; %d contacts at the end\n",
      1e3 * on_min, 1e3 * off_max, 1e3 * moved, motion.back().contacts);
  assert(on_min > 0.5 && off_max == 0.0 && moved > 0.5e-3 && motion.back().contacts > 0);
  std::puts("ok a sphere run on smatwin-22 drives the sphere's coils by name");
}

void a_sphere_scene_needs_22_channels() {
  sphere::SphereScene ss = sphere::LoadSphereScene(SMATWIN_SCENES "/sphere-transition.toml");
  TwinBoardOptions o;
  o.channels = 9;
  bool threw = false;
  try {
    TwinBoard b(SceneDef(), o, &ss);
  } catch (const std::exception& e) {
    threw = std::string(e.what()).find("22") != std::string::npos;
  }
  assert(threw);
  std::puts("ok a sphere scene on a 9-channel board is refused");
}

}  // namespace

int main() {
  setvbuf(stdout, nullptr, _IONBF, 0);
  a_sphere_scene_needs_22_channels();
  a_sphere_run_drives_the_sphere();
  return 0;
}
