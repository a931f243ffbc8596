/* A host on the fake UART for the core's tests: sends frames, parses the board's replies. */
#ifndef SMA_FAKE_HOST_H
#define SMA_FAKE_HOST_H

#include "fake_hal.h"
#include "sma/firmware.h"
#include "sma/proto.h"

typedef struct {
  uint8_t type, seq, aux;
  uint16_t len;
  uint8_t p[SMA_PAYLOAD_MAX_OUT];
} host_frame;

#define HOST_MAX_FRAMES 4096
static host_frame host_rx[HOST_MAX_FRAMES];
static int host_rx_n;
static size_t host_tx_parsed;
static unsigned host_bad;

/* Wire bytes of a frame (for tests that corrupt or split them). */
static size_t host_wire(uint8_t type, uint8_t seq, const void *payload, size_t plen, uint8_t *out,
                        size_t cap) {
  uint8_t f[SMA_FRAME_MAX_IN + 64];
  f[0] = type;
  f[1] = seq;
  f[2] = 0;
  if (plen) memcpy(f + 3, payload, plen);
  return sma_frame_build(f, plen, out, cap);
}

static void host_send(uint8_t type, uint8_t seq, const void *payload, size_t plen) {
  uint8_t w[SMA_WIRE_MAX_IN + 64];
  const size_t n = host_wire(type, seq, payload, plen, w, sizeof w);
  fake_rx_push(w, n);
}

/* Parse everything the board sent since the last call into host_rx[] (appending). */
static void host_collect(void) {
  size_t start = host_tx_parsed, i;
  for (i = host_tx_parsed; i < fake_tx_len; i++) {
    if (fake_tx[i] != 0u) continue;
    if (i > start) {
      uint8_t buf[SMA_WIRE_MAX_OUT];
      int n;
      memcpy(buf, fake_tx + start, i - start);
      n = sma_cobs_decode(buf, i - start);
      if (n >= 7 && sma_crc32(0, buf, (size_t)n - 4) == sma_get32(buf + n - 4) &&
          host_rx_n < HOST_MAX_FRAMES) {
        host_frame *f = &host_rx[host_rx_n++];
        f->type = buf[0];
        f->seq = buf[1];
        f->aux = buf[2];
        f->len = (uint16_t)(n - 7);
        memcpy(f->p, buf + 3, f->len);
      } else {
        host_bad++;
      }
    }
    start = i + 1;
  }
  host_tx_parsed = start;
}

static void host_reset(void) {
  host_rx_n = 0;
  host_tx_parsed = 0;
  host_bad = 0;
}

/* Last non-telemetry frame received, or NULL. */
static const host_frame *host_last_reply(void) {
  int i;
  for (i = host_rx_n - 1; i >= 0; i--) {
    if (host_rx[i].type != SMA_MSG_TELEMETRY) return &host_rx[i];
  }
  return NULL;
}

/* Send one command, poll the board, return its reply (NULL if none arrived). */
static const host_frame *host_cmd(sma_fw *fw, uint8_t type, uint8_t seq, const void *p,
                                  size_t plen) {
  int before;
  int i;
  host_collect();
  before = host_rx_n;
  host_send(type, seq, p, plen);
  sma_fw_poll(fw);
  host_collect();
  for (i = before; i < host_rx_n; i++) {
    if (host_rx[i].type != SMA_MSG_TELEMETRY) return &host_rx[i];
  }
  return NULL;
}

/* Advance the board `n` ticks, polling every tick like a main loop. */
static void host_run_ticks(sma_fw *fw, uint32_t n) {
  uint32_t i;
  for (i = 0; i < n; i++) {
    fake_now++;
    sma_fw_tick(fw, fake_now);
    sma_fw_poll(fw);
  }
}

/* Events of every TELEMETRY frame received, in order. */
typedef struct {
  uint16_t seq;
  uint32_t tick;
  uint8_t kind, channel, a, b;
} host_event;

static int host_events(host_event *out, int cap) {
  int n = 0, i, k;
  host_collect();
  for (i = 0; i < host_rx_n; i++) {
    const host_frame *f = &host_rx[i];
    if (f->type != SMA_MSG_TELEMETRY) continue;
    for (k = 0; k < f->p[2] && n < cap; k++) {
      const uint8_t *e = f->p + 3 + 8 * k;
      out[n].seq = (uint16_t)(sma_get16(f->p) + k);
      out[n].tick = sma_get32(e);
      out[n].kind = e[4];
      out[n].channel = e[5];
      out[n].a = e[6];
      out[n].b = e[7];
      n++;
    }
  }
  return n;
}

/* Upload a table over the protocol (begin, blocks of 256, end); returns END's status. */
static uint8_t host_upload(sma_fw *fw, const uint8_t *t, uint32_t len, uint8_t *seq) {
  uint8_t p[4 + SMA_BLOCK_MAX];
  uint32_t off = 0;
  const host_frame *f;
  sma_put32(p, len);
  sma_put32(p + 4, sma_get32(t + len - 4));
  f = host_cmd(fw, SMA_MSG_UPLOAD_BEGIN, (*seq)++, p, 8);
  if (f == NULL || f->p[0] != 0u) return f == NULL ? 0xFFu : f->p[0];
  while (off < len) {
    const uint32_t k = len - off > SMA_BLOCK_MAX ? SMA_BLOCK_MAX : len - off;
    sma_put32(p, off);
    memcpy(p + 4, t + off, k);
    f = host_cmd(fw, SMA_MSG_UPLOAD_BLOCK, (*seq)++, p, 4 + k);
    if (f == NULL || f->p[0] != 0u) return f == NULL ? 0xFFu : f->p[0];
    off += k;
  }
  f = host_cmd(fw, SMA_MSG_UPLOAD_END, (*seq)++, NULL, 0);
  return f == NULL ? 0xFFu : f->p[0];
}

/* Commit a table into the fake flash through the store, as an upload would. */
static uint8_t host_install(const uint8_t *t, uint32_t len, uint8_t channels) {
  sma_store s;
  sma_table view;
  sma_error err;
  uint8_t slot, st;
  uint32_t next;
  sma_store_boot(&s, &view, channels, 100);
  st = sma_store_begin(&s, len, sma_get32(t + len - 4), &slot);
  if (st == 0u) st = sma_store_block(&s, 0, t, len, &next);
  if (st == 0u) st = sma_store_end(&s, &view, channels, 100, &err);
  return st;
}

#endif
