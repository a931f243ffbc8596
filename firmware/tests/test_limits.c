/* Unit tests of limits.c: each limit of spec 4.2 broken and just kept, holds, faults, order. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <string.h>

#include "sma/limits.h"
#include "test_support.h"

typedef struct {
  uint8_t bytes[SMA_TABLE_MAX_BYTES];
  sma_table t;
  sma_limits_state s;
} fixture;

/* Two channels, P = 100 ticks, one coil type given by the caller (parsed, not run-checked). */
static void setup_table(fixture *f, const sma_coil_type *ct, uint8_t max_on) {
  ts_spec s;
  uint32_t len;
  ts_spec_init(&s, 100, 2, 1);
  memcpy(s.types[0].name, "T0", 2);
  s.types[0] = *ct;
  memcpy(s.types[0].name, "T0\0\0\0\0\0\0", 8);
  s.max_channels_on = max_on;
  len = ts_build(&s, f->bytes);
  assert_int_equal(sma_table_parse(&f->t, f->bytes, len, NULL), SMA_OK);
  sma_limits_reset(&f->s, &f->t);
}

/* Limits that never bind, to be narrowed one at a time. */
static sma_coil_type loose(void) {
  sma_coil_type c;
  memset(&c, 0, sizeof c);
  c.max_duty_pm = 1000;
  c.cooldown_pm = 0;
  c.max_on_ticks = 0xFFFFFFFFu;
  c.cooldown_base_ticks = 0;
  c.budget_burst_ticks = 4000000;
  c.budget_sustain_pm = 1000;
  c.heat_cool_q16 = 65535;
  c.heat_gain_mk = 0;
  c.heat_limit_mk = 1000000000u;
  c.heat_resume_mk = 0;
  return c;
}

/* Checks one period with channel 0 at d0 and channel 1 at d1, then advances if it passes. */
static sma_limits_verdict period(fixture *f, uint16_t d0, uint16_t d1) {
  const uint16_t d[2] = {d0, d1};
  const sma_limits_verdict v = sma_limits_check(&f->s, &f->t, d);
  if (v.code == SMA_OK) sma_limits_advance(&f->s, &f->t, d);
  return v;
}

/* Runs n periods that must all pass. */
static void run_ok(fixture *f, uint32_t n, uint16_t d0, uint16_t d1) {
  uint32_t i;
  for (i = 0; i < n; i++) assert_int_equal(period(f, d0, d1).code, SMA_OK);
}

static void test_rest_state_is_cool_with_full_budget_and_no_heat(void **state) {
  fixture f;
  sma_coil_type c = loose();
  (void)state;
  c.budget_burst_ticks = 1234;
  setup_table(&f, &c, 2);
  assert_int_equal(f.s.ch[1].on_run, 0);
  assert_int_equal(f.s.ch[1].off_run, SMA_COOL);
  assert_int_equal(f.s.ch[1].need_cool, 0);
  assert_int_equal(f.s.ch[1].level, 1234000);
  assert_int_equal(f.s.ch[1].heat, 0);
  assert_int_equal(f.s.ch[1].thermal_hold, 0);
}

static void test_hi_ticks_is_floor_of_period_times_duty(void **state) {
  fixture f;
  sma_coil_type c = loose();
  (void)state;
  setup_table(&f, &c, 2);
  assert_int_equal(sma_duty_hi_ticks(&f.t, 0), 0);
  assert_int_equal(sma_duty_hi_ticks(&f.t, 9), 0);
  assert_int_equal(sma_duty_hi_ticks(&f.t, 10), 1);
  assert_int_equal(sma_duty_hi_ticks(&f.t, 999), 99);
  assert_int_equal(sma_duty_hi_ticks(&f.t, 1000), 100);
}

static void test_check_does_not_change_the_state(void **state) {
  fixture f;
  sma_limits_state before;
  sma_coil_type c = loose();
  const uint16_t d[2] = {1000, 1000};
  (void)state;
  c.heat_gain_mk = 5000;
  setup_table(&f, &c, 1);
  run_ok(&f, 3, 700, 0);
  memcpy(&before, &f.s, sizeof before);
  (void)sma_limits_check(&f.s, &f.t, d);
  assert_memory_equal(&before, &f.s, sizeof before);
}

