/* Pattern player: the schedule of a stored table, one PWM period at a time (no I/O, no clock). */
#ifndef SMA_PLAYER_H
#define SMA_PLAYER_H

#include <stdbool.h>
#include <stdint.h>

#include "sma/table.h"

typedef struct {
  const sma_table *table;
  uint8_t pattern;       /* pattern being played */
  uint16_t step;         /* step within the pattern, 0-based */
  uint16_t rep;          /* completed repetitions of the pattern */
  uint32_t periods_left; /* periods left in the current step, including the next one */
  uint32_t period;       /* periods played since start */
  bool running;
} sma_player;

void sma_player_init(sma_player *p, const sma_table *t);

/*
 * Start `pattern` at its first step; the next call to next_period plays its first period.
 * Returns SMA_E_PATTERN_COUNT (player unchanged) if there is no such pattern or no table.
 */
sma_err sma_player_start(sma_player *p, uint8_t pattern);

/* Stop at once; the next period proposes all channels off. */
void sma_player_stop(sma_player *p);

/*
 * Duties for the next PWM period into duty_pm[channel_count] and advance by one period.
 * Returns true if the period belongs to the run; false (all duties 0) once the pattern has
 * ended (end_action off) or when stopped. `entered_step0` (may be NULL) is set when this
 * period is the first of step 0, i.e. the start of a repetition.
 */
bool sma_player_next_period(sma_player *p, uint16_t *duty_pm, bool *entered_step0);

#endif
