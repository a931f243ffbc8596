/* The byte rings between a UART's interrupt and the main loop, shared by the Cortex-M ports. */
#ifndef SMA_CM_UART_RING_H
#define SMA_CM_UART_RING_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* Powers of two so that free-running indices wrap cleanly. RX holds a whole upload window
 * (protocol.md 4.2); TX a STATUS reply and a burst of telemetry. */
#define CM_RX_RING 1024u
#define CM_TX_RING 2048u

/* One producer and one consumer per ring: the interrupt writes rx_head and tx_tail, the main
 * loop rx_tail and tx_head, so no lock is needed on a single core. */
typedef struct {
  uint8_t rx[CM_RX_RING];
  volatile uint32_t rx_head, rx_tail, rx_dropped;
  uint8_t tx[CM_TX_RING];
  volatile uint32_t tx_head, tx_tail;
} cm_uart_rings;

/* Interrupt side: a received byte; dropped (and counted) when the ring is full, never
 * overwriting: the oldest bytes are the ones the core waits for. */
static inline void cm_ring_rx_put(cm_uart_rings *r, uint8_t b) {
  const uint32_t h = r->rx_head;
  if (h - r->rx_tail < CM_RX_RING) {
    r->rx[h & (CM_RX_RING - 1u)] = b;
    r->rx_head = h + 1u;
  } else {
    r->rx_dropped++;
  }
}

/* Interrupt side: the next byte to transmit, if any. */
static inline bool cm_ring_tx_get(cm_uart_rings *r, uint8_t *b) {
  const uint32_t t = r->tx_tail;
  if (t == r->tx_head) return false;
  *b = r->tx[t & (CM_TX_RING - 1u)];
  r->tx_tail = t + 1u;
  return true;
}

/* Main-loop side: up to cap received bytes. */
static inline size_t cm_ring_read(cm_uart_rings *r, uint8_t *buf, size_t cap) {
  size_t n = 0;
  uint32_t t = r->rx_tail;
  const uint32_t h = r->rx_head;
  while (n < cap && t != h) buf[n++] = r->rx[t++ & (CM_RX_RING - 1u)];
  r->rx_tail = t;
  return n;
}

/* Main-loop side: as many of the len bytes as fit; the caller starts the transmitter. */
static inline size_t cm_ring_write(cm_uart_rings *r, const uint8_t *data, size_t len) {
  size_t n = 0;
  uint32_t h = r->tx_head;
  while (n < len && h - r->tx_tail < CM_TX_RING) r->tx[h++ & (CM_TX_RING - 1u)] = data[n++];
  r->tx_head = h;
  return n;
}

static inline size_t cm_ring_tx_free(const cm_uart_rings *r) {
  return CM_TX_RING - (r->tx_head - r->tx_tail);
}

#endif
