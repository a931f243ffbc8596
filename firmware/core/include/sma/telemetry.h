/* Telemetry: the event ring between the tick (producer) and the link (consumer). */
#ifndef SMA_TELEMETRY_H
#define SMA_TELEMETRY_H

#include <stdbool.h>
#include <stdint.h>

/* Event kinds (wire values, docs/spec/protocol.md section 7). */
typedef enum {
  SMA_EV_EDGE = 1,       /* channel, a = level (0/1) */
  SMA_EV_HOLD = 2,       /* channel, a = sma_err hold code, b = 1 start / 0 end */
  SMA_EV_FAULT = 3,      /* channel (0xFF none), a = fault reason */
  SMA_EV_LOST = 4,       /* tick field = number of events dropped (ring full) */
  SMA_EV_RUN = 5,        /* channel = pattern, a = 1 started / 0 ended, b = end cause */
  SMA_EV_FAULT_CLEAR = 6 /* a = the reason that was cleared */
} sma_event_kind;

/* Run end causes (SMA_EV_RUN b). */
enum { SMA_RUN_END_DONE = 0, SMA_RUN_END_STOP = 1, SMA_RUN_END_FAULT = 2 };

#define SMA_EVENT_SIZE 8u
#define SMA_TLM_RING 32u /* power of two */

typedef struct {
  uint32_t tick;
  uint8_t kind;
  uint8_t channel;
  uint8_t a;
  uint8_t b;
} sma_event;

/* Enable bits (TELEMETRY command). */
#define SMA_TLM_EDGES 0x01u
#define SMA_TLM_EVENTS 0x02u /* hold, fault, run, clear, lost */

/*
 * Single producer (tick context), single consumer (main loop): head is written only by the
 * producer, tail only by the consumer, so no critical section is needed on a single core.
 * When the ring is full the event is dropped and counted, and a LOST event carrying the count
 * is queued before the next event that fits. Sequence numbers are dense over queued events, so
 * a gap in them means a TELEMETRY frame was lost on the wire, a LOST event a loss in the board.
 */
typedef struct {
  sma_event ring[SMA_TLM_RING];
  volatile uint16_t head;         /* next sequence number to assign = events produced (mod 2^16) */
  volatile uint16_t tail;         /* sequence number of the oldest event not yet sent */
  volatile uint32_t lost_pending; /* dropped since the last LOST event was queued */
  uint32_t lost_total;
  uint8_t enabled; /* SMA_TLM_* bits */
} sma_tlm;

void sma_tlm_init(sma_tlm *t);

/* Producer: queue an event if its class is enabled. Returns false if it was dropped. */
bool sma_tlm_push(sma_tlm *t, uint32_t tick, uint8_t kind, uint8_t channel, uint8_t a, uint8_t b);

/* Events waiting to be sent. */
uint16_t sma_tlm_pending(const sma_tlm *t);

/*
 * Consumer: write a TELEMETRY payload (u16 first_seq, u8 count, count x 8-byte events) with at
 * most `max_events` of the oldest events into out; returns the payload length (0 if none).
 * The events are removed from the ring.
 */
uint16_t sma_tlm_take(sma_tlm *t, uint8_t *out, uint8_t max_events);

#endif
