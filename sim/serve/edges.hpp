// Edge recordings (smadrive record JSON lines / CSV, sma_posix --trace), the table's own
// schedule of edges, and the edge-for-edge comparison of the two (smatwin replay).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

extern "C" {
#include "sma/table.h"
}

namespace smatwin {

struct Edge {
  uint32_t tick = 0;
  int channel = 0;
  int level = 0;
  bool operator==(const Edge& o) const {
    return tick == o.tick && channel == o.channel && level == o.level;
  }
};

struct Recording {
  std::string format;  // "jsonl", "csv" or "trace"
  std::vector<Edge> edges;
  bool has_start = false;  // a RUN started event: its tick is the first period's boundary
  uint32_t start_tick = 0;
  bool has_end = false;  // a RUN ended event
  uint32_t end_tick = 0;
  int end_cause = -1;  // 0 done, 1 stopped, 2 fault
  uint32_t last_tick = 0;
  long lost = 0;  // events the board dropped (LOST events): the recording is incomplete
  int faults = 0;
  // header (jsonl/csv): empty / -1 when absent
  std::string board, table_crc, pattern;
  int channels = -1;
  int ignored_after_end = 0;  // edges after the run ended (not compared)
};

// Reads a recording; format "auto" looks at the first line ('{' jsonl, '#'/"seq," csv, else a
// trace of "tick channel level" lines). Throws with the file, line and what is wrong.
Recording ReadRecording(const std::string& path, const std::string& format = "auto");

// The board's schedule of `pattern` started at boundary tick `start` (sma_player, the guard
// from rest, the PWM rule of pattern-table.md 1): every edge with tick <= until, in board
// order (rises at a boundary, falls inside the period). A finite pattern ends all off.
std::vector<Edge> ScheduleEdges(const sma_table& t, int pattern, uint32_t start, uint32_t until,
                                std::vector<std::string>* notes = nullptr);

// How a recording ends at its last tick T: cut (everything high falls at T: stop, ESTOP, a
// fault, sma_posix exiting), natural (no extra edges at T), or either (unknown).
enum class EndMode { kCut, kNatural, kEither };

struct EdgeDiff {
  bool match = true;
  size_t index = 0;  // of the first differing edge in tick order
  bool has_expected = false, has_seen = false;
  Edge expected, seen;
  size_t compared = 0;        // edges that agreed
  size_t expected_count = 0;  // edges expected up to T (with the end variant compared)
  bool cut = false;           // the end variant compared: everything high falls at T
  std::string Message() const;
};

// Compares expected and seen edges up to tick T; within a tick edges are ordered by channel
// (a channel's own edges keep their order).
EdgeDiff CompareEdges(std::vector<Edge> expected, std::vector<Edge> seen, uint32_t end_tick,
                      EndMode mode, int channels);

}  // namespace smatwin
