/* hal_uart on the CMSDK APB UART0: interrupt-fed RX ring, interrupt-drained TX ring. */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "cortexm.h"
#include "hal_uart.h"
#include "mps2_port.h"
#include "mps2_regs.h"

/* Powers of two so that free-running indices wrap cleanly. */
#define RX_RING 1024u
#define TX_RING 2048u

static uint8_t rx_buf[RX_RING];
static volatile uint32_t rx_head; /* written by the RX interrupt */
static volatile uint32_t rx_tail; /* written by the main loop */
static volatile uint32_t rx_dropped;

static uint8_t tx_buf[TX_RING];
static volatile uint32_t tx_head; /* written by the main loop */
static volatile uint32_t tx_tail; /* written by the TX interrupt */

/* Move every waiting byte into the ring (RX interrupt, or with it masked). */
static void rx_pull(void) {
  uint32_t state = UART_STATE(MPS2_UART0);
  if (state & UART_STATE_RXOVR) {
    UART_STATE(MPS2_UART0) = UART_STATE_RXOVR; /* write 1 to clear */
    rx_dropped++;
  }
  while (UART_STATE(MPS2_UART0) & UART_STATE_RXFULL) {
    uint8_t b = (uint8_t)UART_DATA(MPS2_UART0);
    uint32_t h = rx_head;
    if (h - rx_tail < RX_RING) {
      rx_buf[h & (RX_RING - 1u)] = b;
      rx_head = h + 1u;
    } else {
      rx_dropped++; /* never overwrite: the oldest bytes are the ones the core waits for */
    }
  }
}

/* Feed the transmitter while it has room (TX interrupt, or with it masked). */
static void tx_push(void) {
  while (tx_tail != tx_head && !(UART_STATE(MPS2_UART0) & UART_STATE_TXFULL)) {
    UART_DATA(MPS2_UART0) = tx_buf[tx_tail & (TX_RING - 1u)];
    tx_tail = tx_tail + 1u;
  }
}

void UART0RX_Handler(void) {
  /* Clear first: a byte arriving after the last RXFULL check raises the interrupt again. */
  UART_INT(MPS2_UART0) = UART_INT_RX;
  rx_pull();
}

void UART0TX_Handler(void) {
  UART_INT(MPS2_UART0) = UART_INT_TX;
  tx_push();
}

void mps2_uart_init(uint32_t baud) {
  UART_CTRL(MPS2_UART0) = 0u;
  UART_BAUDDIV(MPS2_UART0) = MPS2_SYSCLK_HZ / baud;
  UART_INT(MPS2_UART0) = UART_INT_RX | UART_INT_TX;
  cm_nvic_priority(MPS2_UART0_RX_IRQ, 0x40u);
  cm_nvic_priority(MPS2_UART0_TX_IRQ, 0x40u);
  cm_nvic_clear_pending(MPS2_UART0_RX_IRQ);
  cm_nvic_clear_pending(MPS2_UART0_TX_IRQ);
  UART_CTRL(MPS2_UART0) = UART_CTRL_TXEN | UART_CTRL_RXEN | UART_CTRL_RXIRQEN | UART_CTRL_TXIRQEN;
  cm_nvic_enable(MPS2_UART0_RX_IRQ);
  cm_nvic_enable(MPS2_UART0_TX_IRQ);
  /* QEMU's CMSDK UART raises RX only when a byte arrives with the interrupt enabled: a byte
     already waiting now would block the line forever. Drain it by hand. */
  uint32_t s = cm_irq_save();
  rx_pull();
  cm_irq_restore(s);
}

size_t hal_uart_read(uint8_t *buf, size_t cap) {
  size_t n = 0;
  uint32_t t = rx_tail;
  const uint32_t h = rx_head;
  while (n < cap && t != h) buf[n++] = rx_buf[t++ & (RX_RING - 1u)];
  rx_tail = t;
  return n;
}

size_t hal_uart_write(const uint8_t *data, size_t len) {
  size_t n = 0;
  uint32_t h = tx_head;
  while (n < len && h - tx_tail < TX_RING) tx_buf[h++ & (TX_RING - 1u)] = data[n++];
  tx_head = h;
  /* The TX interrupt only follows a transmitted byte: start an idle transmitter here. */
  uint32_t s = cm_irq_save();
  tx_push();
  cm_irq_restore(s);
  return n;
}

size_t hal_uart_tx_free(void) { return TX_RING - (tx_head - tx_tail); }

size_t hal_uart_rx_capacity(void) { return RX_RING; }

uint32_t hal_uart_rx_dropped(void) { return rx_dropped; }
