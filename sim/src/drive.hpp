// Coil drive: a compiled v1 table played by the firmware's own validator, player and guard.
#pragma once

#include <array>
#include <string>
#include <vector>

extern "C" {
#include "sma/limits.h"
#include "sma/player.h"
#include "sma/table.h"
}

namespace smatwin {

// A stretch of time over which every channel's drive is constant: `on[c]` is 1 (high), 0
// (low) or, with PWM averaging, the high fraction of each period.
struct DriveInterval {
  double duration = 0.0;  // s
  std::array<double, SMA_MAX_CHANNELS> on{};
  bool step_start = false;  // first interval of a pattern step
};

class Drive {
 public:
  // Reads and validates the table (sma_table_validate) and finds the pattern. Throws with
  // the validator's error name and location.
  void Load(const std::string& path, const std::string& pattern, bool average_pwm, bool guard);

  // Starts the pattern; the following intervals come from the player, period by period.
  void Start();
  // Next interval of constant drive (within one PWM period; the caller merges).
  DriveInterval Next();

  const std::vector<std::string>& channel_names() const { return names_; }
  const std::vector<bool>& driven() const { return driven_; }
  double period_s() const { return period_s_; }
  // Shortest step of the loaded pattern (s) and whether it repeats until stopped (a crawl);
  // 0 and false before Load.
  double min_step_s() const { return min_step_s_; }
  bool repeats() const { return repeats_; }
  bool ended() const { return ended_; }
  int periods() const { return periods_; }
  uint32_t table_crc() const { return table_.crc; }
  std::vector<std::string> TakeWarnings();

 private:
  void NextPeriod();

  std::vector<uint8_t> bytes_;
  sma_table table_{};
  sma_player player_{};
  sma_limits_state limits_{};
  int pattern_ = -1;
  bool average_ = false;
  bool guard_ = true;
  bool ended_ = false;
  int periods_ = 0;
  int prev_step_ = -1;
  double tick_s_ = 1e-4;
  double period_s_ = 0.01;
  double min_step_s_ = 0.0;
  bool repeats_ = false;
  std::vector<std::string> names_;
  std::vector<bool> driven_;
  std::array<DriveInterval, SMA_MAX_CHANNELS + 1> subs_{};
  int nsub_ = 0, isub_ = 0;
  std::vector<std::string> warnings_;
  int held_periods_ = 0, fault_periods_ = 0;
};

}  // namespace smatwin
