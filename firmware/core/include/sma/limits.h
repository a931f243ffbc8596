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

/*
 * Result of evaluating one proposed period. Each channel's first breach (spec 4.2 order)
 * classifies it (spec 4.4): E_COOLDOWN/E_BUDGET/E_THERMAL hold it, E_DUTY/E_ON_TIME fault.
 * E_CHANNELS_ON is a fault of the whole period: fault_mask then also has every proposed-on bit.
 */
typedef struct {
  sma_err code;        /* first breach in spec order, SMA_OK if none */
  int32_t channel;     /* channel of that breach, -1 for E_CHANNELS_ON */
  uint32_t held_mask;  /* run time: channels held off this period (cooldown, budget, thermal) */
  uint32_t fault_mask; /* channels whose breach is a fault; any bit set = all channels off */
  sma_err fault_code;  /* first fault breach in spec order (the reason to latch), SMA_OK if none */
  int32_t fault_channel;               /* its channel, -1 for E_CHANNELS_ON or none */
  uint8_t chan_code[SMA_MAX_CHANNELS]; /* sma_err of each channel's first breach, 0 if none */
} sma_limits_verdict;

/* Rest state for every channel of the table. */
void sma_limits_reset(sma_limits_state *s, const sma_table *t);

/* hi = floor(P * duty / 1000) for a duty in per mille. */
uint32_t sma_duty_hi_ticks(const sma_table *t, uint16_t duty_pm);

/*
 * Check a proposed period (duty per channel) against the state without changing it. A channel
 * in a thermal hold (thermal_hold != 0) that proposes d > 0 breaches E_THERMAL.
 */
sma_limits_verdict sma_limits_check(const sma_limits_state *s, const sma_table *t,
                                    const uint16_t *duty_pm);

/*
 * Advance the state by one period with the duties actually driven (held channels as 0). Also
 * releases a thermal hold once heat <= heat_resume_mk. It cannot start one (it only sees the
 * driven duties): the run-time guard uses sma_limits_step, which does.
 */
void sma_limits_advance(sma_limits_state *s, const sma_table *t, const uint16_t *driven_pm);

/*
 * The guard's whole period (spec 4.4): check `proposed_pm`, write the duties to drive into
 * driven_pm[channel_count] (all 0 on a fault, 0 for held channels), start a thermal hold for
 * every channel held by E_THERMAL, and advance with the driven duties. Returns the verdict.
 */
sma_limits_verdict sma_limits_step(sma_limits_state *s, const sma_table *t,
                                   const uint16_t *proposed_pm, uint16_t *driven_pm);

#endif
