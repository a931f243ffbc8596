/* hal_pwm on the mps2: PWM scheduled in software from the tick interrupt, outputs on the CMSDK
   AHB GPIO (channels 0-15 on GPIO0, 16-21 on GPIO1); levels kept by the port as QEMU does not
   model those pins. Edges land on tick boundaries exactly as hal_pwm.h defines them. */
#include <stdbool.h>
#include <stdint.h>

#include "cm_startup.h"
#include "hal_pwm.h"
#include "mps2_port.h"
#include "mps2_regs.h"
#include "sma/table.h"

static volatile uint32_t pwm_levels;
static uint32_t pwm_off_at[SMA_MAX_CHANNELS]; /* tick at which a high channel falls */
static uint32_t pwm_mask;                     /* channels configured by hal_pwm_init */
static uint32_t pwm_tick;                     /* number of the tick being processed */
static bool pwm_renewed;                      /* hal_pwm_period() ran in this tick */

static void pins_write(uint32_t levels) {
  GPIO_DATAOUT(MPS2_GPIO0) = levels & 0xFFFFu;
  GPIO_DATAOUT(MPS2_GPIO1) = (levels >> 16) & 0x3Fu;
}

void cm_port_pins_off_at_reset(void) {
  GPIO_DATAOUT(MPS2_GPIO0) = 0u;
  GPIO_DATAOUT(MPS2_GPIO1) = 0u;
  GPIO_ALTFUNCCLR(MPS2_GPIO0) = 0xFFFFu;
  GPIO_ALTFUNCCLR(MPS2_GPIO1) = 0x003Fu;
  GPIO_OUTENSET(MPS2_GPIO0) = 0xFFFFu;
  GPIO_OUTENSET(MPS2_GPIO1) = 0x003Fu;
}

void hal_pwm_init(uint8_t channel_count) {
  if (channel_count > SMA_MAX_CHANNELS) channel_count = SMA_MAX_CHANNELS;
  pwm_mask = (1u << channel_count) - 1u;
  pwm_levels = 0u;
  cm_port_pins_off_at_reset();
}

void mps2_pwm_tick_begin(uint32_t n) {
  pwm_tick = n;
  pwm_renewed = false;
}

void hal_pwm_period(const uint16_t *hi_ticks, uint8_t channel_count, uint16_t period_ticks) {
  uint32_t levels = 0u;
  if (channel_count > SMA_MAX_CHANNELS) channel_count = SMA_MAX_CHANNELS;
  for (uint8_t c = 0; c < channel_count; c++) {
    const uint32_t hi = hi_ticks[c];
    if (hi == 0u) continue;
    levels |= 1u << c;
    /* hi >= P: high for the whole period, low at the next boundary unless renewed. */
    pwm_off_at[c] = pwm_tick + (hi < period_ticks ? hi : period_ticks);
  }
  levels &= pwm_mask;
  pwm_renewed = true;
  pwm_levels = levels;
  pins_write(levels);
}

/* Falling edges due in this tick, unless the core began a new period in it (then the new
   levels stand: a channel renewed at its fall tick stays high without a glitch). */
void mps2_pwm_tick_end(uint32_t n) {
  uint32_t levels = pwm_levels;
  if (pwm_renewed || levels == 0u) return;
  for (uint32_t m = levels; m != 0u; m &= m - 1u) {
    const uint32_t c = (uint32_t)__builtin_ctz(m);
    if (pwm_off_at[c] == n) levels &= ~(1u << c);
  }
  if (levels != pwm_levels) {
    pwm_levels = levels;
    pins_write(levels);
  }
}

void hal_pwm_all_off(void) {
  pwm_levels = 0u;
  pins_write(0u);
}

uint32_t hal_pwm_levels(void) { return pwm_levels; }
