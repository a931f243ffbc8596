/* Run-time guard: every limit of the table, every period, whatever the player proposes. */
#include "sma/guard.h"

#include <string.h>

void sma_guard_reset(sma_guard *g, const sma_table *t) {
  sma_limits_reset(&g->ls, t);
  g->held_mask = 0;
  memset(g->hold_code, 0, sizeof g->hold_code);
}

sma_guard_result sma_guard_period(sma_guard *g, const sma_table *t, const uint16_t *proposed,
                                  uint16_t *hi) {
  sma_guard_result r;
  uint16_t driven[SMA_MAX_CHANNELS];
  sma_limits_verdict v;
  uint8_t c;
  const uint8_t n = t->channel_count;

  /* Check, hold and advance in one call so the run-time state matches the validator's. */
  v = sma_limits_step(&g->ls, t, proposed, driven);
  r.fault = v.fault_mask != 0u ? v.fault_code : SMA_OK;
  r.fault_channel = v.fault_mask != 0u ? v.fault_channel : -1;
  r.held_mask = v.fault_mask != 0u ? 0u : v.held_mask;
  for (c = 0; c < n; c++) {
    const uint32_t bit = 1u << c;
    /* On a fault everything is off (driven is all zero already); keep hi consistent. */
    hi[c] = v.fault_mask != 0u ? 0u : (uint16_t)sma_duty_hi_ticks(t, driven[c]);
    if (r.held_mask & bit) g->hold_code[c] = v.chan_code[c];
  }
  r.hold_started = r.held_mask & ~g->held_mask;
  r.hold_ended = g->held_mask & ~r.held_mask;
  /* hold_code of an ended hold stays until the next hold starts: the end event reports it. */
  g->held_mask = r.held_mask;
  return r;
}
