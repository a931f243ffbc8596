/* Firmware loop: tick-exact edges against the table schedule, run end, stop. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <cmocka.h>

#include "fake_host.h"
#include "test_support.h"

static sma_fw fw;
static ts_spec spec;
static uint8_t table[SMA_TABLE_MAX_BYTES];
static uint32_t table_len;
static host_event ev[8192];

typedef struct {
  uint32_t tick;
  uint8_t ch, level;
} edge;
static edge want[8192], got[8192];

static int setup(void **state) {
  (void)state;
  fake_hal_reset(true);
  host_reset();
  return 0;
}

/* Staggered duties: every channel has its own on-time, steps of different lengths. */
static void staggered(uint8_t channels, uint16_t period, uint16_t repeat) {
  uint16_t s, c;
  ts_spec_init(&spec, period, channels, 3);
  for (s = 0; s < 3; s++) {
    spec.duration[s] = (uint32_t)period * (s + 1u);
    for (c = 0; c < channels; c++) {
      spec.duty[s][c] = (c + s) % 3 ? (uint16_t)((c * 41u + s * 97u) % 850u + 100u) : 0u;
    }
  }
  spec.duty[2][2] = 1000; /* a channel high through a whole step: no edges inside it */
  spec.patterns[0].repeat = repeat;
  table_len = ts_build(&spec, table);
  assert_int_equal(host_install(table, table_len, channels), 0);
}

/* The schedule of pattern 0 from pattern-table.md section 1, run started at boundary t0. */
static int schedule(uint32_t t0, uint32_t periods) {
  const uint32_t p = spec.pwm_period;
  uint8_t level[SMA_MAX_CHANNELS] = {0};
  uint32_t k = 0, i;
  int n = 0;
  uint16_t s = 0;
  uint32_t left = spec.duration[0] / p;
  for (i = 0; i <= periods; i++) {
    const uint32_t b = t0 + i * p;
    uint8_t c;
    for (c = 0; c < spec.channel_count; c++) {
      const uint16_t d = i < periods ? spec.duty[s][c] : 0u;
      const uint32_t hi = p * d / 1000u;
      if ((hi > 0u) != (level[c] != 0u)) {
        level[c] = hi > 0u;
        want[n++] = (edge){b, c, level[c]};
      }
      if (hi > 0u && hi < p) {
        want[n++] = (edge){b + hi, c, 0};
        level[c] = 0;
      }
    }
    if (--left == 0u) {
      s = (uint16_t)((s + 1u) % 3u);
      left = spec.duration[s] / p;
    }
    k++;
  }
  return n;
}

static int cmp_edge(const void *a, const void *b) {
  const edge *x = a, *y = b;
  if (x->tick != y->tick) return x->tick < y->tick ? -1 : 1;
  return (int)x->ch - (int)y->ch;
}

