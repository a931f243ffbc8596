/* Unit tests of the mps2 port's tick-driven PWM (mps2_pwm.c) against the hal_pwm.h contract,
   run on the M4 in QEMU: edge ticks, whole-period channels, missing renewals, all-off. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "hal_pwm.h"
#include "mps2_port.h"

#define P 20u

/* Last period call: its tick and the hi values given (the contract's definition of a level). */
static uint32_t last_b;
static uint16_t last_hi[22];
static int have_period;

static void period(uint32_t n, const uint16_t *hi, uint8_t count) {
  hal_pwm_period(hi, count, P);
  last_b = n;
  for (uint8_t c = 0; c < 22; c++) last_hi[c] = c < count ? hi[c] : 0;
  have_period = 1;
}

/* Levels hal_pwm.h prescribes at the end of tick n: high from b for min(hi, P) ticks. */
static uint32_t expected(uint32_t n) {
  uint32_t m = 0;
  if (!have_period) return 0;
  for (uint8_t c = 0; c < 22; c++) {
    uint32_t len = last_hi[c] < P ? last_hi[c] : P;
    if (n - last_b < len) m |= 1u << c;
  }
  return m;
}

/* One tick n: begin, optional period call, end; returns the levels after it. */
static uint32_t tick(uint32_t n, const uint16_t *hi, uint8_t count) {
  mps2_pwm_tick_begin(n);
  if (hi != NULL) period(n, hi, count);
  mps2_pwm_tick_end(n);
  return hal_pwm_levels();
}

static int reset(void **state) {
  (void)state;
  hal_pwm_init(22);
  have_period = 0;
  return 0;
}

static void test_channel_rises_at_the_boundary_and_falls_exactly_hi_ticks_later(void **state) {
  uint16_t hi[22] = {1, 5, 19, 0, 7};
  uint32_t n;
  (void)state;
  assert_int_equal(tick(100, hi, 5), 0x17u); /* channels 0, 1, 2, 4 high; 3 (hi 0) low */
  for (n = 101; n < 100 + P; n++) assert_int_equal(tick(n, NULL, 0), expected(n));
  assert_int_equal(tick(101, NULL, 0) & 1u, 0u); /* hi 1: low from b + 1 */
  assert_int_equal(expected(104) & 2u, 2u);
  assert_int_equal(expected(105) & 2u, 0u);
}

static void test_whole_period_channel_stays_high_while_renewed_without_a_low_tick(void **state) {
  uint16_t hi[22] = {P, P + 3};
  uint32_t n;
  (void)state;
  for (n = 1; n <= 10 * P; n++) {
    uint32_t lv = tick(n, (n - 1) % P == 0 ? hi : NULL, 2);
    assert_int_equal(lv, 3u);
  }
}

static void test_missing_renewal_at_a_boundary_drops_every_channel_there(void **state) {
  uint16_t hi[22] = {P, 3, P};
  uint32_t n;
  (void)state;
  assert_int_equal(tick(1, hi, 3), 7u);
  for (n = 2; n < 1 + P; n++) assert_int_equal(tick(n, NULL, 0), n < 4 ? 7u : 5u);
  /* Boundary 1 + P passes without a call: treated as all zeros. */
  assert_int_equal(tick(1 + P, NULL, 0), 0u);
  for (n = 2 + P; n < 1 + 3 * P; n++) assert_int_equal(tick(n, NULL, 0), 0u);
}

static void test_all_off_drops_every_channel_at_once_until_the_next_period(void **state) {
  uint16_t hi[22];
  uint32_t n;
  uint8_t c;
  (void)state;
  for (c = 0; c < 22; c++) hi[c] = (uint16_t)(P - c % 4u);
  assert_int_equal(tick(1, hi, 22), 0x3FFFFFu);
  mps2_pwm_tick_begin(2);
  hal_pwm_all_off();
  mps2_pwm_tick_end(2);
  assert_int_equal(hal_pwm_levels(), 0u);
  for (n = 3; n <= P; n++) assert_int_equal(tick(n, NULL, 0), 0u);
  assert_int_equal(tick(P + 1, hi, 22), 0x3FFFFFu);
}

static void test_channels_beyond_the_configured_count_never_go_high(void **state) {
  uint16_t hi[22];
  uint8_t c;
  (void)state;
  hal_pwm_init(9);
  for (c = 0; c < 22; c++) hi[c] = 10;
  assert_int_equal(tick(1, hi, 22), 0x1FFu);
}

static void test_random_periods_and_skipped_renewals_follow_the_contract(void **state) {
  uint32_t seed = 2024u, n, next_b = 1;
  uint16_t hi[22];
  (void)state;
  for (n = 1; n < 40000u; n++) {
    int call = 0;
    if (n == next_b) {
      seed = seed * 1664525u + 1013904223u;
      call = (seed >> 28) != 0u; /* 1 in 16 boundaries is skipped */
      next_b += P;
      for (uint8_t c = 0; c < 22; c++) {
        seed = seed * 1664525u + 1013904223u;
        hi[c] = (uint16_t)((seed >> 8) % (P + 6u)); /* 0 .. P + 5 */
      }
    }
    if (!call && n == last_b + P) have_period = 0; /* a skipped boundary: all zeros */
    uint32_t lv = tick(n, call ? hi : NULL, 22);
    assert_int_equal(lv, expected(n));
  }
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test_setup(test_channel_rises_at_the_boundary_and_falls_exactly_hi_ticks_later,
                             reset),
      cmocka_unit_test_setup(test_whole_period_channel_stays_high_while_renewed_without_a_low_tick,
                             reset),
      cmocka_unit_test_setup(test_missing_renewal_at_a_boundary_drops_every_channel_there, reset),
      cmocka_unit_test_setup(test_all_off_drops_every_channel_at_once_until_the_next_period, reset),
      cmocka_unit_test_setup(test_channels_beyond_the_configured_count_never_go_high, reset),
      cmocka_unit_test_setup(test_random_periods_and_skipped_renewals_follow_the_contract, reset),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
