/* The firmware as a library: boot, the scheduling tick (player -> guard -> pins) and the loop. */
#include "sma/firmware.h"

#include <string.h>

#include "hal_pwm.h"
#include "hal_system.h"
#include "hal_uart.h"

#define NO_FALL 0xFFFFu
#define TLM_MAX_EVENTS 32u
#define POLL_MAX_BYTES 512u

uint8_t sma_fw_window(void) {
  const size_t w = hal_uart_rx_capacity() / SMA_WIRE_MAX_IN;
  if (w < 1u) return 1;
  return (uint8_t)(w > SMA_WINDOW_MAX ? SMA_WINDOW_MAX : w);
}

static void all_zero(sma_fw *fw) {
  memset(fw->hi, 0, sizeof fw->hi);
  fw->next_fall = NO_FALL;
  fw->fall_n = fw->fall_i = 0;
}

/* Outputs went low now (stop, fault): report the falling edges of every channel that was high. */
static void outputs_dropped(sma_fw *fw, uint32_t tick) {
  uint8_t c;
  const uint8_t n = fw->board->channel_count;
  for (c = 0; c < n; c++) {
    if (fw->levels & (1u << c)) sma_tlm_push(&fw->tlm, tick, SMA_EV_EDGE, c, 0, 0);
  }
  fw->levels = 0;
  all_zero(fw);
}

static void end_run(sma_fw *fw, uint32_t tick, uint8_t cause) {
  const bool was = fw->running;
  sma_player_stop(&fw->player);
  fw->running = false;
  fw->run_request = 0;
  if (was) sma_tlm_push(&fw->tlm, tick, SMA_EV_RUN, fw->player.pattern, 0, cause);
}

/* The single fault path as seen from the firmware: pins off, latch, stop, report. */
static void fault_now(sma_fw *fw, sma_fault_reason reason, int32_t channel, uint32_t tick) {
  const bool latched = sma_fault_raise(&fw->fault, reason, channel, tick);
  outputs_dropped(fw, tick);
  end_run(fw, tick, SMA_RUN_END_FAULT);
  if (latched) {
    sma_tlm_push(&fw->tlm, tick, SMA_EV_FAULT, channel < 0 ? 0xFFu : (uint8_t)channel,
                 (uint8_t)reason, 0);
  }
}

void sma_fw_fault(sma_fw *fw, sma_fault_reason reason, int32_t channel) {
  const uint32_t cs = hal_critical_enter();
  fault_now(fw, reason, channel, fw->now);
  hal_critical_exit(cs);
}

void sma_fw_stop(sma_fw *fw, uint8_t cause) {
  const uint32_t cs = hal_critical_enter();
  hal_pwm_all_off();
  outputs_dropped(fw, fw->now);
  end_run(fw, fw->now, cause);
  hal_critical_exit(cs);
}

void sma_fw_table_changed(sma_fw *fw, bool new_table) {
  const uint32_t cs = hal_critical_enter();
  uint8_t c;
  fw->have_table = fw->store.active != SMA_STORE_NONE;
  hal_pwm_all_off();
  fw->levels = 0;
  all_zero(fw);
  fw->in_period = 0;
  if (fw->have_table) {
    sma_player_init(&fw->player, &fw->table);
    fw->period_ticks = fw->table.pwm_period_ticks;
    if (!fw->guard_ready) {
      sma_guard_reset(&fw->guard, &fw->table); /* first table since boot: coils at rest */
      fw->guard_ready = true;
    } else if (new_table) {
      /*
       * The coils keep their heat, on-runs and pending cooldowns across a table change: those
       * are physical. Only the budget level is clamped to the new type's burst (its cap).
       */
      for (c = 0; c < fw->table.channel_count; c++) {
        sma_chan_state *st = &fw->guard.ls.ch[c];
        const uint64_t cap =
            (uint64_t)fw->table.coil_types[fw->table.channel_type[c]].budget_burst_ticks * 1000u;
        if (st->level > cap) st->level = (uint32_t)cap;
      }
    }
  } else {
    fw->period_ticks = 0;
  }
  hal_critical_exit(cs);
}

void sma_fw_init(sma_fw *fw, const sma_board *board, uint8_t reset_reason) {
  hal_pwm_all_off();
  memset(fw, 0, sizeof *fw);
  fw->board = board;
  fw->reset_reason = reset_reason;
  sma_fault_init(&fw->fault);
  sma_tlm_init(&fw->tlm);
  sma_rx_init(&fw->rx);
  fw->next_fall = NO_FALL;
  fw->window = sma_fw_window();
  (void)sma_store_boot(&fw->store, &fw->table, board->channel_count, board->tick_us);
  sma_fw_table_changed(fw, false);
  /* A watchdog reset means the loop hung: stay off until the host has looked and cleared. */
  if (reset_reason == HAL_RESET_WATCHDOG) {
    (void)sma_fault_raise(&fw->fault, SMA_FAULT_WATCHDOG, -1, 0);
  }
}

