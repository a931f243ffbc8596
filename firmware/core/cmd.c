/* Command dispatcher: sequence filter, one handler per message type, replies and their cache. */
#include <string.h>

#include "hal_system.h"
#include "hal_uart.h"
#include "sma/firmware.h"

#define P(fw) SMA_FW_PAYLOAD(fw)
#define ERR_LEN 21u

/* Error reply body: status, then offset, pattern, step, channel, period (i32, -1 = n/a). */
static uint16_t put_error(uint8_t *p, uint8_t status, const sma_error *e, int32_t detail) {
  p[0] = status;
  sma_put32(p + 1, (uint32_t)(e != NULL ? e->offset : detail));
  sma_put32(p + 5, (uint32_t)(e != NULL ? e->pattern : -1));
  sma_put32(p + 9, (uint32_t)(e != NULL ? e->step : -1));
  sma_put32(p + 13, (uint32_t)(e != NULL ? e->channel : -1));
  sma_put32(p + 17, (uint32_t)(e != NULL ? e->period : -1));
  return ERR_LEN;
}

static uint16_t status_only(uint8_t *p, uint8_t status) {
  if (status != SMA_S_OK) return put_error(p, status, NULL, -1);
  p[0] = SMA_S_OK;
  return 1;
}

static void put_slot(uint8_t *p, const sma_slot_info *s) {
  p[0] = s->valid;
  sma_put32(p + 1, s->sequence);
  sma_put32(p + 5, s->length);
  sma_put32(p + 9, s->crc);
}

static uint16_t do_connect(sma_fw *fw, uint8_t *p) {
  p[0] = SMA_S_OK;
  p[1] = SMA_PROTO_VERSION;
  p[2] = fw->window;
  sma_put16(p + 3, SMA_BLOCK_MAX);
  sma_put16(p + 5, SMA_PAYLOAD_MAX_OUT);
  return 7;
}

static uint16_t do_identify(sma_fw *fw, uint8_t *p) {
  const sma_table *t = &fw->table;
  const bool have = fw->have_table;
  uint16_t n = 68;
  uint8_t c;
  memset(p, 0, 68);
  p[0] = SMA_S_OK;
  p[1] = SMA_PROTO_VERSION;
  p[2] = SMA_FW_VERSION_MAJOR;
  p[3] = SMA_FW_VERSION_MINOR;
  p[4] = SMA_FW_VERSION_PATCH;
  memcpy(p + 5, fw->board->name, SMA_BOARD_NAME_LEN);
  p[21] = fw->board->channel_count;
  p[22] = fw->window;
  sma_put16(p + 23, fw->board->tick_us);
  sma_put16(p + 25, SMA_BLOCK_MAX);
  sma_put32(p + 27, sma_store_max_table());
  p[31] = fw->store.active;
  p[32] = fw->reset_reason;
  put_slot(p + 33, &fw->store.slot[0]);
  put_slot(p + 46, &fw->store.slot[1]);
  if (!have) return n;
  sma_put32(p + 59, t->crc);
  sma_put16(p + 63, t->pwm_period_ticks);
  p[65] = t->max_channels_on;
  p[66] = t->coil_type_count;
  p[67] = t->pattern_count;
  for (c = 0; c < t->channel_count; c++) p[n++] = t->channel_type[c];
  /* The limits in force, byte for byte as stored (pattern-table.md section 2.2). */
  memcpy(p + n, t->bytes + SMA_TABLE_HEADER_SIZE,
         (size_t)t->coil_type_count * SMA_TABLE_COIL_TYPE_SIZE);
  n = (uint16_t)(n + t->coil_type_count * SMA_TABLE_COIL_TYPE_SIZE);
  return n;
}