static void test_duty_above_max_is_e_duty_and_max_itself_passes(void **state) {
  fixture f;
  sma_coil_type c = loose();
  sma_limits_verdict v;
  (void)state;
  c.max_duty_pm = 600;
  setup_table(&f, &c, 2);
  v = period(&f, 0, 601);
  assert_int_equal(v.code, SMA_E_DUTY);
  assert_int_equal(v.channel, 1);
  assert_int_equal(v.fault_code, SMA_E_DUTY);
  assert_int_equal(v.fault_mask, 2u);
  assert_int_equal(v.held_mask, 0u);
  assert_int_equal(period(&f, 600, 600).code, SMA_OK);
}

/* base 200 ticks + 500 per mille of the on-run. */
static sma_coil_type with_cooldown(void) {
  sma_coil_type c = loose();
  c.cooldown_base_ticks = 200;
  c.cooldown_pm = 500;
  return c;
}

static void test_restart_before_cooldown_is_e_cooldown_and_after_it_passes(void **state) {
  fixture f;
  sma_coil_type c = with_cooldown();
  sma_limits_verdict v;
  (void)state;
  setup_table(&f, &c, 2);
  run_ok(&f, 4, 1000, 0); /* on-run 400 ticks: needs 200 + 200 = 400 ticks off */
  run_ok(&f, 3, 0, 0);    /* 300 ticks off */
  assert_int_equal(f.s.ch[0].need_cool, 400);
  assert_int_equal(f.s.ch[0].off_run, 300);
  v = period(&f, 10, 0);
  assert_int_equal(v.code, SMA_E_COOLDOWN);
  assert_int_equal(v.channel, 0);
  assert_int_equal(v.held_mask, 1u);
  assert_int_equal(v.fault_mask, 0u);
  run_ok(&f, 1, 0, 0); /* 400 ticks off: cooled */
  assert_int_equal(f.s.ch[0].off_run, SMA_COOL);
  assert_int_equal(f.s.ch[0].need_cool, 0);
  assert_int_equal(period(&f, 10, 0).code, SMA_OK);
}

static void test_cooldown_scales_with_the_length_of_the_on_run(void **state) {
  fixture f;
  sma_coil_type c = with_cooldown();
  (void)state;
  setup_table(&f, &c, 2);
  run_ok(&f, 8, 1000, 0); /* on-run 800: needs 200 + 400 = 600 off */
  run_ok(&f, 5, 0, 0);
  assert_int_equal(f.s.ch[0].need_cool, 600);
  assert_int_equal(period(&f, 1000, 0).code, SMA_E_COOLDOWN);
  run_ok(&f, 1, 0, 0);
  assert_int_equal(period(&f, 1000, 0).code, SMA_OK);
}

static void test_cooldown_depends_on_on_time_not_on_duty(void **state) {
  fixture f;
  sma_coil_type c = with_cooldown();
  (void)state;
  setup_table(&f, &c, 2);
  run_ok(&f, 4, 10, 0); /* a low duty still counts whole periods on */
  run_ok(&f, 1, 0, 0);
  assert_int_equal(f.s.ch[0].need_cool, 400);
}

static void test_zero_cooldown_is_cool_after_one_off_period(void **state) {
  fixture f;
  sma_coil_type c = loose();
  (void)state;
  setup_table(&f, &c, 2);
  run_ok(&f, 5, 1000, 0);
  run_ok(&f, 1, 0, 0);
  assert_int_equal(f.s.ch[0].on_run, 0);
  assert_int_equal(f.s.ch[0].off_run, SMA_COOL);
  assert_int_equal(period(&f, 1000, 0).code, SMA_OK);
}

static void test_need_cool_saturates_below_cool(void **state) {
  fixture f;
  sma_coil_type c = loose();
  (void)state;
  c.cooldown_base_ticks = 0xFFFFFFF0u;
  c.cooldown_pm = 65535;
  setup_table(&f, &c, 2);
  run_ok(&f, 3, 1000, 0);
  run_ok(&f, 1, 0, 0);
  assert_int_equal(f.s.ch[0].need_cool, 0xFFFFFFFEu);
  assert_int_equal(f.s.ch[0].off_run, 100);
  assert_int_equal(period(&f, 1000, 0).code, SMA_E_COOLDOWN);
}

static void test_on_run_saturates_below_cool(void **state) {
  fixture f;
  sma_coil_type c = loose();
  const uint16_t d[2] = {1000, 0};
  (void)state;
  setup_table(&f, &c, 2);
  f.s.ch[0].on_run = 0xFFFFFFF0u;
  sma_limits_advance(&f.s, &f.t, d);
  assert_int_equal(f.s.ch[0].on_run, 0xFFFFFFFEu);
}

