/* Guard: every limit holds at run time, also for tables that passed validation. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <cmocka.h>

#include "fake_host.h"
#include "sma/guard.h"
#include "test_support.h"

static ts_spec spec;
static uint8_t bytes[SMA_TABLE_MAX_BYTES];
static sma_table tab;
static sma_guard g;
static uint16_t duty[SMA_MAX_CHANNELS], hi[SMA_MAX_CHANNELS];
static sma_fw fw;

static void build_valid(void) {
  sma_error err;
  const uint32_t len = ts_build(&spec, bytes);
  assert_int_equal(sma_table_validate(&tab, bytes, len, &err), SMA_OK);
  sma_guard_reset(&g, &tab);
}

/* Propose ch0 at d (others 0) for one period. */
static sma_guard_result ch0(uint16_t d) {
  memset(duty, 0, sizeof duty);
  duty[0] = d;
  return sma_guard_period(&g, &tab, duty, hi);
}

static int setup(void **state) {
  (void)state;
  fake_hal_reset(true);
  host_reset();
  ts_spec_init(&spec, 100, 9, 2);
  return 0;
}

/*
 * Two patterns each fine alone (validated), but run back to back the second breaks the
 * first's cooldown: the guard holds the coil off, reports the hold, and releases it once
 * cooled.
 */
static void a_mixed_pattern_run_that_breaks_cooldown_is_held(void **state) {
  sma_guard_result r;
  int i;
  (void)state;
  spec.types[0].cooldown_base_ticks = 500;
  spec.step_count = 4;
  spec.pattern_count = 2;
  spec.duration[0] = 300; /* A: ch0 on 3 periods, off 6 */
  spec.duty[0][0] = 1000;
  spec.duration[1] = 600;
  spec.duration[2] = 100; /* B: ch0 on 1 period, off 6 */
  spec.duty[2][0] = 1000;
  spec.duration[3] = 600;
  spec.patterns[0].step_count = 2;
  memcpy(spec.patterns[1].name, "P1", 3);
  spec.patterns[1].first_step = 2;
  spec.patterns[1].step_count = 2;
  build_valid();
  for (i = 0; i < 3; i++) assert_int_equal(ch0(1000).held_mask, 0);
  assert_int_equal(ch0(0).held_mask, 0); /* A's off step begins; B is started here */
  r = ch0(1000);                         /* B's on step: 100 of 500 ticks cooled */
  assert_int_equal(r.fault, SMA_OK);
  assert_int_equal(r.held_mask, 1u);
  assert_int_equal(r.hold_started, 1u);
  assert_int_equal(g.hold_code[0], SMA_E_COOLDOWN);
  assert_int_equal(hi[0], 0);
  for (i = 0; i < 3; i++) assert_int_equal(ch0(1000).held_mask, 1u); /* 200..400 cooled */
  r = ch0(1000); /* held periods count as off: 500 ticks cooled now */
  assert_int_equal(r.held_mask, 0u);
  assert_int_equal(r.hold_ended, 1u);
  assert_int_equal(hi[0], 100);
}

