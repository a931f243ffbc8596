/* Fault path: all off first, first reason latched, only clear leaves; every fault source. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <cmocka.h>

#include "fake_host.h"
#include "test_support.h"

static sma_fw fw;
static ts_spec spec;
static uint8_t table[SMA_TABLE_MAX_BYTES];
static uint32_t table_len;
static host_event ev[4096];
static uint8_t seq;

static int setup(void **state) {
  (void)state;
  fake_hal_reset(true);
  host_reset();
  seq = 0;
  /* ch0 at 50 % in step 0, off in step 1; max duty 600 */
  ts_spec_init(&spec, 100, 9, 2);
  spec.types[0].max_duty_pm = 600;
  spec.duty[0][0] = 500;
  spec.duty[0][3] = 250;
  table_len = ts_build(&spec, table);
  assert_int_equal(host_install(table, table_len, 9), 0);
  return 0;
}

static const host_frame *cmd(uint8_t type, const void *p, size_t n) {
  return host_cmd(&fw, type, seq++, p, n);
}

static void boot(hal_reset_reason_t why) {
  const uint8_t mask = SMA_TLM_EDGES | SMA_TLM_EVENTS;
  sma_fw_init(&fw, sma_board_by_channels(9), (uint8_t)why);
  assert_true(fw.have_table);
  cmd(SMA_MSG_CONNECT, NULL, 0);
  cmd(SMA_MSG_TELEMETRY_CFG, &mask, 1);
}

static int count_faults(uint8_t reason, uint32_t *tick) {
  const int n = host_events(ev, 4096);
  int i, k = 0;
  for (i = 0; i < n; i++) {
    if (ev[i].kind == SMA_EV_FAULT && ev[i].a == reason) {
      k++;
      if (tick != NULL) *tick = ev[i].tick;
    }
  }
  return k;
}

static void the_first_reason_is_latched_after_all_channels_go_off(void **state) {
  sma_fault f;
  (void)state;
  sma_fault_init(&f);
  fake_all_off_calls = 0;
  fake_levels = 0x1FF;
  assert_true(sma_fault_raise(&f, SMA_FAULT_ESTOP, -1, 10));
  assert_int_equal(fake_levels, 0);
  assert_int_equal(fake_all_off_calls, 1);
  fake_levels = 0x3;
  assert_false(sma_fault_raise(&f, SMA_FAULT_HEARTBEAT, 4, 20)); /* not latched over ESTOP */
  assert_int_equal(fake_levels, 0);                              /* but outputs still forced off */
  assert_int_equal(f.reason, SMA_FAULT_ESTOP);
  assert_int_equal(f.tick, 10);
  assert_int_equal(f.count, 2);
  assert_true(sma_fault_clear(&f));
  assert_false(sma_fault_active(&f));
  assert_false(sma_fault_clear(&f));
  assert_string_equal(sma_fault_name(SMA_FAULT_HEARTBEAT), "HEARTBEAT_LOST");
}

/* Flash rot in the stored table (read in place): the guard faults with E_DUTY. */
static void rotten_flash_faults_and_runs_are_refused_until_cleared(void **state) {
  const uint8_t zero = 0;
  const host_frame *f;
  const uint32_t duty_off = SMA_STORE_HDR + ts_off_step(&spec, 0) + 4u + 2u * 3u;
  (void)state;
  boot(HAL_RESET_POWER_ON);
  fake_flash[0][duty_off] = 0xE8; /* 0x03E8 = 1000 > max 600 */
  fake_flash[0][duty_off + 1] = 0x03;
  assert_int_equal(cmd(SMA_MSG_RUN, &zero, 1)->p[0], 0);
  host_run_ticks(&fw, 3);
  assert_int_equal(sma_fw_state(&fw), SMA_STATE_FAULT);
  assert_int_equal(fw.fault.reason, SMA_FAULT_DUTY);
  assert_int_equal(fw.fault.channel, 3);
  assert_int_equal(fake_levels, 0);
  assert_int_equal(count_faults(SMA_FAULT_DUTY, NULL), 1);
  host_run_ticks(&fw, 500);
  assert_int_equal(fake_levels, 0); /* nothing is driven while latched */
  f = cmd(SMA_MSG_RUN, &zero, 1);
  assert_int_equal(f->p[0], SMA_S_FAULTED);
  f = cmd(SMA_MSG_CLEAR_FAULT, NULL, 0);
  assert_int_equal(f->p[0], 0);
  assert_int_equal(f->p[1], 1);
  assert_int_equal(f->p[2], SMA_FAULT_DUTY);
  assert_int_equal(sma_fw_state(&fw), SMA_STATE_IDLE);
  f = cmd(SMA_MSG_CLEAR_FAULT, NULL, 0);
  assert_int_equal(f->p[1], 0); /* nothing left to clear */
}

static void estop_is_immediate_and_latched(void **state) {
  const uint8_t zero = 0;
  uint32_t at = 0;
  (void)state;
  boot(HAL_RESET_POWER_ON);
  cmd(SMA_MSG_RUN, &zero, 1);
  host_run_ticks(&fw, 10);
  assert_int_not_equal(fake_levels, 0);
  assert_int_equal(cmd(SMA_MSG_ESTOP, NULL, 0)->p[0], 0);
  assert_int_equal(fake_levels, 0);
  assert_int_equal(fw.fault.reason, SMA_FAULT_ESTOP);
  assert_int_equal(count_faults(SMA_FAULT_ESTOP, &at), 1);
  assert_int_equal(at, 10);
  host_run_ticks(&fw, 1000);
  assert_int_equal(fake_levels, 0);
  assert_int_equal(sma_fw_state(&fw), SMA_STATE_FAULT);
}