static uint16_t do_status(sma_fw *fw, uint8_t *p) {
  const uint8_t n = fw->board->channel_count;
  uint32_t cs;
  uint8_t c;
  p[0] = SMA_S_OK;
  cs = hal_critical_enter(); /* one consistent snapshot of what the tick owns */
  p[1] = (uint8_t)sma_fw_state(fw);
  p[2] = fw->fault.reason;
  p[3] = (uint8_t)fw->fault.channel;
  sma_put32(p + 4, fw->fault.tick);
  sma_put16(p + 8, fw->fault.count);
  p[10] = fw->running ? fw->player.pattern : 0xFFu;
  sma_put16(p + 11, fw->player.step);
  sma_put16(p + 13, fw->player.rep);
  sma_put32(p + 15, fw->player.period);
  sma_put32(p + 19, fw->now);
  sma_put32(p + 23, fw->levels);
  sma_put32(p + 27, fw->held_mask);
  for (c = 0; c < n; c++) {
    sma_put32(p + 50 + 4u * c, fw->have_table ? fw->guard.ls.ch[c].heat : 0u);
    p[50 + 4u * n + c] = (fw->held_mask >> c) & 1u ? fw->guard.hold_code[c] : 0u;
  }
  hal_critical_exit(cs);
  sma_put32(p + 31, hal_uart_rx_dropped());
  sma_put16(p + 35, fw->tlm.head);
  sma_put32(p + 37, fw->tlm.lost_total);
  p[41] = fw->tlm.enabled;
  sma_put16(p + 42, fw->hb_timeout_ms);
  p[44] = fw->store.uploading;
  sma_put32(p + 45, fw->store.up_written);
  p[49] = n;
  return (uint16_t)(50u + 5u * n);
}

static uint16_t do_upload_begin(sma_fw *fw, const uint8_t *in, uint8_t *p) {
  uint8_t slot = SMA_STORE_NONE;
  uint8_t st;
  if (fw->running) return status_only(p, SMA_S_BUSY);
  st = sma_store_begin(&fw->store, sma_get32(in), sma_get32(in + 4), &slot);
  if (st != SMA_S_OK) return status_only(p, st);
  p[0] = SMA_S_OK;
  p[1] = slot;
  return 2;
}

static uint16_t do_upload_block(sma_fw *fw, const uint8_t *in, uint16_t len, uint8_t *p) {
  uint32_t next = 0;
  const uint8_t st = sma_store_block(&fw->store, sma_get32(in), in + 4, (uint32_t)len - 4u, &next);
  if (st != SMA_S_OK) return put_error(p, st, NULL, (int32_t)next);
  p[0] = SMA_S_OK;
  sma_put32(p + 1, next);
  return 5;
}

static uint16_t do_upload_end(sma_fw *fw, uint8_t *p) {
  sma_error err;
  uint8_t st;
  uint32_t cs;
  if (!fw->store.uploading) return status_only(p, SMA_S_STATE);
  /* The table view is scratch during verification: the tick must not use it meanwhile. */
  cs = hal_critical_enter();
  fw->have_table = false;
  hal_critical_exit(cs);
  st = sma_store_end(&fw->store, &fw->table, fw->board->channel_count, fw->board->tick_us, &err);
  sma_fw_table_changed(fw, st == SMA_S_OK);
  if (st != SMA_S_OK) return put_error(p, st, &err, -1);
  p[0] = SMA_S_OK;
  p[1] = fw->store.active;
  sma_put32(p + 2, fw->table.crc);
  sma_put32(p + 6, fw->store.slot[fw->store.active].sequence);
  return 10;
}

static bool name_eq(const char *field, const uint8_t *name, uint16_t len) {
  uint16_t i;
  if (len == 0u || len >= SMA_PATTERN_NAME_LEN) return false;
  for (i = 0; i < len; i++) {
    if ((uint8_t)field[i] != name[i]) return false;
  }
  return field[len] == '\0';
}