static void edges_match_the_schedule_tick_exactly(uint8_t channels, uint16_t period) {
  const uint8_t mask = SMA_TLM_EDGES | SMA_TLM_EVENTS, zero = 0;
  uint32_t t0 = 0;
  int n, i, g = 0, w;
  staggered(channels, period, 2); /* 2 x (1 + 2 + 3) = 12 periods */
  sma_fw_init(&fw, sma_board_by_channels(channels), HAL_RESET_POWER_ON);
  host_cmd(&fw, SMA_MSG_CONNECT, 0, NULL, 0);
  host_cmd(&fw, SMA_MSG_TELEMETRY_CFG, 1, &mask, 1);
  host_run_ticks(&fw, 37); /* start mid-period: the run waits for the next boundary */
  assert_int_equal(host_cmd(&fw, SMA_MSG_RUN, 2, &zero, 1)->p[0], 0);
  host_run_ticks(&fw, 14u * period);
  n = host_events(ev, 8192);
  for (i = 0; i < n; i++) {
    if (ev[i].kind == SMA_EV_RUN && ev[i].a == 1) t0 = ev[i].tick;
    if (ev[i].kind == SMA_EV_EDGE) got[g++] = (edge){ev[i].tick, ev[i].channel, ev[i].a};
    if (ev[i].kind == SMA_EV_LOST) fail_msg("telemetry lost events");
    if (i > 0) assert_int_equal(ev[i].seq, (uint16_t)(ev[i - 1].seq + 1u));
  }
  assert_int_equal(t0, 1u + period); /* boundaries at 1, 1+P, ...: the first after tick 38 */
  w = schedule(t0, 12);
  qsort(want, (size_t)w, sizeof want[0], cmp_edge);
  qsort(got, (size_t)g, sizeof got[0], cmp_edge);
  assert_int_equal(g, w);
  for (i = 0; i < w; i++) {
    if (got[i].tick != want[i].tick || got[i].ch != want[i].ch || got[i].level != want[i].level) {
      fail_msg("edge %d: got %u ch%u=%u want %u ch%u=%u", i, (unsigned)got[i].tick, got[i].ch,
               got[i].level, (unsigned)want[i].tick, want[i].ch, want[i].level);
    }
  }
  assert_int_equal(sma_fw_state(&fw), SMA_STATE_IDLE); /* finite pattern ended */
  assert_int_equal(fake_levels, 0);
}

static void edges_match_the_schedule_with_9_channels(void **state) {
  (void)state;
  edges_match_the_schedule_tick_exactly(9, 100);
}

static void edges_match_the_schedule_with_22_channels(void **state) {
  (void)state;
  edges_match_the_schedule_tick_exactly(22, 50);
}

static void the_pins_get_floor_of_period_times_duty(void **state) {
  const uint8_t zero = 0;
  uint8_t c;
  (void)state;
  staggered(9, 100, 0);
  sma_fw_init(&fw, sma_board_by_channels(9), HAL_RESET_POWER_ON);
  host_cmd(&fw, SMA_MSG_CONNECT, 0, NULL, 0);
  host_cmd(&fw, SMA_MSG_RUN, 1, &zero, 1);
  host_run_ticks(&fw, 1);
  for (c = 0; c < 9; c++) assert_int_equal(fake_hi[c], 100u * spec.duty[0][c] / 1000u);
  assert_int_equal(fake_period, 100);
}

static void stop_drives_everything_off_at_once(void **state) {
  const uint8_t zero = 0, mask = SMA_TLM_EDGES | SMA_TLM_EVENTS;
  int n, i, falls = 0;
  uint32_t high;
  (void)state;
  staggered(9, 100, 0);
  sma_fw_init(&fw, sma_board_by_channels(9), HAL_RESET_POWER_ON);
  host_cmd(&fw, SMA_MSG_CONNECT, 0, NULL, 0);
  host_cmd(&fw, SMA_MSG_RUN, 1, &zero, 1);
  host_run_ticks(&fw, 5);
  high = fw.levels;
  assert_int_not_equal(high, 0);
  host_cmd(&fw, SMA_MSG_TELEMETRY_CFG, 2, &mask, 1);
  assert_int_equal(host_cmd(&fw, SMA_MSG_STOP, 3, NULL, 0)->p[0], 0);
  assert_int_equal(fake_levels, 0);
  assert_int_equal(sma_fw_state(&fw), SMA_STATE_IDLE);
  host_run_ticks(&fw, 300);
  assert_int_equal(fake_levels, 0);
  n = host_events(ev, 8192);
  for (i = 0; i < n; i++) {
    if (ev[i].kind == SMA_EV_EDGE) {
      assert_int_equal(ev[i].a, 0);
      assert_int_equal(ev[i].tick, 5);
      falls++;
    }
  }
  assert_int_equal(falls, __builtin_popcount(high));
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test_setup(edges_match_the_schedule_with_9_channels, setup),
      cmocka_unit_test_setup(edges_match_the_schedule_with_22_channels, setup),
      cmocka_unit_test_setup(the_pins_get_floor_of_period_times_duty, setup),
      cmocka_unit_test_setup(stop_drives_everything_off_at_once, setup),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
