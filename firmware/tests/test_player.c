/* Unit tests of player.c: periods per step, repeats, forever, end, stop, step-0 entries. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <string.h>

#include "sma/player.h"
#include "test_support.h"

typedef struct {
  uint8_t bytes[SMA_TABLE_MAX_BYTES];
  sma_table t;
  sma_player p;
} fixture;

/*
 * P = 50 ticks, 2 channels, 4 steps: step 0 = 3 periods (100,0), step 1 = 1 period (0,200),
 * step 2 = 2 periods (300,300), step 3 = 5 periods (0,400). Pattern 0 "A" = steps 0-2 with the
 * given repeat, pattern 1 "B" = steps 2-3 repeat 1.
 */
static void setup(fixture *f, uint16_t repeat_a) {
  ts_spec s;
  uint32_t len;
  ts_spec_init(&s, 50, 2, 4);
  s.duration[0] = 150;
  s.duty[0][0] = 100;
  s.duration[1] = 50;
  s.duty[1][1] = 200;
  s.duration[2] = 100;
  s.duty[2][0] = 300;
  s.duty[2][1] = 300;
  s.duration[3] = 250;
  s.duty[3][1] = 400;
  s.pattern_count = 2;
  memcpy(s.patterns[0].name, "A\0", 2);
  s.patterns[0].step_count = 3;
  s.patterns[0].repeat = repeat_a;
  memcpy(s.patterns[1].name, "B", 1);
  s.patterns[1].first_step = 2;
  s.patterns[1].step_count = 2;
  s.patterns[1].repeat = 1;
  len = ts_build(&s, f->bytes);
  assert_int_equal(sma_table_parse(&f->t, f->bytes, len, NULL), SMA_OK);
  sma_player_init(&f->p, &f->t);
}

/* Plays one period and checks its duties, its run flag and its step-0 flag. */
static void expect(fixture *f, bool running, uint16_t d0, uint16_t d1, bool entered0) {
  uint16_t d[2] = {0xFFFF, 0xFFFF};
  bool e0 = !entered0;
  assert_int_equal(sma_player_next_period(&f->p, d, &e0), running);
  assert_int_equal(d[0], d0);
  assert_int_equal(d[1], d1);
  assert_int_equal(e0, entered0);
}

/* One repetition of pattern A: 3 + 1 + 2 periods. */
static void expect_one_rep_of_a(fixture *f) {
  expect(f, true, 100, 0, true);
  expect(f, true, 100, 0, false);
  expect(f, true, 100, 0, false);
  expect(f, true, 0, 200, false);
  expect(f, true, 300, 300, false);
  expect(f, true, 300, 300, false);
}

static void test_player_before_start_proposes_all_off(void **state) {
  fixture f;
  (void)state;
  setup(&f, 1);
  expect(&f, false, 0, 0, false);
}

static void test_each_step_lasts_duration_over_p_periods(void **state) {
  fixture f;
  (void)state;
  setup(&f, 1);
  assert_int_equal(sma_player_start(&f.p, 0), SMA_OK);
  assert_int_equal(f.p.periods_left, 3);
  expect_one_rep_of_a(&f);
  assert_int_equal(f.p.period, 6);
}

static void test_finite_pattern_plays_repeat_times_then_ends_off(void **state) {
  fixture f;
  int r;
  (void)state;
  setup(&f, 3);
  assert_int_equal(sma_player_start(&f.p, 0), SMA_OK);
  for (r = 0; r < 3; r++) {
    assert_int_equal(f.p.rep, r);
    expect_one_rep_of_a(&f);
  }
  assert_false(f.p.running);
  expect(&f, false, 0, 0, false);
  expect(&f, false, 0, 0, false); /* stays ended */
  assert_int_equal(f.p.period, 18);
}

static void test_repeat_zero_plays_until_stopped(void **state) {
  fixture f;
  int r;
  (void)state;
  setup(&f, 0);
  assert_int_equal(sma_player_start(&f.p, 0), SMA_OK);
  for (r = 0; r < 1000; r++) expect_one_rep_of_a(&f);
  assert_true(f.p.running);
  assert_int_equal(f.p.rep, 1000);
}

static void test_stop_ends_the_run_at_the_next_period(void **state) {
  fixture f;
  (void)state;
  setup(&f, 0);
  assert_int_equal(sma_player_start(&f.p, 0), SMA_OK);
  expect(&f, true, 100, 0, true);
  sma_player_stop(&f.p);
  expect(&f, false, 0, 0, false);
  expect(&f, false, 0, 0, false);
}

static void test_restart_after_end_plays_from_step_0_again(void **state) {
  fixture f;
  (void)state;
  setup(&f, 1);
  assert_int_equal(sma_player_start(&f.p, 0), SMA_OK);
  expect_one_rep_of_a(&f);
  assert_int_equal(sma_player_start(&f.p, 0), SMA_OK);
  assert_int_equal(f.p.period, 0);
  expect_one_rep_of_a(&f);
  expect(&f, false, 0, 0, false);
}

