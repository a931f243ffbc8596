/* HAL: the coil outputs, N channels driven with per-period on-times. */
#ifndef SMA_HAL_PWM_H
#define SMA_HAL_PWM_H

#include <stdint.h>

/*
 * Output model. A channel is a logic output that energises one coil when high.
 *
 * The core calls hal_pwm_period() from sma_fw_tick() in the tick in which a PWM period begins
 * (the period boundary). From that tick, channel c is high for hi_ticks[c] ticks, then low for
 * the rest of the period:
 *
 *   tick b (boundary)        : every channel with hi > 0 is high (a channel already high stays
 *                              high: no glitch)
 *   tick b + hi[c], hi < P   : channel c goes low
 *   hi[c] >= P               : channel c stays high until the next call says otherwise
 *   hi[c] == 0               : channel c is low for the whole period
 *
 * Ports may implement this with timer compare hardware (preloaded at the boundary) or in
 * software from their tick interrupt; either way the edge must land on the tick boundary named
 * above, so the edge timestamps the core reports are the real ones.
 *
 * Safety contract: a channel is never high longer than the hi it was last given; if no new
 * hal_pwm_period() call arrives (hung core), every channel with hi < P goes low on time and a
 * channel with hi >= P goes low at the next boundary it was not renewed for (the port treats a
 * missing call at a boundary as all zeros). The watchdog (hal_system.h) covers the rest.
 */

/* Configure `channel_count` outputs (1..22) and drive them all low. Called once at boot, by
 * the port, before anything else (see hal_system.h boot order). */
void hal_pwm_init(uint8_t channel_count);

/*
 * Begin a PWM period of `period_ticks` ticks now, with hi_ticks[0..channel_count-1] as
 * above. Called from sma_fw_tick() context only (tick interrupt on real ports).
 */
void hal_pwm_period(const uint16_t *hi_ticks, uint8_t channel_count, uint16_t period_ticks);

/*
 * Drive every channel low immediately and cancel the rest of the current period. Callable
 * from any context (main loop, tick interrupt, fault handler, reset handler), idempotent,
 * never fails. Outputs stay low until the next hal_pwm_period() with a non-zero hi.
 */
void hal_pwm_all_off(void);

/* Current output levels, bit c = channel c (for status and tests; read-only). */
uint32_t hal_pwm_levels(void);

#endif
