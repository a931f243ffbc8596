/* Run-time guard between the player and the pins (spec pattern-table.md section 4.4). */
#ifndef SMA_GUARD_H
#define SMA_GUARD_H

#include <stdbool.h>
#include <stdint.h>

#include "sma/limits.h"
#include "sma/table.h"

typedef struct {
  sma_limits_state ls;
  uint32_t held_mask;                  /* channels held in the previous period */
  uint8_t hold_code[SMA_MAX_CHANNELS]; /* reason of each current hold (sma_err), 0 if none */
} sma_guard;

/* What the guard decided for one period. */
typedef struct {
  sma_err fault; /* E_DUTY, E_ON_TIME or E_CHANNELS_ON: all channels off; else SMA_OK */
  int32_t fault_channel;
  uint32_t held_mask;    /* channels held off this period */
  uint32_t hold_started; /* held now, not held in the previous period (guard event: start) */
  uint32_t hold_ended;   /* held in the previous period, not now (guard event: end) */
} sma_guard_result;

/* Rest state for every channel (a new table, or boot). */
void sma_guard_reset(sma_guard *g, const sma_table *t);

/*
 * One PWM period: check `proposed` (duty per channel) against every limit, write the on-ticks
 * to drive into hi[channel_count] (0 for held channels, all 0 on a fault) and advance the
 * limit state with what is driven. Called every period, also when idle (all zero), so
 * cooldowns and the thermal estimate keep running between runs. `hi` may be `proposed` (the
 * duties are read before any on-tick is written).
 */
sma_guard_result sma_guard_period(sma_guard *g, const sma_table *t, const uint16_t *proposed,
                                  uint16_t *hi);

#endif
