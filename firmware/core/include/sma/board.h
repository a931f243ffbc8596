/* Board definitions as data: channel count, tick rate and names (no code differs per board). */
#ifndef SMA_BOARD_H
#define SMA_BOARD_H

#include <stdint.h>

#include "sma/table.h"

#define SMA_BOARD_NAME_LEN 16u

typedef struct {
  char name[SMA_BOARD_NAME_LEN];   /* reported by identify, NUL-padded */
  uint8_t channel_count;           /* 1..22; a table must have exactly this many channels */
  uint16_t tick_us;                /* board tick; a table must use the same tick_us */
  const char *const *channel_name; /* channel_count labels (connector names), for docs/logs */
} sma_board;

/* The built-in boards: "smadrive-9" (the circular robot, coils A..I) and "smadrive-22". */
const sma_board *sma_board_by_channels(uint8_t channel_count); /* NULL if none */
const sma_board *sma_board_by_name(const char *name);          /* NULL if none */

#endif