static void test_on_run_beyond_max_on_is_e_on_time_and_max_itself_passes(void **state) {
  fixture f;
  sma_coil_type c = loose();
  sma_limits_verdict v;
  (void)state;
  c.max_on_ticks = 500;
  setup_table(&f, &c, 2);
  run_ok(&f, 5, 0, 300); /* exactly 500 ticks */
  v = period(&f, 0, 300);
  assert_int_equal(v.code, SMA_E_ON_TIME);
  assert_int_equal(v.channel, 1);
  assert_int_equal(v.fault_code, SMA_E_ON_TIME);
  assert_int_equal(v.fault_mask, 2u);
  run_ok(&f, 1, 0, 0); /* a break resets the run */
  run_ok(&f, 5, 0, 300);
}

static void test_on_time_shorter_than_a_period_breaks_at_once(void **state) {
  fixture f;
  sma_coil_type c = loose();
  (void)state;
  c.max_on_ticks = 99;
  setup_table(&f, &c, 2);
  assert_int_equal(period(&f, 10, 0).code, SMA_E_ON_TIME);
}

/* burst 300 ticks, sustain 500 per mille: 50 ticks regained per 100-tick period. */
static sma_coil_type with_budget(void) {
  sma_coil_type c = loose();
  c.budget_burst_ticks = 300;
  c.budget_sustain_pm = 500;
  return c;
}

static void test_full_duty_beyond_the_burst_is_e_budget(void **state) {
  fixture f;
  sma_coil_type c = with_budget();
  sma_limits_verdict v;
  (void)state;
  setup_table(&f, &c, 2);
  /* 300 000 -> 200 000 -> 150 000 -> 100 000 -> 50 000 -> 0 milli-ticks */
  run_ok(&f, 5, 1000, 0);
  assert_int_equal(f.s.ch[0].level, 0);
  v = period(&f, 1000, 0);
  assert_int_equal(v.code, SMA_E_BUDGET);
  assert_int_equal(v.channel, 0);
  assert_int_equal(v.held_mask, 1u);
  assert_int_equal(v.fault_mask, 0u);
  /* what the sustain rate gives back (50 ticks = duty 500) is always allowed */
  assert_int_equal(period(&f, 500, 0).code, SMA_OK);
}

static void test_duty_at_the_sustain_rate_never_breaks_the_budget(void **state) {
  fixture f;
  sma_coil_type c = with_budget();
  (void)state;
  setup_table(&f, &c, 2);
  run_ok(&f, 10000, 500, 500);
  /* the refill is capped at the burst before the period's spending is taken off */
  assert_int_equal(f.s.ch[0].level, 250000);
}

static void test_budget_refills_up_to_the_burst_only(void **state) {
  fixture f;
  sma_coil_type c = with_budget();
  (void)state;
  setup_table(&f, &c, 2);
  run_ok(&f, 2, 1000, 0);
  assert_int_equal(f.s.ch[0].level, 150000);
  run_ok(&f, 10, 0, 0);
  assert_int_equal(f.s.ch[0].level, 300000);
}

/* About 10 % cooling per period, 10 000 mK gain at full duty (steady rise about 100 K). */
static sma_coil_type with_heat(void) {
  sma_coil_type c = loose();
  c.heat_cool_q16 = 6554;
  c.heat_gain_mk = 10000;
  c.heat_limit_mk = 27100;
  c.heat_resume_mk = 20000;
  return c;
}

static void test_heat_follows_the_integer_first_order_model(void **state) {
  fixture f;
  sma_coil_type c = with_heat();
  (void)state;
  setup_table(&f, &c, 2);
  run_ok(&f, 1, 1000, 500);
  assert_int_equal(f.s.ch[0].heat, 10000);
  assert_int_equal(f.s.ch[1].heat, 5000);
  run_ok(&f, 1, 1000, 0);
  assert_int_equal(f.s.ch[0].heat, 19000); /* 10000 - (10000*6554 >> 16) + 10000 */
  assert_int_equal(f.s.ch[1].heat, 4500);  /* 5000 - 500 */
  run_ok(&f, 1, 1000, 0);
  assert_int_equal(f.s.ch[0].heat, 27100);
}

