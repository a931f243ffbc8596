/* Telemetry ring: lossy under a slow host, but every loss is numbered and counted. */
#include "sma/telemetry.h"

#include <string.h>

#include "sma/proto.h"

#define MASK (SMA_TLM_RING - 1u)

void sma_tlm_init(sma_tlm *t) {
  memset(t, 0, sizeof *t);
  t->enabled = 0;
}

uint16_t sma_tlm_pending(const sma_tlm *t) { return (uint16_t)(t->head - t->tail); }

static bool put(sma_tlm *t, uint32_t tick, uint8_t kind, uint8_t channel, uint8_t a, uint8_t b) {
  uint16_t head = t->head;
  sma_event *e;
  if ((uint16_t)(head - t->tail) >= SMA_TLM_RING) return false;
  e = &t->ring[head & MASK];
  e->tick = tick;
  e->kind = kind;
  e->channel = channel;
  e->a = a;
  e->b = b;
  t->head = (uint16_t)(head + 1u); /* publish after the event is complete */
  return true;
}

bool sma_tlm_push(sma_tlm *t, uint32_t tick, uint8_t kind, uint8_t channel, uint8_t a, uint8_t b) {
  const uint8_t cls = kind == SMA_EV_EDGE ? SMA_TLM_EDGES : SMA_TLM_EVENTS;
  if ((t->enabled & cls) == 0u) return true;
  /* Report an earlier loss first, so the LOST event precedes what comes after the gap. */
  if (t->lost_pending != 0u) {
    if (!put(t, t->lost_pending, SMA_EV_LOST, 0xFFu, 0, 0)) {
      t->lost_pending++;
      t->lost_total++;
      return false;
    }
    t->lost_pending = 0;
  }
  if (put(t, tick, kind, channel, a, b)) return true;
  /*
   * Dropped. Sequence numbers stay dense over the events that were queued: a loss inside the
   * board is reported by the LOST event (with its count), a gap in the numbers means a
   * TELEMETRY frame was lost on the wire. The host can tell the two apart.
   */
  t->lost_pending++;
  t->lost_total++;
  return false;
}

uint16_t sma_tlm_take(sma_tlm *t, uint8_t *out, uint8_t max_events) {
  uint16_t tail = t->tail;
  const uint16_t avail = (uint16_t)(t->head - tail);
  uint8_t n = avail > max_events ? max_events : (uint8_t)avail;
  uint8_t i;
  uint8_t *p = out + 3;
  if (n == 0u) return 0;
  sma_put16(out, tail);
  out[2] = n;
  for (i = 0; i < n; i++) {
    const sma_event *e = &t->ring[(uint16_t)(tail + i) & MASK];
    sma_put32(p, e->tick);
    p[4] = e->kind;
    p[5] = e->channel;
    p[6] = e->a;
    p[7] = e->b;
    p += SMA_EVENT_SIZE;
  }
  t->tail = (uint16_t)(tail + n);
  return (uint16_t)(3u + n * SMA_EVENT_SIZE);
}
