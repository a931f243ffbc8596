/* Pattern player: tick-exact schedule of a parsed table at PWM-period granularity. */
#include "sma/player.h"

#include <string.h>

/* Periods of a pattern's step `step` (index within the pattern). */
static uint32_t step_periods(const sma_table *t, const sma_pattern *pat, uint16_t step) {
  return sma_step_duration(t, (uint16_t)(pat->first_step + step)) / t->pwm_period_ticks;
}

void sma_player_init(sma_player *p, const sma_table *t) {
  memset(p, 0, sizeof *p);
  p->table = t;
  p->running = false;
}

sma_err sma_player_start(sma_player *p, uint8_t pattern) {
  const sma_table *t = p->table;
  if (t == NULL || pattern >= t->pattern_count) return SMA_E_PATTERN_COUNT;
  p->pattern = pattern;
  p->step = 0;
  p->rep = 0;
  p->period = 0;
  p->periods_left = step_periods(t, &t->patterns[pattern], 0);
  /* A parsed table has no empty step; refuse to run rather than loop on one. */
  p->running = p->periods_left > 0u;
  return p->running ? SMA_OK : SMA_E_STEP_DURATION;
}

void sma_player_stop(sma_player *p) { p->running = false; }

bool sma_player_next_period(sma_player *p, uint16_t *duty_pm, bool *entered_step0) {
  const sma_table *t = p->table;
  const sma_pattern *pat;
  uint16_t gs;
  uint8_t c;
  if (entered_step0 != NULL) *entered_step0 = false;
  if (t == NULL) return false;
  if (!p->running) {
    for (c = 0; c < t->channel_count; c++) duty_pm[c] = 0;
    return false;
  }
  pat = &t->patterns[p->pattern];
  gs = (uint16_t)(pat->first_step + p->step);
  for (c = 0; c < t->channel_count; c++) duty_pm[c] = sma_step_duty(t, gs, c);
  if (entered_step0 != NULL) {
    *entered_step0 = p->step == 0u && p->periods_left == step_periods(t, pat, 0);
  }
  if (p->period != 0xFFFFFFFFu) p->period++;
  p->periods_left--;
  if (p->periods_left == 0u) {
    p->step++;
    if (p->step >= pat->step_count) {
      p->step = 0;
      if (p->rep != 0xFFFFu) p->rep++; /* saturates; only finite patterns compare it */
      if (pat->repeat != 0u && p->rep >= pat->repeat) {
        p->running = false; /* end_action 0: all channels off from the next period on */
        return true;
      }
    }
    p->periods_left = step_periods(t, pat, p->step);
  }
  return true;
}