static uint16_t do_run(sma_fw *fw, const uint8_t *in, uint16_t len, uint8_t *p) {
  uint8_t idx = 0xFFu;
  uint32_t cs;
  if (!fw->have_table) return status_only(p, SMA_S_NO_TABLE);
  if (fw->store.uploading) return status_only(p, SMA_S_BUSY);
  if (in[0] != 0xFFu) {
    if (len != 1u || in[0] >= fw->table.pattern_count) return status_only(p, SMA_S_PATTERN);
    idx = in[0];
  } else {
    uint8_t i;
    uint16_t nl = (uint16_t)(len - 1u);
    while (nl > 0u && in[nl] == 0u) nl--; /* NUL padding allowed */
    for (i = 0; i < fw->table.pattern_count; i++) {
      if (name_eq(sma_pattern_name(&fw->table, i), in + 1, nl)) idx = i;
    }
    if (idx == 0xFFu) return status_only(p, SMA_S_PATTERN);
  }
  cs = hal_critical_enter();
  if (sma_fault_active(&fw->fault)) {
    hal_critical_exit(cs);
    return status_only(p, SMA_S_FAULTED);
  }
  /* Takes effect at the next period boundary; a run in progress is replaced there. */
  fw->run_pattern = idx;
  fw->run_request = 1;
  fw->running = true;
  fw->hb_last = fw->now;
  hal_critical_exit(cs);
  p[0] = SMA_S_OK;
  p[1] = idx;
  return 2;
}

static uint16_t do_clear(sma_fw *fw, uint8_t *p) {
  uint32_t cs = hal_critical_enter();
  const uint8_t reason = fw->fault.reason;
  const bool cleared = sma_fault_clear(&fw->fault);
  if (cleared) sma_tlm_push(&fw->tlm, fw->now, SMA_EV_FAULT_CLEAR, 0xFFu, reason, 0);
  hal_critical_exit(cs);
  p[0] = SMA_S_OK;
  p[1] = cleared ? 1u : 0u;
  p[2] = reason;
  return 3;
}

static uint16_t do_heartbeat(sma_fw *fw, const uint8_t *in, uint8_t *p) {
  const uint16_t ms = sma_get16(in);
  fw->hb_timeout_ms = ms;
  fw->hb_timeout_ticks =
      (uint32_t)(((uint64_t)ms * 1000u + fw->board->tick_us - 1u) / fw->board->tick_us);
  fw->hb_last = fw->now;
  p[0] = SMA_S_OK;
  return 1;
}

static uint16_t do_telemetry_cfg(sma_fw *fw, const uint8_t *in, uint8_t *p) {
  fw->tlm.enabled = (uint8_t)(in[0] & (SMA_TLM_EDGES | SMA_TLM_EVENTS));
  p[0] = SMA_S_OK;
  sma_put16(p + 1, fw->tlm.head);
  return 3;
}

/* Payload length rule per type: exact length, or a minimum with `var` set. */
static bool length_ok(uint8_t type, uint16_t len) {
  switch (type) {
    case SMA_MSG_CONNECT:
    case SMA_MSG_IDENTIFY:
    case SMA_MSG_STATUS:
    case SMA_MSG_UPLOAD_END:
    case SMA_MSG_STOP:
    case SMA_MSG_ESTOP:
    case SMA_MSG_CLEAR_FAULT:
      return len == 0u;
    case SMA_MSG_UPLOAD_BEGIN:
      return len == 8u;
    case SMA_MSG_UPLOAD_BLOCK:
      return len >= 5u && len <= 4u + SMA_BLOCK_MAX;
    case SMA_MSG_RUN:
      return len >= 1u && len <= 1u + SMA_PATTERN_NAME_LEN;
    case SMA_MSG_HEARTBEAT:
      return len == 2u;
    case SMA_MSG_TELEMETRY_CFG:
      return len == 1u;
    default:
      return true;
  }
}

static bool is_command(uint8_t type) {
  switch (type) {
    case SMA_MSG_CONNECT:
    case SMA_MSG_IDENTIFY:
    case SMA_MSG_STATUS:
    case SMA_MSG_UPLOAD_BEGIN:
    case SMA_MSG_UPLOAD_BLOCK:
    case SMA_MSG_UPLOAD_END:
    case SMA_MSG_RUN:
    case SMA_MSG_STOP:
    case SMA_MSG_ESTOP:
    case SMA_MSG_CLEAR_FAULT:
    case SMA_MSG_HEARTBEAT:
    case SMA_MSG_TELEMETRY_CFG:
      return true;
    default:
      return false;
  }
}

