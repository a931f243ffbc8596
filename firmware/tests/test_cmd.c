/* Command dispatcher: refusals that change nothing, sessions, identify, run, status, clear. */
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

static int setup(void **state) {
  (void)state;
  fake_hal_reset(true);
  host_reset();
  ts_spec_init(&spec, 100, 9, 4);
  spec.duty[0][2] = 500;
  spec.duty[1][5] = 250;
  spec.types[0].heat_gain_mk = 1000;
  spec.types[0].heat_cool_q16 = 6554;
  spec.pattern_count = 2;
  memcpy(spec.patterns[1].name, "crawl", 6);
  spec.patterns[1].first_step = 1;
  spec.patterns[1].step_count = 3;
  table_len = ts_build(&spec, table);
  return 0;
}

static void boot_connected(void) {
  const host_frame *f;
  sma_fw_init(&fw, sma_board_by_channels(9), HAL_RESET_POWER_ON);
  f = host_cmd(&fw, SMA_MSG_CONNECT, 9, NULL, 0);
  assert_non_null(f);
  assert_int_equal(f->type, SMA_MSG_CONNECT | SMA_MSG_REPLY);
  assert_int_equal(f->p[0], 0);
}

static void unknown_and_malformed_commands_get_errors_and_change_nothing(void **state) {
  const host_frame *f;
  uint8_t junk[3] = {1, 2, 3};
  (void)state;
  boot_connected();
  f = host_cmd(&fw, 0x55, 10, junk, 3);
  assert_int_equal(f->type, 0x55 | SMA_MSG_REPLY);
  assert_int_equal(f->p[0], SMA_S_UNKNOWN_TYPE);
  f = host_cmd(&fw, SMA_MSG_RUN, 11, NULL, 0);
  assert_int_equal(f->p[0], SMA_S_BAD_LENGTH);
  f = host_cmd(&fw, SMA_MSG_UPLOAD_BEGIN, 12, junk, 3);
  assert_int_equal(f->p[0], SMA_S_BAD_LENGTH);
  f = host_cmd(&fw, SMA_MSG_UPLOAD_END, 13, NULL, 0);
  assert_int_equal(f->p[0], SMA_S_STATE);
  f = host_cmd(&fw, SMA_MSG_RUN, 14, junk, 1);
  assert_int_equal(f->p[0], SMA_S_NO_TABLE);
  assert_int_equal(sma_fw_state(&fw), SMA_STATE_IDLE);
  assert_int_equal(fw.store.uploading, 0);
  assert_int_equal(fw.seq.expected, 15); /* each was answered once, in order */
}

static void commands_before_connect_are_refused_but_estop_is_obeyed(void **state) {
  const host_frame *f;
  (void)state;
  sma_fw_init(&fw, sma_board_by_channels(9), HAL_RESET_POWER_ON);
  f = host_cmd(&fw, SMA_MSG_STATUS, 1, NULL, 0);
  assert_int_equal(f->type, SMA_MSG_ERROR);
  assert_int_equal(f->p[0], SMA_S_NOT_CONNECTED);
  f = host_cmd(&fw, SMA_MSG_ESTOP, 77, NULL, 0);
  assert_int_equal(f->type, SMA_MSG_ESTOP | SMA_MSG_REPLY);
  assert_int_equal(f->p[0], 0);
  assert_int_equal(sma_fw_state(&fw), SMA_STATE_FAULT);
  assert_int_equal(fw.fault.reason, SMA_FAULT_ESTOP);
}

static void identify_reports_board_window_and_slots(void **state) {
  const host_frame *f;
  (void)state;
  boot_connected();
  f = host_cmd(&fw, SMA_MSG_IDENTIFY, 10, NULL, 0);
  assert_int_equal(f->p[0], 0);
  assert_int_equal(f->p[1], SMA_PROTO_VERSION);
  assert_string_equal((const char *)f->p + 5, "smadrive-9");
  assert_int_equal(f->p[21], 9);
  assert_int_equal(f->p[22], fw.window);
  assert_int_equal(sma_get16(f->p + 23), 100);
  assert_int_equal(f->p[31], SMA_STORE_NONE);
  assert_int_equal(f->len, 68);
  assert_int_equal(f->aux, fw.window);
}

static void run_by_index_or_name_and_refusals(void **state) {
  const host_frame *f;
  uint8_t by_name[7] = {0xFF, 'c', 'r', 'a', 'w', 'l', 0};
  uint8_t bad_name[4] = {0xFF, 'c', 'r', 'a'};
  uint8_t idx = 2;
  (void)state;
  assert_int_equal(host_install(table, table_len, 9), 0);
  boot_connected();
  f = host_cmd(&fw, SMA_MSG_RUN, 10, &idx, 1);
  assert_int_equal(f->p[0], SMA_S_PATTERN);
  f = host_cmd(&fw, SMA_MSG_RUN, 11, bad_name, 4);
  assert_int_equal(f->p[0], SMA_S_PATTERN);
  assert_int_equal(sma_fw_state(&fw), SMA_STATE_IDLE);
  f = host_cmd(&fw, SMA_MSG_RUN, 12, by_name, 7);
  assert_int_equal(f->p[0], 0);
  assert_int_equal(f->p[1], 1);
  host_run_ticks(&fw, 10);
  assert_int_equal(fw.player.pattern, 1);
  assert_int_equal(fake_levels, 1u << 5); /* crawl's first step: channel 5, ticks 1..25 */
}

static void status_reports_progress_levels_and_heat(void **state) {
  const host_frame *f;
  const uint8_t zero = 0;
  (void)state;
  assert_int_equal(host_install(table, table_len, 9), 0);
  boot_connected();
  host_cmd(&fw, SMA_MSG_RUN, 10, &zero, 1);
  host_run_ticks(&fw, 120); /* boundaries 1 (step 0) and 101 (step 1: ch5 high 101..125) */
  f = host_cmd(&fw, SMA_MSG_STATUS, 11, NULL, 0);
  assert_int_equal(f->len, 50 + 5 * 9);
  assert_int_equal(f->p[1], SMA_STATE_RUNNING);
  assert_int_equal(f->p[10], 0);
  assert_int_equal(sma_get16(f->p + 11), 2); /* step 1 played, the next period is step 2 */
  assert_int_equal(sma_get32(f->p + 15), 2);
  assert_int_equal(sma_get32(f->p + 19), 120);
  assert_int_equal(sma_get32(f->p + 23), 1u << 5);
  assert_int_equal(f->p[49], 9);
  assert_true(sma_get32(f->p + 50 + 4 * 2) > 0u); /* channel 2 was on: it is warm */
  assert_int_equal(sma_get32(f->p + 50 + 4 * 0), 0);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test_setup(unknown_and_malformed_commands_get_errors_and_change_nothing, setup),
      cmocka_unit_test_setup(commands_before_connect_are_refused_but_estop_is_obeyed, setup),
      cmocka_unit_test_setup(identify_reports_board_window_and_slots, setup),
      cmocka_unit_test_setup(run_by_index_or_name_and_refusals, setup),
      cmocka_unit_test_setup(status_reports_progress_levels_and_heat, setup),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
