/* hal_system on the mps2: CMSDK watchdog (first expiry: NMI, coils off, reset), the reset
   reason kept in RAM that survives a system reset, and PRIMASK critical sections. */
#include <stdint.h>

#include "cm_startup.h"
#include "cortexm.h"
#include "hal_pwm.h"
#include "hal_system.h"
#include "mps2_port.h"
#include "mps2_regs.h"

/* Survives a system reset (QEMU restores the image, not RAM): why we reset ourselves. */
#define RESET_MAGIC 0x5AFE0000u
static volatile uint32_t reset_note __attribute__((section(".noinit")));
static hal_reset_reason_t reset_reason = HAL_RESET_POWER_ON;

void mps2_note_reset(hal_reset_reason_t r) { reset_note = RESET_MAGIC | (uint32_t)r; }

void mps2_system_boot(void) {
  const uint32_t note = reset_note;
  reset_note = 0u;
  reset_reason =
      (note & 0xFFFF0000u) == RESET_MAGIC ? (hal_reset_reason_t)(note & 0xFFu) : HAL_RESET_POWER_ON;
}

hal_reset_reason_t hal_reset_reason(void) { return reset_reason; }

void hal_wdt_start(uint32_t timeout_ms) {
  WDOG_LOCK = WDOG_UNLOCK_KEY;
  WDOG_LOAD = timeout_ms * (MPS2_SYSCLK_HZ / 1000u); /* writing LOAD also reloads the count */
  WDOG_CTRL = WDOG_CTRL_INTEN | WDOG_CTRL_RESEN;
  WDOG_LOCK = 0u;
}

void hal_wdt_kick(void) {
  WDOG_LOCK = WDOG_UNLOCK_KEY;
  WDOG_INTCLR = 1u;
  WDOG_LOCK = 0u;
}

/* First watchdog expiry: the main loop hung. Coils off and reset at once (the watchdog's own
   reset would follow only after a second period). */
void NMI_Handler(void) {
  cm_port_pins_off_at_reset();
  mps2_note_reset(HAL_RESET_WATCHDOG);
  cm_system_reset();
}

void hal_system_reset(void) {
  hal_pwm_all_off();
  mps2_note_reset(HAL_RESET_SOFTWARE);
  cm_system_reset();
}

uint32_t hal_critical_enter(void) { return cm_irq_save(); }

void hal_critical_exit(uint32_t state) { cm_irq_restore(state); }
