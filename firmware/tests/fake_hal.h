/* RAM fake of every hal function for the core's host tests; include in exactly one file. */
#ifndef SMA_FAKE_HAL_H
#define SMA_FAKE_HAL_H

#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "hal_clock.h"
#include "hal_flash.h"
#include "hal_pwm.h"
#include "hal_system.h"
#include "hal_uart.h"

#define FAKE_SLOT_SIZE 16384u
#define FAKE_RX_MAX 65536u
#define FAKE_TX_MAX 262144u

/* clock */
static uint32_t fake_now;
uint32_t hal_ticks(void) { return fake_now; }

/* pwm: levels as the pins would show them, and call counts */
static uint32_t fake_levels;
static uint16_t fake_hi[22];
static uint16_t fake_period;
static unsigned fake_all_off_calls, fake_period_calls;
void hal_pwm_init(uint8_t channel_count) {
  (void)channel_count;
  fake_levels = 0;
}
void hal_pwm_period(const uint16_t *hi, uint8_t n, uint16_t period) {
  uint8_t c;
  fake_period_calls++;
  fake_period = period;
  fake_levels = 0;
  for (c = 0; c < n; c++) {
    fake_hi[c] = hi[c];
    if (hi[c] > 0u) fake_levels |= 1u << c;
  }
}
void hal_pwm_all_off(void) {
  fake_all_off_calls++;
  fake_levels = 0;
  memset(fake_hi, 0, sizeof fake_hi);
}
uint32_t hal_pwm_levels(void) { return fake_levels; }

/* uart: a receive ring of configurable capacity that drops when full, a capture of tx */
static uint8_t fake_rx[FAKE_RX_MAX];
static size_t fake_rx_head, fake_rx_tail, fake_rx_cap = 4096;
static uint32_t fake_rx_drop;
static uint8_t fake_tx[FAKE_TX_MAX];
static size_t fake_tx_len, fake_tx_room = FAKE_TX_MAX; /* room: bytes the "UART" takes */

static void fake_rx_push(const uint8_t *d, size_t n) {
  size_t i;
  for (i = 0; i < n; i++) {
    if (fake_rx_head - fake_rx_tail < fake_rx_cap) {
      fake_rx[fake_rx_head++ % FAKE_RX_MAX] = d[i];
    } else {
      fake_rx_drop++;
    }
  }
}
size_t hal_uart_read(uint8_t *buf, size_t cap) {
  size_t n = 0;
  while (n < cap && fake_rx_tail != fake_rx_head) buf[n++] = fake_rx[fake_rx_tail++ % FAKE_RX_MAX];
  return n;
}
size_t hal_uart_write(const uint8_t *d, size_t len) {
  size_t n = len < fake_tx_room ? len : fake_tx_room;
  if (fake_tx_len + n > FAKE_TX_MAX) n = FAKE_TX_MAX - fake_tx_len;
  memcpy(fake_tx + fake_tx_len, d, n);
  fake_tx_len += n;
  fake_tx_room -= n;
  return n;
}
size_t hal_uart_tx_free(void) { return fake_tx_room; }
size_t hal_uart_rx_capacity(void) { return fake_rx_cap; }
uint32_t hal_uart_rx_dropped(void) { return fake_rx_drop; }

/*
 * flash: two RAM slots with NOR semantics. fake_flash_budget counts byte operations (erase or
 * program) until a power cut: at 0 the power is gone, the byte being written gets an
 * undefined value (old & random) and nothing after it changes. -1 = no cut.
 */
static uint8_t fake_flash[2][FAKE_SLOT_SIZE];
static long fake_flash_budget = -1;
static bool fake_power_lost;
static uint32_t fake_flash_ops;
static uint32_t fake_rand_state = 12345u;
static uint8_t fake_rand8(void) {
  fake_rand_state ^= fake_rand_state << 13;
  fake_rand_state ^= fake_rand_state >> 17;
  fake_rand_state ^= fake_rand_state << 5;
  return (uint8_t)fake_rand_state;
}
static bool fake_byte_op(void) {
  fake_flash_ops++;
  if (fake_power_lost) return false;
  if (fake_flash_budget == 0) {
    fake_power_lost = true;
    return false;
  }
  if (fake_flash_budget > 0) fake_flash_budget--;
  return true;
}
uint32_t hal_flash_slot_size(void) { return FAKE_SLOT_SIZE; }
const uint8_t *hal_flash_slot_ptr(uint8_t slot) { return fake_flash[slot]; }
bool hal_flash_erase(uint8_t slot) {
  uint32_t i;
  if (fake_levels != 0u) return false; /* a coil on while flash is busy: the test fails */
  for (i = 0; i < FAKE_SLOT_SIZE; i++) {
    if (!fake_byte_op()) {
      if (fake_flash_budget == 0) fake_flash[slot][i] |= fake_rand8();
      fake_flash_budget = -2; /* dead until the test restores power */
      return false;
    }
    fake_flash[slot][i] = 0xFF;
  }
  return true;
}
bool hal_flash_write(uint8_t slot, uint32_t off, const void *data, uint32_t len) {
  const uint8_t *d = data;
  uint32_t i;
  if (fake_levels != 0u) return false;
  if ((off & 3u) || (len & 3u) || off + len > FAKE_SLOT_SIZE) return false;
  for (i = 0; i < len; i++) {
    if (!fake_byte_op()) {
      if (fake_flash_budget == 0) fake_flash[slot][off + i] &= (uint8_t)(d[i] | fake_rand8());
      fake_flash_budget = -2;
      return false;
    }
    fake_flash[slot][off + i] &= d[i];
  }
  return memcmp(&fake_flash[slot][off], d, len) == 0;
}
static void fake_flash_power_on(void) {
  fake_flash_budget = -1;
  fake_power_lost = false;
}

/* system */
static unsigned fake_kicks;
static int fake_crit_depth;
static hal_reset_reason_t fake_reason = HAL_RESET_POWER_ON;
hal_reset_reason_t hal_reset_reason(void) { return fake_reason; }
void hal_wdt_start(uint32_t ms) { (void)ms; }
void hal_wdt_kick(void) { fake_kicks++; }
void hal_system_reset(void) {}
uint32_t hal_critical_enter(void) { return (uint32_t)fake_crit_depth++; }
void hal_critical_exit(uint32_t s) { fake_crit_depth = (int)s; }

/* Reset every fake to power-on state (flash contents kept unless erase_flash). */
static void fake_hal_reset(bool erase_flash) {
  fake_now = 0;
  fake_levels = 0;
  fake_all_off_calls = fake_period_calls = 0;
  fake_rx_head = fake_rx_tail = 0;
  fake_rx_cap = 4096;
  fake_rx_drop = 0;
  fake_tx_len = 0;
  fake_tx_room = FAKE_TX_MAX;
  fake_flash_power_on();
  fake_kicks = 0;
  fake_crit_depth = 0;
  fake_reason = HAL_RESET_POWER_ON;
  if (erase_flash) memset(fake_flash, 0xFF, sizeof fake_flash);
}

#endif
