/* Built-in board definitions: the 9-channel circular robot board and the 22-channel board. */
#include "sma/board.h"

#include <string.h>

static const char *const names9[9] = {"A", "B", "C", "D", "E", "F", "G", "H", "I"};

static const char *const names22[22] = {
    "CH0",  "CH1",  "CH2",  "CH3",  "CH4",  "CH5",  "CH6",  "CH7",  "CH8",  "CH9",  "CH10",
    "CH11", "CH12", "CH13", "CH14", "CH15", "CH16", "CH17", "CH18", "CH19", "CH20", "CH21"};

static const sma_board boards[2] = {
    {"smadrive-9", 9, 100, names9},
    {"smadrive-22", 22, 100, names22},
};

const sma_board *sma_board_by_channels(uint8_t channel_count) {
  size_t i;
  for (i = 0; i < sizeof boards / sizeof boards[0]; i++) {
    if (boards[i].channel_count == channel_count) return &boards[i];
  }
  return NULL;
}

const sma_board *sma_board_by_name(const char *name) {
  size_t i;
  for (i = 0; i < sizeof boards / sizeof boards[0]; i++) {
    if (strncmp(boards[i].name, name, SMA_BOARD_NAME_LEN) == 0) return &boards[i];
  }
  return NULL;
}
