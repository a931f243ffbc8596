/* Register-level unit tests of the stm32f4 port, run on the M4 in QEMU with the STM32's
   peripheral space redirected into RAM (SMA_STM32_FAKE_PERIPH): the values the port writes
   for pins, timers and watchdog, checked against RM0090 and the pin map in docs/ports.md. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "cm_startup.h"
#include "hal_pwm.h"
#include "hal_system.h"
#include "stm32f4_regs.h"

uint8_t st_fake_periph[0x24000] __attribute__((aligned(4)));

/* The documented map: channel -> timer, channel, port, pin, AF. */
static const struct {
  uint32_t tim, port;
  uint8_t ch, pin, af;
} map[22] = {
    {TIM1_BASE, GPIOE_BASE, 1, 9, 1},   {TIM1_BASE, GPIOE_BASE, 2, 11, 1},
    {TIM1_BASE, GPIOE_BASE, 3, 13, 1},  {TIM1_BASE, GPIOE_BASE, 4, 14, 1},
    {TIM3_BASE, GPIOA_BASE, 1, 6, 2},   {TIM3_BASE, GPIOA_BASE, 2, 7, 2},
    {TIM3_BASE, GPIOB_BASE, 3, 0, 2},   {TIM3_BASE, GPIOB_BASE, 4, 1, 2},
    {TIM4_BASE, GPIOD_BASE, 1, 12, 2},  {TIM4_BASE, GPIOD_BASE, 2, 13, 2},
    {TIM4_BASE, GPIOD_BASE, 3, 14, 2},  {TIM4_BASE, GPIOD_BASE, 4, 15, 2},
    {TIM5_BASE, GPIOA_BASE, 1, 0, 2},   {TIM5_BASE, GPIOA_BASE, 2, 1, 2},
    {TIM5_BASE, GPIOA_BASE, 3, 2, 2},   {TIM5_BASE, GPIOA_BASE, 4, 3, 2},
    {TIM8_BASE, GPIOC_BASE, 1, 6, 3},   {TIM8_BASE, GPIOC_BASE, 2, 7, 3},
    {TIM8_BASE, GPIOC_BASE, 3, 8, 3},   {TIM8_BASE, GPIOC_BASE, 4, 9, 3},
    {TIM12_BASE, GPIOB_BASE, 1, 14, 9}, {TIM12_BASE, GPIOB_BASE, 2, 15, 9},
};
static const uint32_t timers[] = {TIM1_BASE, TIM3_BASE, TIM4_BASE,
                                  TIM5_BASE, TIM8_BASE, TIM12_BASE};
static const uint32_t ports[] = {GPIOA_BASE, GPIOB_BASE, GPIOC_BASE, GPIOD_BASE, GPIOE_BASE};

static int clear(void **state) {
  (void)state;
  memset(st_fake_periph, 0, sizeof st_fake_periph);
  return 0;
}

static uint32_t field2(uint32_t reg, uint8_t pin) { return (reg >> (2u * pin)) & 3u; }

/* MODER of every port: `mode` on the given channels' pins, 0 (the fake's reset) elsewhere. */
static void assert_moder(uint8_t first, uint8_t count, uint32_t mode, uint32_t rest_mode,
                         uint8_t rest_count) {
  for (unsigned p = 0; p < 5; p++) {
    uint32_t want = 0;
    for (uint8_t c = 0; c < 22; c++) {
      if (map[c].port != ports[p]) continue;
      if (c >= first && c < first + count)
        want |= mode << (2u * map[c].pin);
      else if (c < rest_count)
        want |= rest_mode << (2u * map[c].pin);
    }
    assert_int_equal(GPIO_MODER(ports[p]), want);
  }
}

static void test_reset_drives_every_channel_pin_to_output_low_with_pull_down(void **state) {
  (void)state;
  cm_port_pins_off_at_reset();
  assert_int_equal(RCC_AHB1ENR & 0x1Fu, 0x1Fu);
  assert_moder(0, 22, GPIO_MODE_OUT, 0, 0);
  for (uint8_t c = 0; c < 22; c++) {
    assert_int_equal(field2(GPIO_PUPDR(map[c].port), map[c].pin), GPIO_PULL_DOWN);
  }
}

static void test_init_hands_the_22_pins_to_their_timers_with_the_documented_af(void **state) {
  (void)state;
  cm_port_pins_off_at_reset();
  hal_pwm_init(22);
  assert_moder(0, 22, GPIO_MODE_AF, 0, 0);
  for (uint8_t c = 0; c < 22; c++) {
    const uint32_t afr = GPIO_AFR(map[c].port, map[c].pin >> 3);
    assert_int_equal((afr >> (4u * (map[c].pin & 7u))) & 0xFu, map[c].af);
    assert_int_equal(field2(GPIO_OSPEEDR(map[c].port), map[c].pin), GPIO_SPEED_MEDIUM);
    assert_true(TIM_CCER(map[c].tim) & TIM_CCER_CCE(map[c].ch));
  }
  assert_int_equal(RCC_APB2ENR & 3u, 3u);       /* TIM1, TIM8 */
  assert_int_equal(RCC_APB1ENR & 0x4Eu, 0x4Eu); /* TIM3, TIM4, TIM5, TIM12 */
}

