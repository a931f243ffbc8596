// Tests of edges.cpp: the table's schedule of edges, the recording readers, the comparison.
#include "edges.hpp"

#include <cassert>
#include <cstdio>
#include <fstream>
#include <stdexcept>

#include "table_writer.hpp"

using namespace smatwin;
using smatwin_test::BuildTable;
using smatwin_test::Pattern;

namespace {

std::vector<uint8_t> g_bytes;

sma_table Table() {
  // A: half duty then off; B: full duty then off; C: quarter duty in step 1; played once.
  Pattern p{"T", {{200, {500, 1000, 0}}, {200, {0, 0, 250}}}, 1};
  g_bytes = BuildTable("ABC", {p});
  sma_table t{};
  sma_error e{};
  assert(sma_table_validate(&t, g_bytes.data(), static_cast<uint32_t>(g_bytes.size()), &e) ==
         SMA_OK);
  return t;
}

std::string Write(const std::string& name, const std::string& text) {
  std::string path = "/tmp/smatwin-test-edges-" + name;
  std::ofstream(path) << text;
  return path;
}

void schedule_rises_at_the_boundary_and_falls_after_hi_ticks() {
  sma_table t = Table();
  std::vector<Edge> e = ScheduleEdges(t, 0, 1, 100000);
  std::vector<Edge> want = {{1, 0, 1},   {1, 1, 1},   {51, 0, 0},  {101, 0, 1}, {151, 0, 0},
                            {201, 1, 0}, {201, 2, 1}, {226, 2, 0}, {301, 2, 1}, {326, 2, 0}};
  assert(e == want);
}

void schedule_stops_at_until() {
  sma_table t = Table();
  std::vector<Edge> e = ScheduleEdges(t, 0, 1, 151);
  assert(e.size() == 5 && e.back().tick == 151);
}

void identical_edges_match() {
  sma_table t = Table();
  std::vector<Edge> e = ScheduleEdges(t, 0, 1, 400);
  EdgeDiff d = CompareEdges(e, e, 400, EndMode::kNatural, 3);
  assert(d.match && d.compared == e.size());
}

void a_moved_edge_is_the_first_difference() {
  sma_table t = Table();
  std::vector<Edge> e = ScheduleEdges(t, 0, 1, 400);
  std::vector<Edge> seen = e;
  seen[4].tick = 152;  // A falls one tick late in the second period
  EdgeDiff d = CompareEdges(e, seen, 400, EndMode::kNatural, 3);
  assert(!d.match && d.index == 4);
  assert(d.expected == (Edge{151, 0, 0}) && d.seen == (Edge{152, 0, 0}));
  assert(d.Message().find("expected tick 151 channel 0 level 0") != std::string::npos);
}

void a_missing_edge_is_reported_as_no_edge() {
  sma_table t = Table();
  std::vector<Edge> e = ScheduleEdges(t, 0, 1, 400);
  std::vector<Edge> seen(e.begin(), e.end() - 1);
  EdgeDiff d = CompareEdges(e, seen, 400, EndMode::kNatural, 3);
  assert(!d.match && d.index == e.size() - 1 && d.has_expected && !d.has_seen);
}

void a_cut_ends_every_high_channel_at_the_end_tick() {
  sma_table t = Table();
  std::vector<Edge> e = ScheduleEdges(t, 0, 1, 120);  // A and B high at 120
  std::vector<Edge> seen = e;
  seen.push_back({120, 0, 0});
  seen.push_back({120, 1, 0});
  assert(CompareEdges(e, seen, 120, EndMode::kCut, 3).match);
  assert(CompareEdges(e, seen, 120, EndMode::kEither, 3).match);
  assert(!CompareEdges(e, seen, 120, EndMode::kNatural, 3).match);
  assert(!CompareEdges(e, e, 120, EndMode::kCut, 3).match);
}

void edges_within_a_tick_are_compared_by_channel() {
  std::vector<Edge> a = {{5, 0, 1}, {5, 2, 1}}, b = {{5, 2, 1}, {5, 0, 1}};
  assert(CompareEdges(a, b, 5, EndMode::kNatural, 3).match);
}

void jsonl_recordings_give_edges_start_and_end() {
  std::string p =
      Write("rec.jsonl",
            "{\"type\": \"header\", \"format\": \"smadrive-telemetry\", \"version\": 1, "
            "\"board\": \"smatwin-9\", \"channels\": 9, \"table_crc\": \"0x0000ABCD\", "
            "\"pattern\": \"BF\"}\n"
            "{\"type\": \"event\", \"seq\": 0, \"tick\": 957, \"t_s\": 0.0957, "
            "\"kind\": \"run\", \"channel\": 0, \"a\": 1, \"b\": 0}\n"
            "{\"type\": \"event\", \"seq\": 1, \"tick\": 957, \"t_s\": 0.0957, "
            "\"kind\": \"edge\", \"channel\": 1, \"a\": 1, \"b\": 0, \"level\": 1}\n"
            "{\"type\": \"event\", \"seq\": 2, \"tick\": 1200, \"t_s\": 0.12, "
            "\"kind\": \"edge\", \"channel\": 1, \"a\": 0, \"b\": 0, \"level\": 0}\n"
            "{\"type\": \"event\", \"seq\": 3, \"tick\": 1200, \"t_s\": 0.12, "
            "\"kind\": \"run\", \"channel\": 0, \"a\": 0, \"b\": 1}\n");
  Recording r = ReadRecording(p);
  assert(r.format == "jsonl" && r.board == "smatwin-9" && r.channels == 9);
  assert(r.table_crc == "0x0000ABCD" && r.pattern == "BF");
  assert(r.has_start && r.start_tick == 957 && r.has_end && r.end_tick == 1200);
  assert(r.end_cause == 1 && r.edges.size() == 2 && r.edges[1] == (Edge{1200, 1, 0}));
}

void csv_recordings_read_like_jsonl() {
  std::string p = Write("rec.csv",
                        "# type: header\n# board: smadrive-9\n# table_crc: 0x12345678\n"
                        "seq,tick,t_s,kind,channel,a,b\n0,11,0.001100,run,0,1,0\n"
                        "1,11,0.001100,edge,4,1,0\n2,50,0.005000,lost,255,0,0\n");
  Recording r = ReadRecording(p);
  assert(r.format == "csv" && r.board == "smadrive-9" && r.table_crc == "0x12345678");
  assert(r.has_start && r.start_tick == 11 && r.edges.size() == 1 && r.edges[0].channel == 4);
  assert(r.lost == 50);
}

void traces_are_tick_channel_level_lines() {
  Recording r = ReadRecording(Write("trace.txt", "1 1 1\n1 5 1\n6001 1 0\n"));
  assert(r.format == "trace" && r.edges.size() == 3 && !r.has_start && r.last_tick == 6001);
}

void a_malformed_line_names_file_and_line() {
  try {
    ReadRecording(Write("bad.txt", "1 1 1\n2 x 0\n"));
    assert(false);
  } catch (const std::runtime_error& e) {
    assert(std::string(e.what()).find("bad.txt:2:") != std::string::npos);
  }
}

}  // namespace

int main() {
  schedule_rises_at_the_boundary_and_falls_after_hi_ticks();
  schedule_stops_at_until();
  identical_edges_match();
  a_moved_edge_is_the_first_difference();
  a_missing_edge_is_reported_as_no_edge();
  a_cut_ends_every_high_channel_at_the_end_tick();
  edges_within_a_tick_are_compared_by_channel();
  jsonl_recordings_give_edges_start_and_end();
  csv_recordings_read_like_jsonl();
  traces_are_tick_channel_level_lines();
  a_malformed_line_names_file_and_line();
  std::puts("test_edges: 11 passed");
  return 0;
}
