// Tests of the virtual board in-process: the firmware's protocol on the twin's hal, edges on
// the schedule, motion frames, flash in a file.
#include "twin_board.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>

#include "edges.hpp"
#include "board_host.hpp"
#include "table_writer.hpp"

extern "C" {
#include "sma/proto.h"
}

using namespace smatwin;
using namespace smatwin::testing;

namespace {

uint32_t crc_of(const std::vector<uint8_t>& t) {
  uint32_t c;
  std::memcpy(&c, t.data() + t.size() - 4, 4);
  return c;
}

SceneDef Scene() { return LoadScene(std::string(SMATWIN_SCENES) + "/bf-crawl.toml"); }

std::vector<uint8_t> Crawl() {
  return smatwin_test::BuildTable("ABCDEFGHI",
                                  {smatwin_test::ShiftPattern("BF", "BF", 0.3, "ABCDEFGHI")});
}

void identify_names_the_twin_board() {
  TwinBoardOptions o;
  TwinBoard b(Scene(), o);
  Host h{b};
  assert(h.Call(SMA_MSG_CONNECT).payload[0] == 0);
  Frame id = h.Call(SMA_MSG_IDENTIFY);
  assert(id.payload[0] == 0);
  assert(std::string(reinterpret_cast<const char*>(&id.payload[5])) == "smatwin-9");
  assert(id.payload[21] == 9 && id.payload[31] == 0xFF);  // 9 channels, no table yet
}

void a_run_drives_the_scheduled_edges_and_moves_the_robot_forward() {
  TwinBoardOptions o;
  o.motion_ticks = 100;
  TwinBoard b(Scene(), o);
  Host h{b};
  std::vector<uint8_t> t = Crawl();
  assert(h.Call(SMA_MSG_CONNECT).payload[0] == 0);
  Upload(h, t);
  assert(h.Call(SMA_MSG_TELEMETRY_CFG, {3}).payload[0] == 0);
  assert(h.Call(SMA_MSG_RUN, {0}).payload[0] == 0);
  PumpFor(b, h, 30000);  // 3 s
  const RunCapture cap = Capture(h.other);
  const std::vector<Edge>& seen = cap.edges;
  const std::vector<MotionSample>& motion = cap.motion;
  const uint32_t start = cap.start;
  sma_table tab{};
  sma_error err{};
  assert(sma_table_validate(&tab, t.data(), static_cast<uint32_t>(t.size()), &err) == SMA_OK);
  std::vector<Edge> want = ScheduleEdges(tab, 0, start, b.now());
  assert(start > 0 && !seen.empty());
  assert(CompareEdges(want, seen, b.now(), EndMode::kNatural, 9).match);
  // Motion: one frame per 100 ticks, in board time; the crawl moves the centre of mass +x.
  assert(motion.size() >= 299);
  for (size_t i = 1; i < motion.size(); ++i) assert(motion[i].tick == motion[i - 1].tick + 100);
  assert(motion.back().com_x - motion.front().com_x > 0.02);
  assert(motion.back().contacts > 0);
  bool pulled = false;
  for (const MotionSample& m : motion) pulled |= m.force[1] > 0.01;  // coil B (channel 1)
  assert(pulled);
}

void motion_frames_round_trip() {
  MotionSample m;
  m.tick = 123456;
  m.com_x = -0.012345;
  m.com_y = 0.0181;
  m.angle = -3.5;
  m.contacts = 4;
  m.force = {0.0, 0.09, 0.15};
  std::vector<uint8_t> p = EncodeMotion(m);
  assert(p.size() == 18 + 12);
  MotionSample d;
  assert(DecodeMotion(p.data(), p.size(), &d));
  assert(d.tick == m.tick && d.contacts == 4 && std::abs(d.com_x - m.com_x) < 1e-6);
  assert(std::abs(d.angle + 3.5) < 1e-6 && std::abs(d.force[2] - 0.15) < 1e-6);
  assert(!DecodeMotion(p.data(), p.size() - 1, &d));
}

void a_flash_file_keeps_the_table_across_boots() {
  const std::string path = "/tmp/smatwin-test-flash.bin";
  std::remove(path.c_str());
  TwinBoardOptions o;
  o.flash = path;
  std::vector<uint8_t> t = Crawl();
  {
    TwinBoard b(Scene(), o);
    Host h{b};
    assert(h.Call(SMA_MSG_CONNECT).payload[0] == 0);
    Upload(h, t);
  }
  TwinBoard b(Scene(), o);
  assert(b.fw().have_table && b.fw().table.crc == crc_of(t));
}

void the_22_channel_twin_is_smatwin_22() {
  TwinBoardOptions o;
  o.channels = 22;
  TwinBoard b(Scene(), o);
  assert(std::string(b.board().name) == "smatwin-22" && b.board().channel_count == 22);
  assert(b.Sample().force.size() == 22);
}

}  // namespace

int main() {
  identify_names_the_twin_board();
  a_run_drives_the_scheduled_edges_and_moves_the_robot_forward();
  motion_frames_round_trip();
  a_flash_file_keeps_the_table_across_boots();
  the_22_channel_twin_is_smatwin_22();
  std::puts("test_twin_board: 5 passed");
  return 0;
}
