/* hal_uart on the CMSDK APB UART0: interrupt-fed RX ring, interrupt-drained TX ring. */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "cm_uart_ring.h"
#include "cortexm.h"
#include "hal_uart.h"
#include "mps2_port.h"
#include "mps2_regs.h"

static cm_uart_rings ring;

/* Move every waiting byte into the ring (RX interrupt, or with it masked). */
static void rx_pull(void) {
  uint32_t state = UART_STATE(MPS2_UART0);
  if (state & UART_STATE_RXOVR) {
    UART_STATE(MPS2_UART0) = UART_STATE_RXOVR; /* write 1 to clear */
    ring.rx_dropped++;
  }
  while (UART_STATE(MPS2_UART0) & UART_STATE_RXFULL) {
    cm_ring_rx_put(&ring, (uint8_t)UART_DATA(MPS2_UART0));
  }
}

/* Feed the transmitter while it has room (TX interrupt, or with it masked). */
static void tx_push(void) {
  uint8_t b;
  while (!(UART_STATE(MPS2_UART0) & UART_STATE_TXFULL) && cm_ring_tx_get(&ring, &b)) {
    UART_DATA(MPS2_UART0) = b;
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

size_t hal_uart_read(uint8_t *buf, size_t cap) { return cm_ring_read(&ring, buf, cap); }

size_t hal_uart_write(const uint8_t *data, size_t len) {
  const size_t n = cm_ring_write(&ring, data, len);
  /* The TX interrupt only follows a transmitted byte: start an idle transmitter here. */
  uint32_t s = cm_irq_save();
  tx_push();
  cm_irq_restore(s);
  return n;
}

size_t hal_uart_tx_free(void) { return cm_ring_tx_free(&ring); }

size_t hal_uart_rx_capacity(void) { return CM_RX_RING; }

uint32_t hal_uart_rx_dropped(void) { return ring.rx_dropped; }