/* The same through the whole firmware: pins stay low and a HOLD event names E_COOLDOWN. */
static void the_firmware_reports_a_cooldown_hold_and_keeps_the_pin_low(void **state) {
  host_event ev[256];
  const host_frame *f;
  uint8_t mask = SMA_TLM_EDGES | SMA_TLM_EVENTS, p1 = 1;
  int n, i, holds = 0;
  uint8_t slot;
  uint32_t next;
  sma_error err;
  (void)state;
  spec.types[0].cooldown_base_ticks = 500;
  spec.step_count = 4;
  spec.pattern_count = 2;
  spec.duration[0] = 300;
  spec.duty[0][0] = 1000;
  spec.duration[1] = 600;
  spec.duration[2] = 100;
  spec.duty[2][0] = 1000;
  spec.duration[3] = 600;
  spec.patterns[0].step_count = 2;
  memcpy(spec.patterns[1].name, "P1", 3);
  spec.patterns[1].first_step = 2;
  spec.patterns[1].step_count = 2;
  {
    const uint32_t len = ts_build(&spec, bytes);
    sma_store s;
    sma_table t;
    sma_store_boot(&s, &t, 9, 100);
    assert_int_equal(sma_store_begin(&s, len, sma_get32(bytes + len - 4), &slot), 0);
    assert_int_equal(sma_store_block(&s, 0, bytes, len, &next), 0);
    assert_int_equal(sma_store_end(&s, &t, 9, 100, &err), 0);
  }
  sma_fw_init(&fw, sma_board_by_channels(9), HAL_RESET_POWER_ON);
  assert_true(fw.have_table);
  assert_non_null(host_cmd(&fw, SMA_MSG_CONNECT, 1, NULL, 0));
  assert_non_null(host_cmd(&fw, SMA_MSG_TELEMETRY_CFG, 2, &mask, 1));
  f = host_cmd(&fw, SMA_MSG_RUN, 3, (const uint8_t[]){0}, 1);
  assert_int_equal(f->p[0], 0);
  host_run_ticks(&fw, 350);                  /* A: on 1..300, off from 301 */
  f = host_cmd(&fw, SMA_MSG_RUN, 4, &p1, 1); /* switch to B at the boundary of tick 401 */
  assert_int_equal(f->p[0], 0);
  for (i = 0; i < 300; i++) {
    host_run_ticks(&fw, 1);
    if (fake_now >= 401 && fake_now < 801) assert_int_equal(fake_levels & 1u, 0);
  }
  n = host_events(ev, 256);
  for (i = 0; i < n; i++) {
    if (ev[i].kind == SMA_EV_HOLD && ev[i].b == 1) {
      holds++;
      assert_int_equal(ev[i].channel, 0);
      assert_int_equal(ev[i].a, SMA_E_COOLDOWN);
      assert_int_equal(ev[i].tick, 401);
    }
  }
  assert_int_equal(holds, 1);
  assert_int_equal(sma_fw_state(&fw), SMA_STATE_RUNNING);
}

/* Flash rot after validation: a step's duty now exceeds max_duty -> fault, all off. */
static void a_duty_above_max_faults_and_drives_everything_off(void **state) {
  sma_guard_result r;
  (void)state;
  spec.types[0].max_duty_pm = 500;
  spec.duty[0][0] = 400;
  spec.duty[0][4] = 300;
  build_valid();
  memset(duty, 0, sizeof duty);
  duty[0] = 400;
  duty[4] = 900; /* what a rotten step would propose */
  r = sma_guard_period(&g, &tab, duty, hi);
  assert_int_equal(r.fault, SMA_E_DUTY);
  assert_int_equal(r.fault_channel, 4);
  assert_int_equal(hi[0], 0);
  assert_int_equal(hi[4], 0);
}

/* Stretched timing: more consecutive on periods than max_on_ticks allows -> fault. */
static void an_on_time_beyond_max_faults(void **state) {
  sma_guard_result r;
  (void)state;
  spec.types[0].max_on_ticks = 300;
  spec.types[0].cooldown_base_ticks = 100;
  spec.duration[0] = 300;
  spec.duty[0][0] = 1000;
  spec.duration[1] = 200;
  build_valid();
  assert_int_equal(ch0(1000).fault, SMA_OK);
  assert_int_equal(ch0(1000).fault, SMA_OK);
  assert_int_equal(ch0(1000).fault, SMA_OK);
  r = ch0(1000);
  assert_int_equal(r.fault, SMA_E_ON_TIME);
  assert_int_equal(r.fault_channel, 0);
  assert_int_equal(hi[0], 0);
}

static void more_channels_on_than_the_supply_allows_faults(void **state) {
  sma_guard_result r;
  (void)state;
  spec.max_channels_on = 2;
  spec.duty[0][0] = 100;
  spec.duty[0][1] = 100;
  build_valid();
  memset(duty, 0, sizeof duty);
  duty[0] = duty[1] = duty[2] = 100;
  r = sma_guard_period(&g, &tab, duty, hi);
  assert_int_equal(r.fault, SMA_E_CHANNELS_ON);
  assert_int_equal(r.fault_channel, -1);
  assert_int_equal(hi[0] | hi[1] | hi[2], 0);
}

/* Budget: burst 150 ticks, sustain 10 %: full duty is held once the bucket is empty. */
static void an_exhausted_duty_budget_holds_the_coil(void **state) {
  sma_guard_result r;
  (void)state;
  spec.types[0].budget_burst_ticks = 150;
  spec.types[0].budget_sustain_pm = 100;
  spec.duty[0][0] = 100;
  build_valid();
  assert_int_equal(ch0(1000).held_mask, 0); /* level 150 (cap) - 100 = 50 ticks */
  r = ch0(1000);                            /* needs 100, has 50 + 10 refilled */
  assert_int_equal(r.fault, SMA_OK);
  assert_int_equal(r.held_mask, 1u);
  assert_int_equal(g.hold_code[0], SMA_E_BUDGET);
  assert_int_equal(hi[0], 0);
}

