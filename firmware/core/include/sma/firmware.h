/* The firmware as a library: one context struct, init, the scheduling tick and the main loop. */
#ifndef SMA_FIRMWARE_H
#define SMA_FIRMWARE_H

#include <stdbool.h>
#include <stdint.h>

#include "sma/board.h"
#include "sma/fault.h"
#include "sma/guard.h"
#include "sma/player.h"
#include "sma/proto.h"
#include "sma/store.h"
#include "sma/table.h"
#include "sma/telemetry.h"

#define SMA_FW_VERSION_MAJOR 0u
#define SMA_FW_VERSION_MINOR 1u
#define SMA_FW_VERSION_PATCH 0u

/* Watchdog timeout every port starts (hal_system.h): longer than a flash sector erase. */
#define SMA_WDT_TIMEOUT_MS 3000u
/* The tick faults a run if the main loop has not run for this many ticks (100 ms at 100 us). */
#define SMA_LOOP_STALL_TICKS 1000u

#define SMA_IO_SHIFT 4u
/* Where a reply's payload is built (see sma_fw.io). */
#define SMA_FW_PAYLOAD(fw) ((fw)->io + SMA_IO_SHIFT + SMA_FRAME_HDR)

typedef enum { SMA_STATE_IDLE = 0, SMA_STATE_RUNNING = 1, SMA_STATE_FAULT = 2 } sma_state;

typedef struct {
  const sma_board *board;
  uint8_t reset_reason;

  /* active table (read in place from flash) and what plays it: tick context owns these
   * while running; the main loop changes them only inside critical sections */
  sma_table table;
  bool have_table;
  sma_player player;
  sma_guard guard;
  bool guard_ready; /* guard state belongs to a table (reset at the first one since boot) */
  sma_fault fault;
  uint16_t hi[SMA_MAX_CHANNELS]; /* on-ticks of the current period (proposed duties before) */
  uint8_t fall_order[SMA_MAX_CHANNELS]; /* channels with 0 < hi < P, by ascending hi */
  uint8_t fall_n;                       /* entries in fall_order */
  uint8_t fall_i;                       /* next entry to fall */
  uint16_t period_ticks;                /* P of the active table; 0 without a table */
  uint16_t in_period;                   /* ticks since the current period began */
  uint16_t next_fall;                   /* hi of fall_order[fall_i], 0xFFFF if none */
  uint32_t levels;                      /* channel levels as commanded, bit c = channel c */
  uint32_t held_mask;
  uint32_t now; /* number of the last tick seen */
  bool ticked;  /* at least one tick seen */
  volatile uint32_t ticks_since_poll;
  volatile uint8_t run_request; /* 0 none, 1 start `run_pattern` at the next boundary */
  uint8_t run_pattern;
  bool running; /* a run is being played (or requested) */

  /* heartbeat (main loop) */
  uint16_t hb_timeout_ms;
  uint32_t hb_timeout_ticks;
  uint32_t hb_last;

  /* link (main loop) */
  sma_store store;
  sma_tlm tlm;
  sma_rx rx;
  sma_seqfilter seq;
  uint8_t window;
  /* One buffer for output: a frame is built at io + SMA_IO_SHIFT and COBS-encoded in place to
   * io (the encoder's output never overtakes its input, proto.h); then io[tx_off..tx_len) are
   * the wire bytes the UART has not taken yet. */
  uint8_t io[SMA_IO_SHIFT + SMA_FRAME_MAX_OUT + 2u];
  uint16_t tx_len;
  uint16_t tx_off;
} sma_fw;

/* Boot: read both slots, pick the active table, all channels off, fault WATCHDOG latched if
 * the reset was a watchdog reset. `board` must outlive fw. */
void sma_fw_init(sma_fw *fw, const sma_board *board, uint8_t reset_reason);

/* The scheduling tick: called once per board tick with its number (tick context). */
void sma_fw_tick(sma_fw *fw, uint32_t tick);

/* One main-loop pass: kick the watchdog, process received bytes, heartbeat, send replies and
 * telemetry. Never blocks. */
void sma_fw_poll(sma_fw *fw);

/* State for status and tests. */
sma_state sma_fw_state(const sma_fw *fw);

/* True when the firmware has output waiting (reply or telemetry): a virtual-time port holds
 * time while this is true, so nothing is lost in virtual time. */
bool sma_fw_output_pending(const sma_fw *fw);

/* Command dispatcher (cmd.c): handle one received, CRC-checked frame (type, seq, aux, payload
 * in frame[0..len)) and queue the reply. Used by sma_fw_poll; exposed for tests. */
void sma_cmd_handle(sma_fw *fw, const uint8_t *frame, uint16_t len);

/* Queue the frame whose payload (plen bytes) is at SMA_FW_PAYLOAD(fw) for transmission (the tx
 * buffer must be empty: sma_fw_poll only handles a frame then). */
void sma_fw_send(sma_fw *fw, uint8_t type, uint8_t seq, uint16_t plen);

/* Main-loop commands that change what the tick does (critical sections inside). */
void sma_fw_stop(sma_fw *fw, uint8_t cause);
void sma_fw_fault(sma_fw *fw, sma_fault_reason reason, int32_t channel);
/* The active table changed (after an upload, new_table) or was found at boot: rebind player
 * and guard. The guard starts from rest with the first table since boot and otherwise keeps
 * each coil's state (heat, cooldown), clamping only the budget to the new burst. */
void sma_fw_table_changed(sma_fw *fw, bool new_table);

/* Window the board advertises: frames the host may have unacknowledged (firmware.c). */
uint8_t sma_fw_window(void);

#endif
