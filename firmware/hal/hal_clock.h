/* HAL: the board tick (time base of tables, PWM and telemetry timestamps). */
#ifndef SMA_HAL_CLOCK_H
#define SMA_HAL_CLOCK_H

#include <stdint.h>

/*
 * Timing model (every port):
 *
 * - The port owns a tick timer running at the board's tick rate (sma_board.tick_us, 100 us in
 *   firmware v1). On every tick, in order and exactly once per tick, the port calls
 *   sma_fw_tick(fw, n) (firmware.h) with n = the number of that tick (the value hal_ticks()
 *   returns from then on). On real ports this call is made from the tick interrupt; on posix
 *   from the main loop (real or virtual time).
 * - The core detects a skipped or repeated n (stretched timing) and faults if it was running.
 */

/*
 * Ticks since reset, wrapping at 2^32 (4.97 days at 100 us): the number of the last tick the
 * port passed to sma_fw_tick(). Callable from any context; a 32-bit aligned read, so no
 * critical section is needed on Cortex-M. The core keeps its own copy (sma_fw.now, used for
 * heartbeat timeouts and timestamps) and checks that the numbers it gets are consecutive;
 * ports use hal_ticks() for their own timeouts and diagnostics.
 */
uint32_t hal_ticks(void);

#endif