sma_state sma_fw_state(const sma_fw *fw) {
  if (sma_fault_active(&fw->fault)) return SMA_STATE_FAULT;
  return fw->running ? SMA_STATE_RUNNING : SMA_STATE_IDLE;
}

/* Period boundary: player proposes, guard disposes, pins follow, edges are reported. */
static void boundary(sma_fw *fw, uint32_t tick) {
  const sma_table *t = &fw->table;
  const uint8_t n = t->channel_count;
  const uint16_t p = fw->period_ticks;
  sma_guard_result r;
  uint32_t lv = 0;
  uint32_t changed;
  uint8_t c, k = 0;

  if (fw->run_request != 0u && !sma_fault_active(&fw->fault)) {
    fw->run_request = 0;
    if (sma_player_start(&fw->player, fw->run_pattern) == SMA_OK) {
      sma_tlm_push(&fw->tlm, tick, SMA_EV_RUN, fw->run_pattern, 1, 0);
    } else {
      fw->running = false;
    }
  }
  /* fw->hi holds the proposed duties, then (guard, in place) the on-ticks to drive. */
  if (fw->running && !sma_player_next_period(&fw->player, fw->hi, NULL)) {
    end_run(fw, tick, SMA_RUN_END_DONE);
  }
  if (!fw->running) memset(fw->hi, 0, sizeof fw->hi);

  r = sma_guard_period(&fw->guard, t, fw->hi, fw->hi);
  if (r.fault != SMA_OK) {
    fault_now(fw, (sma_fault_reason)r.fault, r.fault_channel, tick);
    return;
  }
  if (sma_fault_active(&fw->fault)) all_zero(fw); /* latched: nothing is driven */
  fw->held_mask = r.held_mask;
  if ((r.hold_started | r.hold_ended) != 0u) {
    for (c = 0; c < n; c++) {
      const uint32_t bit = 1u << c;
      if (r.hold_started & bit) {
        sma_tlm_push(&fw->tlm, tick, SMA_EV_HOLD, c, fw->guard.hold_code[c], 1);
      } else if (r.hold_ended & bit) {
        sma_tlm_push(&fw->tlm, tick, SMA_EV_HOLD, c, fw->guard.hold_code[c], 0);
      }
    }
  }
  hal_pwm_period(fw->hi, n, p);
  /* The channels that fall inside this period, in order of their fall (insertion sort of at
   * most 22): each later tick then costs one compare, not a scan of every channel. */
  for (c = 0; c < n; c++) {
    const uint16_t h = fw->hi[c];
    if (h == 0u) continue;
    lv |= 1u << c;
    if (h < p) {
      uint8_t j = k++;
      while (j > 0u && fw->hi[fw->fall_order[j - 1u]] > h) {
        fw->fall_order[j] = fw->fall_order[j - 1u];
        j--;
      }
      fw->fall_order[j] = c;
    }
  }
  fw->fall_n = k;
  fw->fall_i = 0;
  changed = lv ^ fw->levels;
  if (changed != 0u) {
    for (c = 0; c < n; c++) {
      if (changed & (1u << c)) {
        sma_tlm_push(&fw->tlm, tick, SMA_EV_EDGE, c, (uint8_t)((lv >> c) & 1u), 0);
      }
    }
  }
  fw->levels = lv;
  fw->next_fall = k != 0u ? fw->hi[fw->fall_order[0]] : NO_FALL;
}

/* Inside a period: the channels whose on-time ends at this tick went low (hal_pwm.h). */
static void falls(sma_fw *fw, uint32_t tick) {
  const uint16_t now = fw->in_period;
  while (fw->fall_i < fw->fall_n) {
    const uint8_t c = fw->fall_order[fw->fall_i];
    if (fw->hi[c] != now) break;
    fw->fall_i++;
    if (fw->levels & (1u << c)) {
      fw->levels &= ~(1u << c);
      sma_tlm_push(&fw->tlm, tick, SMA_EV_EDGE, c, 0, 0);
    }
  }
  fw->next_fall = fw->fall_i < fw->fall_n ? fw->hi[fw->fall_order[fw->fall_i]] : NO_FALL;
}

