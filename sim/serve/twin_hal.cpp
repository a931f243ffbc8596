// hal for the twin's virtual board: every hal function forwards to the live TwinBoard.
#include <cstdio>
#include <cstdlib>

#include "twin_board.hpp"

extern "C" {
#include "hal_clock.h"
#include "hal_flash.h"
#include "hal_pwm.h"
#include "hal_system.h"
#include "hal_uart.h"
}

using smatwin::TwinBoard;

namespace {
// Before the board exists (the reset path) there is nothing to drive: outputs are low.
TwinBoard* B() { return TwinBoard::current(); }
}  // namespace

extern "C" {

uint32_t hal_ticks(void) { return B() ? B()->now() : 0; }

void hal_pwm_init(uint8_t channel_count) {
  (void)channel_count;
  hal_pwm_all_off();
}
void hal_pwm_period(const uint16_t* hi_ticks, uint8_t channel_count, uint16_t period_ticks) {
  if (B()) B()->PwmPeriod(hi_ticks, channel_count, period_ticks);
}
void hal_pwm_all_off(void) {
  if (B()) B()->PwmAllOff();
}
uint32_t hal_pwm_levels(void) { return B() ? B()->PwmLevels() : 0; }

size_t hal_uart_read(uint8_t* buf, size_t cap) { return B() ? B()->UartRead(buf, cap) : 0; }
size_t hal_uart_write(const uint8_t* data, size_t len) {
  return B() ? B()->UartWrite(data, len) : 0;
}
size_t hal_uart_tx_free(void) { return B() ? B()->UartTxFree() : 0; }
size_t hal_uart_rx_capacity(void) { return 4096; }
uint32_t hal_uart_rx_dropped(void) { return B() ? B()->RxDropped() : 0; }

uint32_t hal_flash_slot_size(void) { return 16384; }
const uint8_t* hal_flash_slot_ptr(uint8_t slot) { return B()->FlashSlot(slot); }
bool hal_flash_erase(uint8_t slot) { return B()->FlashErase(slot); }
bool hal_flash_write(uint8_t slot, uint32_t offset, const void* data, uint32_t len) {
  return B()->FlashWrite(slot, offset, data, len);
}

// The twin's main loop cannot hang the way a board's can (it is this process, in lockstep
// with its own time): the watchdog is accepted and kicked, never fires.
hal_reset_reason_t hal_reset_reason(void) { return HAL_RESET_POWER_ON; }
void hal_wdt_start(uint32_t timeout_ms) { (void)timeout_ms; }
void hal_wdt_kick(void) {}
void hal_system_reset(void) {
  hal_pwm_all_off();
  std::fprintf(stderr, "smatwin serve: software reset\n");
  std::exit(71);
}
// One thread: the tick runs from the same loop as the main loop, nothing to mask.
uint32_t hal_critical_enter(void) { return 0; }
void hal_critical_exit(uint32_t state) { (void)state; }

}  // extern "C"
