// Test support: writes small v1 pattern tables (permissive limits) without the Python compiler.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace smatwin_test {

struct Step {
  uint32_t duration_ticks;
  std::vector<uint16_t> duty;  // per channel, per mille
};
struct Pattern {
  std::string name;
  std::vector<Step> steps;
  uint16_t repeat = 0;  // 0 = forever
};

// Channels are named by `names` (e.g. "ABCDEFGHI"), one coil type with limits that never bind.
std::vector<uint8_t> BuildTable(const std::string& names, const std::vector<Pattern>& patterns,
                                uint16_t tick_us = 100, uint16_t pwm_ticks = 100);

// The paper's shifted crawl: `base` coils on in step 0, each later step shifted by one label
// along the ring "ABCDEFGH"; 8 steps of step_s each, full duty.
Pattern ShiftPattern(const std::string& name, const std::string& base, double step_s,
                     const std::string& names = "ABCDEFGHI", uint16_t duty = 1000);
// Explicit steps: each entry is the set of coils on ("" = none) for its duration.
Pattern StepsPattern(const std::string& name, const std::vector<std::string>& on,
                     const std::vector<double>& durations_s, uint16_t repeat,
                     const std::string& names = "ABCDEFGHI", uint16_t duty = 1000);

void WriteFile(const std::string& path, const std::vector<uint8_t>& bytes);

}  // namespace smatwin_test