static void test_timers_count_one_tick_per_100us_and_start_forced_low(void **state) {
  (void)state;
  hal_pwm_init(22);
  for (unsigned i = 0; i < 6; i++) {
    const uint32_t t = timers[i];
    const int apb2 = t == TIM1_BASE || t == TIM8_BASE;
    assert_int_equal(TIM_PSC(t), apb2 ? 16799u : 8399u); /* 168 or 84 MHz / 10 kHz */
    assert_int_equal(TIM_CR1(t) & TIM_CR1_CEN, TIM_CR1_CEN);
    assert_int_equal(TIM_CCMR1(t), 0x4848u); /* OC1M = OC2M = forced low, preload */
    if (t != TIM12_BASE) assert_int_equal(TIM_CCMR2(t), 0x4848u);
    if (apb2) assert_true(TIM_BDTR(t) & TIM_BDTR_MOE);
  }
  /* TIM12 has no channel 3/4 registers: the port must not write them. */
  assert_int_equal(TIM_CCMR2(TIM12_BASE), 0u);
  assert_int_equal(TIM_CCR(TIM12_BASE, 3u), 0u);
}

static void test_nine_channel_init_leaves_the_other_pins_output_low(void **state) {
  (void)state;
  cm_port_pins_off_at_reset();
  hal_pwm_init(9);
  assert_moder(0, 9, GPIO_MODE_AF, GPIO_MODE_OUT, 22);
  for (uint8_t c = 9; c < 22; c++) assert_false(TIM_CCER(map[c].tim) & TIM_CCER_CCE(map[c].ch));
}

static void test_period_sets_pwm_mode_a_2_tick_margin_and_zero_fallback_preloads(void **state) {
  uint16_t hi[22];
  (void)state;
  for (uint8_t c = 0; c < 22; c++) hi[c] = (uint16_t)(c * 5u);
  hal_pwm_init(22);
  hal_pwm_period(hi, 22, 100);
  for (unsigned i = 0; i < 6; i++) {
    const uint32_t t = timers[i];
    assert_int_equal(TIM_ARR(t), 101u);
    assert_int_equal(TIM_EGR(t), TIM_EGR_UG);
    assert_int_equal(TIM_CCMR1(t), 0x6868u); /* PWM mode 1, preload */
    if (t != TIM12_BASE) assert_int_equal(TIM_CCMR2(t), 0x6868u);
  }
  /* After the update event the preloads hold 0: an unrenewed period ends all low. */
  for (uint8_t c = 0; c < 22; c++) assert_int_equal(TIM_CCR(map[c].tim, map[c].ch), 0u);
}

static void test_all_off_forces_every_output_low_at_once(void **state) {
  uint16_t hi[22];
  (void)state;
  for (uint8_t c = 0; c < 22; c++) hi[c] = 50;
  hal_pwm_init(22);
  hal_pwm_period(hi, 22, 100);
  hal_pwm_all_off();
  for (unsigned i = 0; i < 6; i++) {
    assert_int_equal(TIM_CCMR1(timers[i]), 0x4848u);
    if (timers[i] != TIM12_BASE) assert_int_equal(TIM_CCMR2(timers[i]), 0x4848u);
  }
}

static void test_levels_read_each_channel_from_its_own_pin(void **state) {
  (void)state;
  hal_pwm_init(22);
  assert_int_equal(hal_pwm_levels(), 0u);
  GPIO_IDR(GPIOE_BASE) = 1u << 9;  /* channel 0 */
  GPIO_IDR(GPIOA_BASE) = 1u << 2;  /* channel 14 */
  GPIO_IDR(GPIOB_BASE) = 1u << 15; /* channel 21 */
  assert_int_equal(hal_pwm_levels(), (1u << 0) | (1u << 14) | (1u << 21));
}

static void test_watchdog_prescaler_and_reload_give_the_timeout_at_32khz(void **state) {
  (void)state;
  hal_wdt_start(3000); /* /32: one count per ms */
  assert_int_equal(IWDG_PR, 3u);
  assert_int_equal(IWDG_RLR, 3000u);
  assert_int_equal(IWDG_KR, IWDG_KEY_RELOAD);
  hal_wdt_start(100); /* /4: 8 counts per ms */
  assert_int_equal(IWDG_PR, 0u);
  assert_int_equal(IWDG_RLR, 800u);
  hal_wdt_start(20000); /* /256 */
  assert_int_equal(IWDG_PR, 6u);
  assert_int_equal(IWDG_RLR, 2500u); /* 125 counts per s */
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test_setup(test_reset_drives_every_channel_pin_to_output_low_with_pull_down,
                             clear),
      cmocka_unit_test_setup(test_init_hands_the_22_pins_to_their_timers_with_the_documented_af,
                             clear),
      cmocka_unit_test_setup(test_timers_count_one_tick_per_100us_and_start_forced_low, clear),
      cmocka_unit_test_setup(test_nine_channel_init_leaves_the_other_pins_output_low, clear),
      cmocka_unit_test_setup(test_period_sets_pwm_mode_a_2_tick_margin_and_zero_fallback_preloads,
                             clear),
      cmocka_unit_test_setup(test_all_off_forces_every_output_low_at_once, clear),
      cmocka_unit_test_setup(test_levels_read_each_channel_from_its_own_pin, clear),
      cmocka_unit_test_setup(test_watchdog_prescaler_and_reload_give_the_timeout_at_32khz, clear),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