static void test_start_mid_run_switches_pattern_at_its_first_step(void **state) {
  fixture f;
  (void)state;
  setup(&f, 0);
  assert_int_equal(sma_player_start(&f.p, 0), SMA_OK);
  expect(&f, true, 100, 0, true);
  assert_int_equal(sma_player_start(&f.p, 1), SMA_OK);
  expect(&f, true, 300, 300, true); /* B's step 0 is table step 2 */
  expect(&f, true, 300, 300, false);
  expect(&f, true, 0, 400, false);
}

static void test_pattern_with_offset_first_step_plays_its_own_steps(void **state) {
  fixture f;
  int i;
  (void)state;
  setup(&f, 1);
  assert_int_equal(sma_player_start(&f.p, 1), SMA_OK);
  expect(&f, true, 300, 300, true);
  expect(&f, true, 300, 300, false);
  for (i = 0; i < 5; i++) expect(&f, true, 0, 400, false);
  expect(&f, false, 0, 0, false);
}

static void test_start_of_missing_pattern_is_refused_and_changes_nothing(void **state) {
  fixture f;
  (void)state;
  setup(&f, 0);
  assert_int_equal(sma_player_start(&f.p, 2), SMA_E_PATTERN_COUNT);
  expect(&f, false, 0, 0, false);
  assert_int_equal(sma_player_start(&f.p, 0), SMA_OK);
  assert_int_equal(sma_player_start(&f.p, 255), SMA_E_PATTERN_COUNT);
  expect(&f, true, 100, 0, true);
}

static void test_entered_step0_may_be_null(void **state) {
  fixture f;
  uint16_t d[2];
  (void)state;
  setup(&f, 0);
  assert_int_equal(sma_player_start(&f.p, 0), SMA_OK);
  assert_true(sma_player_next_period(&f.p, d, NULL));
  assert_int_equal(d[0], 100);
}

static void test_single_period_pattern_enters_step0_every_period(void **state) {
  fixture f;
  ts_spec s;
  uint32_t len;
  int i;
  (void)state;
  ts_spec_init(&s, 7, 1, 1);
  s.duty[0][0] = 1000;
  s.patterns[0].repeat = 4;
  len = ts_build(&s, f.bytes);
  assert_int_equal(sma_table_parse(&f.t, f.bytes, len, NULL), SMA_OK);
  sma_player_init(&f.p, &f.t);
  assert_int_equal(sma_player_start(&f.p, 0), SMA_OK);
  for (i = 0; i < 4; i++) {
    uint16_t d = 0;
    bool e0 = false;
    assert_true(sma_player_next_period(&f.p, &d, &e0));
    assert_int_equal(d, 1000);
    assert_true(e0);
  }
  {
    uint16_t d = 1;
    assert_false(sma_player_next_period(&f.p, &d, NULL));
    assert_int_equal(d, 0);
  }
}

static void test_long_step_counts_periods_exactly(void **state) {
  fixture f;
  ts_spec s;
  uint32_t len, i;
  (void)state;
  ts_spec_init(&s, 1000, 1, 2);
  s.duration[0] = 1000u * 100000u; /* 100 000 periods */
  s.duty[0][0] = 1;
  s.duration[1] = 1000;
  s.patterns[0].repeat = 1;
  len = ts_build(&s, f.bytes);
  assert_int_equal(sma_table_parse(&f.t, f.bytes, len, NULL), SMA_OK);
  sma_player_init(&f.p, &f.t);
  assert_int_equal(sma_player_start(&f.p, 0), SMA_OK);
  for (i = 0; i < 100000; i++) {
    uint16_t d = 0;
    assert_true(sma_player_next_period(&f.p, &d, NULL));
    assert_int_equal(d, 1);
  }
  {
    uint16_t d = 9;
    assert_true(sma_player_next_period(&f.p, &d, NULL));
    assert_int_equal(d, 0);
    assert_false(sma_player_next_period(&f.p, &d, NULL));
  }
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_player_before_start_proposes_all_off),
      cmocka_unit_test(test_each_step_lasts_duration_over_p_periods),
      cmocka_unit_test(test_finite_pattern_plays_repeat_times_then_ends_off),
      cmocka_unit_test(test_repeat_zero_plays_until_stopped),
      cmocka_unit_test(test_stop_ends_the_run_at_the_next_period),
      cmocka_unit_test(test_restart_after_end_plays_from_step_0_again),
      cmocka_unit_test(test_start_mid_run_switches_pattern_at_its_first_step),
      cmocka_unit_test(test_pattern_with_offset_first_step_plays_its_own_steps),
      cmocka_unit_test(test_start_of_missing_pattern_is_refused_and_changes_nothing),
      cmocka_unit_test(test_entered_step0_may_be_null),
      cmocka_unit_test(test_single_period_pattern_enters_step0_every_period),
      cmocka_unit_test(test_long_step_counts_periods_exactly),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