static void a_lost_heartbeat_stops_the_run_with_a_fault(void **state) {
  const uint8_t zero = 0;
  uint8_t hb[2];
  int i;
  (void)state;
  boot(HAL_RESET_POWER_ON);
  sma_put16(hb, 20); /* 20 ms = 200 ticks */
  assert_int_equal(cmd(SMA_MSG_HEARTBEAT, hb, 2)->p[0], 0);
  cmd(SMA_MSG_RUN, &zero, 1);
  for (i = 0; i < 10; i++) { /* fed every 150 ticks: keeps running */
    host_run_ticks(&fw, 150);
    cmd(SMA_MSG_HEARTBEAT, hb, 2);
  }
  assert_int_equal(sma_fw_state(&fw), SMA_STATE_RUNNING);
  host_run_ticks(&fw, 200);
  assert_int_equal(sma_fw_state(&fw), SMA_STATE_RUNNING);
  host_run_ticks(&fw, 2);
  assert_int_equal(sma_fw_state(&fw), SMA_STATE_FAULT);
  assert_int_equal(fw.fault.reason, SMA_FAULT_HEARTBEAT);
  assert_int_equal(fake_levels, 0);
}

static void a_skipped_tick_while_running_is_a_timing_fault(void **state) {
  const uint8_t zero = 0;
  (void)state;
  boot(HAL_RESET_POWER_ON);
  host_run_ticks(&fw, 3);
  fake_now += 2; /* one tick never arrived while idle: harmless */
  sma_fw_tick(&fw, fake_now);
  assert_int_equal(sma_fw_state(&fw), SMA_STATE_IDLE);
  cmd(SMA_MSG_RUN, &zero, 1);
  host_run_ticks(&fw, 10);
  fake_now += 2;
  sma_fw_tick(&fw, fake_now);
  assert_int_equal(fw.fault.reason, SMA_FAULT_TIMING);
  assert_int_equal(fake_levels, 0);
}

static void a_stalled_main_loop_faults_the_run(void **state) {
  const uint8_t zero = 0;
  uint32_t i;
  (void)state;
  boot(HAL_RESET_POWER_ON);
  cmd(SMA_MSG_RUN, &zero, 1);
  host_run_ticks(&fw, 10);
  for (i = 0; i < SMA_LOOP_STALL_TICKS; i++) sma_fw_tick(&fw, ++fake_now); /* no poll */
  assert_int_equal(sma_fw_state(&fw), SMA_STATE_RUNNING);
  sma_fw_tick(&fw, ++fake_now);
  assert_int_equal(fw.fault.reason, SMA_FAULT_LOOP_STALL);
  assert_int_equal(fake_levels, 0);
}

static void a_watchdog_reset_boots_with_the_fault_latched(void **state) {
  const uint8_t zero = 0;
  const host_frame *f;
  (void)state;
  boot(HAL_RESET_WATCHDOG);
  assert_int_equal(sma_fw_state(&fw), SMA_STATE_FAULT);
  f = cmd(SMA_MSG_STATUS, NULL, 0);
  assert_int_equal(f->p[1], SMA_STATE_FAULT);
  assert_int_equal(f->p[2], SMA_FAULT_WATCHDOG);
  assert_int_equal(cmd(SMA_MSG_RUN, &zero, 1)->p[0], SMA_S_FAULTED);
  assert_int_equal(cmd(SMA_MSG_CLEAR_FAULT, NULL, 0)->p[1], 1);
  assert_int_equal(cmd(SMA_MSG_RUN, &zero, 1)->p[0], 0);
}

static void the_main_loop_kicks_the_watchdog_and_the_tick_does_not(void **state) {
  (void)state;
  boot(HAL_RESET_POWER_ON);
  fake_kicks = 0;
  sma_fw_tick(&fw, ++fake_now);
  sma_fw_tick(&fw, ++fake_now);
  assert_int_equal(fake_kicks, 0);
  sma_fw_poll(&fw);
  assert_int_equal(fake_kicks, 1);
}

static void upload_is_refused_while_running_so_flash_work_has_coils_off(void **state) {
  const uint8_t zero = 0;
  uint8_t p[8];
  (void)state;
  boot(HAL_RESET_POWER_ON);
  cmd(SMA_MSG_RUN, &zero, 1);
  host_run_ticks(&fw, 5);
  sma_put32(p, table_len);
  sma_put32(p + 4, 0);
  assert_int_equal(cmd(SMA_MSG_UPLOAD_BEGIN, p, 8)->p[0], SMA_S_BUSY);
  cmd(SMA_MSG_STOP, NULL, 0);
  assert_int_equal(cmd(SMA_MSG_UPLOAD_BEGIN, p, 8)->p[0], 0); /* the fake refuses if a coil is on */
  assert_int_equal(cmd(SMA_MSG_RUN, &zero, 1)->p[0], SMA_S_BUSY);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test_setup(the_first_reason_is_latched_after_all_channels_go_off, setup),
      cmocka_unit_test_setup(rotten_flash_faults_and_runs_are_refused_until_cleared, setup),
      cmocka_unit_test_setup(estop_is_immediate_and_latched, setup),
      cmocka_unit_test_setup(a_lost_heartbeat_stops_the_run_with_a_fault, setup),
      cmocka_unit_test_setup(a_skipped_tick_while_running_is_a_timing_fault, setup),
      cmocka_unit_test_setup(a_stalled_main_loop_faults_the_run, setup),
      cmocka_unit_test_setup(a_watchdog_reset_boots_with_the_fault_latched, setup),
      cmocka_unit_test_setup(the_main_loop_kicks_the_watchdog_and_the_tick_does_not, setup),
      cmocka_unit_test_setup(upload_is_refused_while_running_so_flash_work_has_coils_off, setup),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
