/* Per-channel limit state machine shared by the validator's run check and the board's guard. */
#ifndef SMA_LIMITS_H
#define SMA_LIMITS_H

#include <stdbool.h>
#include <stdint.h>

#include "sma/table.h"

/* One channel's guard state (spec section 4.1). */
typedef struct {
  uint32_t on_run;
  uint32_t off_run;
  uint32_t need_cool;
  uint32_t level;
  uint32_t heat;
  uint8_t thermal_hold; /* run time only: held until heat <= resume (not part of the check) */
} sma_chan_state;

typedef struct {
  sma_chan_state ch[SMA_MAX_CHANNELS];
} sma_limits_state;

/* Result of evaluating one proposed period. */
typedef struct {
  sma_err code;       /* first breach in spec order, SMA_OK if none */
  int32_t channel;    /* channel of that breach, -1 for E_CHANNELS_ON */
  uint32_t held_mask; /* run time: channels held off this period (cooldown, budget, thermal) */
  uint32_t fault_mask;
} sma_limits_verdict;

/* Rest state for every channel of the table. */
void sma_limits_reset(sma_limits_state *s, const sma_table *t);

/* hi = floor(P * duty / 1000) for a duty in per mille. */
uint32_t sma_duty_hi_ticks(const sma_table *t, uint16_t duty_pm);

/* Check a proposed period (duty per channel) against the state without changing it. */
sma_limits_verdict sma_limits_check(const sma_limits_state *s, const sma_table *t,
                                    const uint16_t *duty_pm);

/* Advance the state by one period with the duties actually driven (held channels as 0). */
void sma_limits_advance(sma_limits_state *s, const sma_table *t, const uint16_t *driven_pm);

#endif
