// Test support tool: writes the synthetic tables the twin's tests play (no Python needed).
#include <cstdio>
#include <string>

#include "table_writer.hpp"

using namespace smatwin_test;

// BF at 0.6 s for 8 steps (two cycles, 4.8 s), then all off.
static Pattern BfOnce() {
  Pattern p = ShiftPattern("bf_twice", "BF", 0.6);
  p.repeat = 1;
  return p;
}

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: smatwin_mktable OUTDIR\n");
    return 2;
  }
  const std::string dir = argv[1];
  // Crawls at a few step intervals, plus rest, all-on, one coil pulses and the Fig. 8 jump.
  for (double step : {0.2, 0.3, 0.6, 1.0}) {
    char name[64];
    std::snprintf(name, sizeof name, "/test-crawl-%.1f.bin", step);
    WriteFile(dir + name,
              BuildTable("ABCDEFGHI",
                         {ShiftPattern("BF", "BF", step), ShiftPattern("BG", "BG", step),
                          ShiftPattern("BFG", "BFG", step), ShiftPattern("ABE", "ABE", step)}));
  }
  WriteFile(dir + "/test-misc.bin",
            BuildTable("ABCDEFGHI",
                       {StepsPattern("rest", {""}, {1.0}, 0),
                        StepsPattern("all_on", {"ABCDEFGHI", ""}, {30.0, 1.0}, 1),
                        StepsPattern("all_on_8", {"ABCDEFGH", ""}, {30.0, 1.0}, 1),
                        StepsPattern("pulse_A", {"A", ""}, {1.0, 5.0}, 0),
                        StepsPattern("pulse_C", {"C", ""}, {1.0, 5.0}, 0),
                        StepsPattern("half_A", {"A", ""}, {1.0, 5.0}, 0, "ABCDEFGHI", 500),
                        StepsPattern("jump_fig8", {"ADEF", "ADEFI", "I", ""}, {4, 3, 20, 25}, 1),
                        StepsPattern("jump_short", {"ADEF", "ADEFI", "I", ""}, {1, 1, 1, 3}, 1),
                        BfOnce()}));
  return 0;
}
