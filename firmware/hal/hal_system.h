/* HAL: watchdog, reset reason, critical sections and the boot order every port follows. */
#ifndef SMA_HAL_SYSTEM_H
#define SMA_HAL_SYSTEM_H

#include <stdint.h>

/*
 * Boot order (every port, in its reset handler / main):
 *  1. Drive every coil output low (GPIO to output-low, timers stopped) BEFORE anything else:
 *     before clocks, .data/.bss init on real ports, argument parsing on posix.
 *  2. Clocks, tick timer (not yet calling the core), UART, flash.
 *  3. hal_pwm_init(board->channel_count); hal_wdt_start(SMA_WDT_TIMEOUT_MS) (firmware.h:
 *     3000 ms, longer than a worst-case flash sector erase, during which the loop cannot kick).
 *  4. sma_fw_init(&fw, board, hal_reset_reason()); then enable the tick interrupt.
 *  5. Loop forever: sma_fw_poll(&fw) (which kicks the watchdog).
 *
 * Entry points of the core a port calls (firmware/core/include/sma/firmware.h):
 *   sma_fw_init(fw, board, reset_reason)   once, main loop context
 *   sma_fw_tick(fw, tick_number)           every board tick, tick interrupt context
 *   sma_fw_poll(fw)                        forever, main loop context
 * A port keeps one static sma_fw instance; the core itself has no globals.
 */

typedef enum {
  HAL_RESET_POWER_ON = 0, /* cold start / unknown */
  HAL_RESET_WATCHDOG = 1, /* the watchdog expired: the main loop hung */
  HAL_RESET_SOFTWARE = 2, /* hal_system_reset() */
  HAL_RESET_PIN = 3,      /* external reset pin / debugger */
  HAL_RESET_BROWNOUT = 4
} hal_reset_reason_t;

/* Why the last reset happened (read once at boot; stable afterwards). */
hal_reset_reason_t hal_reset_reason(void);

/*
 * Start the watchdog: if hal_wdt_kick() is not called for `timeout_ms` milliseconds the board
 * resets (posix: drives all channels off, reports, and exits with status 70). Cannot be
 * stopped once started.
 */
void hal_wdt_start(uint32_t timeout_ms);

/* Reload the watchdog. Called only from the main loop (sma_fw_poll), never from an interrupt,
 * so that a hung main loop is detected even while the tick interrupt still runs. */
void hal_wdt_kick(void);

/* Reset the board now (all coils go off through the reset path). Does not return. */
void hal_system_reset(void);

/*
 * Critical sections: mask the tick interrupt (and any other interrupt that calls into the
 * core). Nestable: returns the previous mask state to hand back to hal_critical_exit(). Kept
 * short (tens of instructions) by the core: they delay the tick interrupt, never skip it.
 */
uint32_t hal_critical_enter(void);
void hal_critical_exit(uint32_t state);

#endif