static void test_heat_beyond_the_limit_is_e_thermal_and_the_limit_itself_passes(void **state) {
  fixture f;
  sma_coil_type c = with_heat();
  sma_limits_verdict v;
  (void)state;
  setup_table(&f, &c, 2);
  run_ok(&f, 3, 1000, 0);  /* reaches exactly 27 100 = limit */
  v = period(&f, 1000, 0); /* would be 34 390 */
  assert_int_equal(v.code, SMA_E_THERMAL);
  assert_int_equal(v.channel, 0);
  assert_int_equal(v.held_mask, 1u);
  assert_int_equal(v.fault_mask, 0u);
  /* 27100 - 2710 + 1000 at duty 100 stays below the limit */
  assert_int_equal(period(&f, 100, 0).code, SMA_OK);
}

static void test_thermal_hold_lasts_until_heat_is_back_to_resume(void **state) {
  fixture f;
  sma_coil_type c = with_heat();
  uint16_t driven[2];
  const uint16_t low[2] = {100, 0};
  sma_limits_verdict v;
  (void)state;
  setup_table(&f, &c, 2);
  run_ok(&f, 3, 1000, 0);
  {
    const uint16_t full[2] = {1000, 0};
    v = sma_limits_step(&f.s, &f.t, full, driven);
  }
  assert_int_equal(v.code, SMA_E_THERMAL);
  assert_int_equal(driven[0], 0);
  assert_int_equal(f.s.ch[0].heat, 24390); /* cooled as an off channel */
  assert_int_equal(f.s.ch[0].thermal_hold, 1);
  /* duty 100 would only reach 22 951, below the limit, but the hold persists */
  v = sma_limits_step(&f.s, &f.t, low, driven);
  assert_int_equal(v.code, SMA_E_THERMAL);
  assert_int_equal(v.held_mask, 1u);
  assert_int_equal(driven[0], 0);
  assert_int_equal(f.s.ch[0].heat, 21951);
  assert_int_equal(f.s.ch[0].thermal_hold, 1);
  v = sma_limits_step(&f.s, &f.t, low, driven); /* 19 756 <= 20 000: released after this */
  assert_int_equal(v.code, SMA_E_THERMAL);
  assert_int_equal(f.s.ch[0].heat, 19756);
  assert_int_equal(f.s.ch[0].thermal_hold, 0);
  v = sma_limits_step(&f.s, &f.t, low, driven);
  assert_int_equal(v.code, SMA_OK);
  assert_int_equal(driven[0], 100);
}

static void test_thermal_hold_releases_while_the_channel_proposes_off(void **state) {
  fixture f;
  sma_coil_type c = with_heat();
  uint16_t driven[2];
  const uint16_t off[2] = {0, 0};
  const uint16_t full[2] = {1000, 0};
  (void)state;
  setup_table(&f, &c, 2);
  run_ok(&f, 3, 1000, 0);
  (void)sma_limits_step(&f.s, &f.t, full, driven);
  assert_int_equal(f.s.ch[0].thermal_hold, 1);
  assert_int_equal(sma_limits_step(&f.s, &f.t, off, driven).code, SMA_OK);
  assert_int_equal(f.s.ch[0].thermal_hold, 1);
  (void)sma_limits_step(&f.s, &f.t, off, driven);
  assert_int_equal(f.s.ch[0].thermal_hold, 0);
}

static void test_more_channels_on_than_max_on_is_e_channels_on_with_channel_minus_1(void **state) {
  fixture f;
  sma_coil_type c = loose();
  sma_limits_verdict v;
  (void)state;
  setup_table(&f, &c, 1);
  v = period(&f, 100, 100);
  assert_int_equal(v.code, SMA_E_CHANNELS_ON);
  assert_int_equal(v.channel, -1);
  assert_int_equal(v.fault_code, SMA_E_CHANNELS_ON);
  assert_int_equal(v.fault_channel, -1);
  assert_int_equal(v.fault_mask, 3u);
  assert_int_equal(period(&f, 100, 0).code, SMA_OK);
  assert_int_equal(period(&f, 0, 1000).code, SMA_OK);
}

static void test_first_breach_is_by_channel_then_by_check_order(void **state) {
  fixture f;
  sma_coil_type c = with_cooldown();
  sma_limits_verdict v;
  (void)state;
  c.max_duty_pm = 800;
  setup_table(&f, &c, 1);
  run_ok(&f, 2, 500, 0);
  run_ok(&f, 1, 0, 0); /* channel 0 now owes cooldown */
  v = period(&f, 500, 900);
  assert_int_equal(v.code, SMA_E_COOLDOWN); /* channel 0 before channel 1 */
  assert_int_equal(v.channel, 0);
  assert_int_equal(v.fault_code, SMA_E_DUTY);
  assert_int_equal(v.fault_channel, 1);
  assert_int_equal(v.held_mask, 1u);
  assert_int_equal(v.fault_mask, 3u); /* channel 1's duty, plus two on with max_on 1 */
  assert_int_equal(v.chan_code[0], SMA_E_COOLDOWN);
  assert_int_equal(v.chan_code[1], SMA_E_DUTY);
  v = period(&f, 900, 0); /* duty is checked before cooldown on the same channel */
  assert_int_equal(v.code, SMA_E_DUTY);
}