void sma_fw_tick(sma_fw *fw, uint32_t tick) {
  if (fw->ticked && tick != fw->now + 1u && fw->running) {
    fw->now = tick;
    fault_now(fw, SMA_FAULT_TIMING, -1, tick);
  }
  fw->now = tick;
  fw->ticked = true;
  if (fw->ticks_since_poll != 0xFFFFFFFFu) fw->ticks_since_poll++;
  if (fw->running && fw->ticks_since_poll > SMA_LOOP_STALL_TICKS) {
    fault_now(fw, SMA_FAULT_LOOP_STALL, -1, tick);
  }
  if (!fw->have_table || fw->period_ticks == 0u) return;
  if (fw->in_period == 0u) {
    boundary(fw, tick);
  } else if (fw->in_period == fw->next_fall) {
    falls(fw, tick);
  }
  fw->in_period++;
  if (fw->in_period >= fw->period_ticks) fw->in_period = 0;
}

bool sma_fw_output_pending(const sma_fw *fw) {
  return fw->tx_off < fw->tx_len || sma_tlm_pending(&fw->tlm) != 0u;
}

void sma_fw_send(sma_fw *fw, uint8_t type, uint8_t seq, uint16_t plen) {
  size_t n;
  uint8_t *f = fw->io + SMA_IO_SHIFT;
  f[0] = type;
  f[1] = seq;
  f[2] = fw->window;
  n = sma_frame_build(f, plen, fw->io, sizeof fw->io);
  fw->tx_len = (uint16_t)n;
  fw->tx_off = 0;
}

static void flush(sma_fw *fw) {
  if (fw->tx_off < fw->tx_len) {
    fw->tx_off = (uint16_t)(fw->tx_off +
                            hal_uart_write(fw->io + fw->tx_off, (size_t)(fw->tx_len - fw->tx_off)));
  }
  if (fw->tx_off >= fw->tx_len) fw->tx_off = fw->tx_len = 0;
}

static void send_error_frame(sma_fw *fw, uint8_t status, uint8_t seq, int32_t detail) {
  uint8_t *p = SMA_FW_PAYLOAD(fw);
  p[0] = status;
  sma_put32(p + 1, (uint32_t)detail);
  sma_put32(p + 5, 0xFFFFFFFFu);
  sma_put32(p + 9, 0xFFFFFFFFu);
  sma_put32(p + 13, 0xFFFFFFFFu);
  sma_put32(p + 17, 0xFFFFFFFFu);
  sma_fw_send(fw, SMA_MSG_ERROR, seq, 21);
}

static void telemetry(sma_fw *fw) {
  size_t room;
  uint8_t max;
  uint16_t plen;
  /* Only whole frames, and only what the UART takes now: telemetry never blocks a reply. */
  if (fw->tx_len != 0u || sma_tlm_pending(&fw->tlm) == 0u) return;
  room = hal_uart_tx_free();
  if (room < SMA_COBS_MAX(SMA_FRAME_MIN + 3u + SMA_EVENT_SIZE) + 2u) return;
  room -= 2u + (room / 254u); /* COBS overhead and delimiter */
  room = room > SMA_FRAME_MIN + 3u ? room - SMA_FRAME_MIN - 3u : 0u;
  max = (uint8_t)(room / SMA_EVENT_SIZE > TLM_MAX_EVENTS ? TLM_MAX_EVENTS : room / SMA_EVENT_SIZE);
  if (max == 0u) return;
  plen = sma_tlm_take(&fw->tlm, SMA_FW_PAYLOAD(fw), max);
  sma_fw_send(fw, SMA_MSG_TELEMETRY, 0, plen);
  flush(fw);
}

void sma_fw_poll(sma_fw *fw) {
  unsigned budget = POLL_MAX_BYTES;
  hal_wdt_kick();
  fw->ticks_since_poll = 0;
  flush(fw);

  if (fw->running && fw->hb_timeout_ticks != 0u &&
      (uint32_t)(fw->now - fw->hb_last) > fw->hb_timeout_ticks) {
    sma_fw_fault(fw, SMA_FAULT_HEARTBEAT, -1);
  }

  /* One frame at a time: a frame is handled only when the previous reply has left, so the
   * UART ring holds whatever the host sends within its window meanwhile. */
  while (fw->tx_len == 0u && budget-- > 0u) {
    uint8_t b;
    sma_rx_result r;
    if (hal_uart_read(&b, 1) == 0u) break;
    r = sma_rx_feed(&fw->rx, b);
    if (r == SMA_RX_FRAME) {
      sma_cmd_handle(fw, fw->rx.buf, fw->rx.frame_len);
    } else if (r == SMA_RX_ERROR) {
      send_error_frame(fw, fw->rx.error, fw->seq.expected, fw->seq.expected);
    } else {
      continue;
    }
    flush(fw);
  }
  telemetry(fw);
}
