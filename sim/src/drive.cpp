// Coil drive: validates a table with sma_table_validate and plays it with sma_player and the
// board's guard (sma_limits), turning each PWM period into intervals of constant drive.
#include "drive.hpp"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <iterator>
#include <stdexcept>

namespace smatwin {

void Drive::Load(const std::string& path, const std::string& pattern, bool average_pwm,
                 bool guard) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error(path + ": cannot open table file");
  bytes_.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  sma_error err{};
  sma_err rc =
      sma_table_validate(&table_, bytes_.data(), static_cast<uint32_t>(bytes_.size()), &err);
  if (rc != SMA_OK) {
    throw std::runtime_error(path + ": table refused: " + sma_err_name(rc) + " (offset " +
                             std::to_string(err.offset) + ", pattern " +
                             std::to_string(err.pattern) + ", step " + std::to_string(err.step) +
                             ", channel " + std::to_string(err.channel) + ")");
  }
  pattern_ = -1;
  std::string known;
  for (int p = 0; p < table_.pattern_count; ++p) {
    std::string name(sma_pattern_name(&table_, static_cast<uint8_t>(p)));
    known += (p ? ", " : "") + name;
    if (name == pattern) pattern_ = p;
  }
  if (pattern_ < 0)
    throw std::runtime_error(path + ": no pattern \"" + pattern + "\" (table has: " + known + ")");
  average_ = average_pwm;
  guard_ = guard;
  tick_s_ = table_.tick_us * 1e-6;
  period_s_ = tick_s_ * table_.pwm_period_ticks;
  names_.clear();
  driven_.assign(table_.channel_count, false);
  for (int c = 0; c < table_.channel_count; ++c)
    names_.emplace_back(sma_channel_name(&table_, static_cast<uint8_t>(c)));
  const sma_pattern& pat = table_.patterns[pattern_];
  repeats_ = pat.repeat == 0;
  min_step_s_ = 1e30;
  for (int s = 0; s < pat.step_count; ++s)
    min_step_s_ =
        std::min(min_step_s_,
                 tick_s_ * sma_step_duration(&table_, static_cast<uint16_t>(pat.first_step + s)));
  for (int s = 0; s < pat.step_count; ++s)
    for (int c = 0; c < table_.channel_count; ++c)
      if (sma_step_duty(&table_, static_cast<uint16_t>(pat.first_step + s),
                        static_cast<uint8_t>(c)))
        driven_[c] = true;
  sma_player_init(&player_, &table_);
}

void Drive::Start() {
  sma_player_start(&player_, static_cast<uint8_t>(pattern_));
  sma_limits_reset(&limits_, &table_);
  ended_ = false;
  periods_ = 0;
  prev_step_ = -1;
  nsub_ = isub_ = 0;
}

void Drive::NextPeriod() {
  uint16_t duty[SMA_MAX_CHANNELS] = {0};
  const bool was_running = player_.running;
  const int step = was_running ? player_.step : -2;
  const bool step_start =
      step != prev_step_ ||
      (was_running &&
       player_.periods_left ==
           sma_step_duration(&table_,
                             static_cast<uint16_t>(table_.patterns[pattern_].first_step + step)) /
               table_.pwm_period_ticks);
  prev_step_ = step;
  bool running = sma_player_next_period(&player_, duty, nullptr);
  if (!running) ended_ = true;
  ++periods_;
  const int nc = table_.channel_count;
  if (guard_) {
    sma_limits_verdict v = sma_limits_check(&limits_, &table_, duty);
    if (v.fault_mask) {
      if (fault_periods_++ == 0)
        warnings_.push_back(std::string("guard fault ") + sma_err_name(v.code) + " on channel " +
                            std::to_string(v.channel) + ": all coils off for the period");
      for (int c = 0; c < nc; ++c) duty[c] = 0;
    } else if (v.held_mask) {
      if (held_periods_++ == 0)
        warnings_.push_back(std::string("guard held a coil (") + sma_err_name(v.code) + ")");
      for (int c = 0; c < nc; ++c)
        if ((v.held_mask >> c) & 1u) duty[c] = 0;
    }
    sma_limits_advance(&limits_, &table_, duty);
  }
  const uint32_t P = table_.pwm_period_ticks;
  std::array<uint32_t, SMA_MAX_CHANNELS> hi{};
  for (int c = 0; c < nc; ++c) hi[c] = sma_duty_hi_ticks(&table_, duty[c]);
  nsub_ = isub_ = 0;
  if (average_) {
    DriveInterval iv;
    iv.duration = period_s_;
    for (int c = 0; c < nc; ++c) iv.on[c] = static_cast<double>(hi[c]) / P;
    iv.step_start = step_start;
    subs_[nsub_++] = iv;
    return;
  }
  // Edges: every channel is high for hi ticks from the period start.
  std::array<uint32_t, SMA_MAX_CHANNELS + 2> edges{};
  int ne = 0;
  edges[ne++] = 0;
  for (int c = 0; c < nc; ++c)
    if (hi[c] > 0 && hi[c] < P) edges[ne++] = hi[c];
  edges[ne++] = P;
  std::sort(edges.begin(), edges.begin() + ne);
  for (int k = 0; k + 1 < ne; ++k) {
    if (edges[k + 1] == edges[k]) continue;
    DriveInterval iv;
    iv.duration = (edges[k + 1] - edges[k]) * tick_s_;
    for (int c = 0; c < nc; ++c) iv.on[c] = hi[c] > edges[k] ? 1.0 : 0.0;
    iv.step_start = step_start && nsub_ == 0;
    subs_[nsub_++] = iv;
  }
}

DriveInterval Drive::Next() {
  if (isub_ >= nsub_) NextPeriod();
  return subs_[isub_++];
}

std::vector<std::string> Drive::TakeWarnings() {
  std::vector<std::string> w;
  w.swap(warnings_);
  if (held_periods_ > 1)
    w.push_back("guard held coils in " + std::to_string(held_periods_) + " periods");
  if (fault_periods_ > 1)
    w.push_back("guard faulted in " + std::to_string(fault_periods_) + " periods");
  held_periods_ = fault_periods_ = 0;
  return w;
}

}  // namespace smatwin