static void test_channels_on_comes_after_every_per_channel_breach(void **state) {
  fixture f;
  sma_coil_type c = loose();
  sma_limits_verdict v;
  (void)state;
  c.max_on_ticks = 50;
  setup_table(&f, &c, 1);
  v = period(&f, 0, 100);
  assert_int_equal(v.code, SMA_E_ON_TIME);
  v = period(&f, 100, 100);
  assert_int_equal(v.code, SMA_E_ON_TIME);
  assert_int_equal(v.channel, 0);
  assert_int_equal(v.fault_code, SMA_E_ON_TIME);
}

static void test_step_drives_nothing_on_a_fault(void **state) {
  fixture f;
  sma_coil_type c = loose();
  uint16_t driven[2] = {7, 7};
  const uint16_t d[2] = {1000, 1000};
  sma_limits_verdict v;
  (void)state;
  setup_table(&f, &c, 1);
  v = sma_limits_step(&f.s, &f.t, d, driven);
  assert_int_equal(v.code, SMA_E_CHANNELS_ON);
  assert_int_equal(driven[0], 0);
  assert_int_equal(driven[1], 0);
  assert_int_equal(f.s.ch[0].on_run, 0); /* advanced as off */
}

static void test_step_holds_only_the_breaching_channel(void **state) {
  fixture f;
  sma_coil_type c = with_budget();
  uint16_t driven[2];
  const uint16_t d[2] = {1000, 1000};
  sma_limits_verdict v;
  (void)state;
  setup_table(&f, &c, 2);
  run_ok(&f, 5, 1000, 0);
  v = sma_limits_step(&f.s, &f.t, d, driven);
  assert_int_equal(v.code, SMA_E_BUDGET);
  assert_int_equal(v.held_mask, 1u);
  assert_int_equal(driven[0], 0);
  assert_int_equal(driven[1], 1000);
  assert_int_equal(f.s.ch[0].level, 50000); /* refilled as an off channel */
  assert_int_equal(f.s.ch[1].on_run, 100);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_rest_state_is_cool_with_full_budget_and_no_heat),
      cmocka_unit_test(test_hi_ticks_is_floor_of_period_times_duty),
      cmocka_unit_test(test_check_does_not_change_the_state),
      cmocka_unit_test(test_duty_above_max_is_e_duty_and_max_itself_passes),
      cmocka_unit_test(test_restart_before_cooldown_is_e_cooldown_and_after_it_passes),
      cmocka_unit_test(test_cooldown_scales_with_the_length_of_the_on_run),
      cmocka_unit_test(test_cooldown_depends_on_on_time_not_on_duty),
      cmocka_unit_test(test_zero_cooldown_is_cool_after_one_off_period),
      cmocka_unit_test(test_need_cool_saturates_below_cool),
      cmocka_unit_test(test_on_run_saturates_below_cool),
      cmocka_unit_test(test_on_run_beyond_max_on_is_e_on_time_and_max_itself_passes),
      cmocka_unit_test(test_on_time_shorter_than_a_period_breaks_at_once),
      cmocka_unit_test(test_full_duty_beyond_the_burst_is_e_budget),
      cmocka_unit_test(test_duty_at_the_sustain_rate_never_breaks_the_budget),
      cmocka_unit_test(test_budget_refills_up_to_the_burst_only),
      cmocka_unit_test(test_heat_follows_the_integer_first_order_model),
      cmocka_unit_test(test_heat_beyond_the_limit_is_e_thermal_and_the_limit_itself_passes),
      cmocka_unit_test(test_thermal_hold_lasts_until_heat_is_back_to_resume),
      cmocka_unit_test(test_thermal_hold_releases_while_the_channel_proposes_off),
      cmocka_unit_test(test_more_channels_on_than_max_on_is_e_channels_on_with_channel_minus_1),
      cmocka_unit_test(test_first_breach_is_by_channel_then_by_check_order),
      cmocka_unit_test(test_channels_on_comes_after_every_per_channel_breach),
      cmocka_unit_test(test_step_drives_nothing_on_a_fault),
      cmocka_unit_test(test_step_holds_only_the_breaching_channel),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
