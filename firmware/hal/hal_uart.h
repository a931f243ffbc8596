/* HAL: the host link, a byte stream with an interrupt-fed receive ring. */
#ifndef SMA_HAL_UART_H
#define SMA_HAL_UART_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/*
 * Receive: the port's RX interrupt (or posix read loop) appends every received byte to a ring
 * of hal_uart_rx_capacity() bytes; the core drains it from the main loop with hal_uart_read().
 * When the ring is full, new bytes are dropped and counted (never overwrite old bytes). The
 * core sizes the protocol window from the capacity, so a host that respects the window can
 * never fill the ring (docs/spec/protocol.md, flow control).
 *
 * Transmit: non-blocking. hal_uart_write() queues bytes into the port's TX buffer (drained by
 * the TX interrupt / DMA / posix write loop) and returns how many it accepted.
 *
 * Line settings are the port's: 115200 8N1 without hardware flow control on real ports, any
 * on a posix pseudo-terminal.
 */

/* Move up to `cap` received bytes, oldest first, into buf. Returns the count (0 if none).
 * Main-loop context only. */
size_t hal_uart_read(uint8_t *buf, size_t cap);

/* Queue up to `len` bytes for transmission; returns how many were queued (0..len). Never
 * blocks. Main-loop context only. */
size_t hal_uart_write(const uint8_t *data, size_t len);

/* Bytes hal_uart_write() would accept right now. */
size_t hal_uart_tx_free(void);

/* Size of the receive ring in bytes (constant). */
size_t hal_uart_rx_capacity(void);

/* Bytes dropped because the receive ring was full (or hardware overrun) since boot; the core
 * reports it in status. Monotonic, wraps at 2^32. */
uint32_t hal_uart_rx_dropped(void);

#endif