/* Execute one command whose frame passed the sequence filter; returns the reply length. */
static uint16_t execute(sma_fw *fw, uint8_t type, const uint8_t *in, uint16_t len) {
  uint8_t *p = P(fw);
  if (!is_command(type)) return status_only(p, SMA_S_UNKNOWN_TYPE);
  if (!length_ok(type, len)) return status_only(p, SMA_S_BAD_LENGTH);
  switch (type) {
    case SMA_MSG_IDENTIFY:
      return do_identify(fw, p);
    case SMA_MSG_STATUS:
      return do_status(fw, p);
    case SMA_MSG_UPLOAD_BEGIN:
      return do_upload_begin(fw, in, p);
    case SMA_MSG_UPLOAD_BLOCK:
      return do_upload_block(fw, in, len, p);
    case SMA_MSG_UPLOAD_END:
      return do_upload_end(fw, p);
    case SMA_MSG_RUN:
      return do_run(fw, in, len, p);
    case SMA_MSG_STOP:
      sma_fw_stop(fw, SMA_RUN_END_STOP);
      return status_only(p, SMA_S_OK);
    case SMA_MSG_ESTOP:
      sma_fw_fault(fw, SMA_FAULT_ESTOP, -1);
      return status_only(p, SMA_S_OK);
    case SMA_MSG_CLEAR_FAULT:
      return do_clear(fw, p);
    case SMA_MSG_HEARTBEAT:
      return do_heartbeat(fw, in, p);
    case SMA_MSG_TELEMETRY_CFG:
      return do_telemetry_cfg(fw, in, p);
    default:
      return status_only(p, SMA_S_UNKNOWN_TYPE);
  }
}

static void send_error(sma_fw *fw, uint8_t status, int32_t detail) {
  const uint16_t n = put_error(P(fw), status, NULL, detail);
  sma_fw_send(fw, SMA_MSG_ERROR, fw->seq.expected, n);
}

void sma_cmd_handle(sma_fw *fw, const uint8_t *frame, uint16_t len) {
  const uint8_t type = frame[0];
  const uint8_t seq = frame[1];
  const uint8_t *in = frame + SMA_FRAME_HDR;
  const uint16_t plen = (uint16_t)(len - SMA_FRAME_HDR);
  const uint8_t rtype = (uint8_t)(type | SMA_MSG_REPLY);
  const sma_reply_entry *cached = NULL;
  sma_seq_class cls;
  uint16_t n;

  if (type == SMA_MSG_CONNECT) {
    /* Always accepted: it (re)starts the sequence at seq + 1. */
    if (plen != 0u) {
      sma_fw_send(fw, rtype, seq, status_only(P(fw), SMA_S_BAD_LENGTH));
      return;
    }
    sma_seq_reset(&fw->seq, seq);
    n = do_connect(fw, P(fw));
    sma_seq_applied(&fw->seq, seq, rtype, P(fw), n);
    sma_fw_send(fw, rtype, seq, n);
    return;
  }
  cls = fw->seq.connected ? sma_seq_classify(&fw->seq, seq, &cached) : SMA_SEQ_OUT_OF_ORDER;
  if (type == SMA_MSG_ESTOP && cls != SMA_SEQ_NEW) {
    /* Emergency stop is obeyed whatever its sequence number, connected or not. */
    sma_fw_fault(fw, SMA_FAULT_ESTOP, -1);
    sma_fw_send(fw, rtype, seq, status_only(P(fw), SMA_S_OK));
    return;
  }
  if (!fw->seq.connected) {
    send_error(fw, SMA_S_NOT_CONNECTED, -1);
    return;
  }
  if (cls == SMA_SEQ_OUT_OF_ORDER) {
    send_error(fw, SMA_S_SEQ, fw->seq.expected);
    return;
  }
  if (cls == SMA_SEQ_DUP) {
    if (cached->len != 0xFFu) {
      /* Already applied: send the same reply again, do not apply it twice. */
      memcpy(P(fw), cached->payload, cached->len);
      sma_fw_send(fw, cached->type, seq, cached->len);
      return;
    }
    /* Long replies are only those of read-only commands: answering again is harmless. */
    n = execute(fw, type, in, plen);
    sma_fw_send(fw, rtype, seq, n);
    return;
  }
  n = execute(fw, type, in, plen);
  sma_seq_applied(&fw->seq, seq, rtype, P(fw), n);
  sma_fw_send(fw, rtype, seq, n);
}