/* Thermal: heats past the limit -> held until it has cooled to resume, then released. */
static void a_hot_coil_is_held_until_it_cools_to_resume(void **state) {
  sma_guard_result r;
  int i, held = 0;
  (void)state;
  spec.types[0].heat_cool_q16 = 6554; /* ~10 % per period */
  spec.types[0].heat_gain_mk = 10000;
  spec.types[0].heat_limit_mk = 50000;
  spec.types[0].heat_resume_mk = 20000;
  spec.duty[0][0] = 100;
  build_valid();
  for (i = 0; i < 20; i++) {
    r = ch0(1000);
    if (r.held_mask) break;
  }
  assert_true(i < 20);
  assert_int_equal(g.hold_code[0], SMA_E_THERMAL);
  assert_true(g.ls.ch[0].heat <= 50000u);
  for (i = 0; i < 100; i++) {
    const uint32_t before = g.ls.ch[0].heat;
    r = ch0(1000);
    if (!r.held_mask) {
      assert_true(before <= 20000u); /* released only once cooled to resume */
      break;
    }
    assert_true(before > 20000u); /* still hotter than resume: stays held */
    held++;
  }
  assert_true(held > 1); /* a hysteresis hold, not a single skipped period */
  assert_int_equal(r.hold_ended, 1u);
  assert_true(g.ls.ch[0].heat <= 50000u);
}

/* Uploaded into an empty board the guard starts at rest; a later upload keeps the heat. */
static void the_guard_starts_at_rest_and_keeps_heat_across_uploads(void **state) {
  const uint8_t zero = 0;
  uint8_t seq = 1;
  uint32_t len, heat;
  (void)state;
  spec.types[0].budget_burst_ticks = 1000; /* a real budget: 1000 ticks, 20 % sustained */
  spec.types[0].budget_sustain_pm = 200;
  spec.types[0].heat_cool_q16 = 655;
  spec.types[0].heat_gain_mk = 500;
  spec.types[0].cooldown_base_ticks = 100;
  spec.duty[0][0] = 200;
  len = ts_build(&spec, bytes);
  sma_fw_init(&fw, sma_board_by_channels(9), HAL_RESET_POWER_ON);
  host_cmd(&fw, SMA_MSG_CONNECT, 0, NULL, 0);
  assert_int_equal(host_upload(&fw, bytes, len, &seq), 0);
  assert_int_equal(fw.guard.ls.ch[0].level, 1000u * 1000u); /* full budget, not empty */
  assert_int_equal(fw.guard.ls.ch[0].off_run, SMA_COOL);
  assert_int_equal(host_cmd(&fw, SMA_MSG_RUN, seq++, &zero, 1)->p[0], 0);
  host_run_ticks(&fw, 1000);
  assert_int_equal(fw.held_mask, 0);
  host_cmd(&fw, SMA_MSG_STOP, seq++, NULL, 0);
  heat = fw.guard.ls.ch[0].heat;
  assert_true(heat > 0u);
  spec.duty[0][0] = 150; /* another table: the coil is as warm as it was */
  len = ts_build(&spec, bytes);
  assert_int_equal(host_upload(&fw, bytes, len, &seq), 0);
  assert_int_equal(fw.guard.ls.ch[0].heat, heat);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test_setup(a_mixed_pattern_run_that_breaks_cooldown_is_held, setup),
      cmocka_unit_test_setup(the_firmware_reports_a_cooldown_hold_and_keeps_the_pin_low, setup),
      cmocka_unit_test_setup(a_duty_above_max_faults_and_drives_everything_off, setup),
      cmocka_unit_test_setup(an_on_time_beyond_max_faults, setup),
      cmocka_unit_test_setup(more_channels_on_than_the_supply_allows_faults, setup),
      cmocka_unit_test_setup(an_exhausted_duty_budget_holds_the_coil, setup),
      cmocka_unit_test_setup(a_hot_coil_is_held_until_it_cools_to_resume, setup),
      cmocka_unit_test_setup(the_guard_starts_at_rest_and_keeps_heat_across_uploads, setup),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
