/* Unit tests of the mps2 port's semihosted flash (mps2_flash.c) against hal_flash.h, on the M4
   in QEMU: erased state, NOR programming, slot independence, bounds, and persistence in the
   host file (what makes killing QEMU a power cut). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "hal_flash.h"
#include "mps2_port.h"
#include "semihost.h"

#ifndef SMA_TEST_FLASH_FILE
#define SMA_TEST_FLASH_FILE "mps2-flash-test.bin"
#endif

/* Each test starts from a new, erased flash file. */
static int fresh(void **state) {
  (void)state;
  int fd = sh_open(SMA_TEST_FLASH_FILE, SH_MODE_WPB); /* truncate */
  if (fd >= 0) (void)sh_close(fd);
  return mps2_flash_init(SMA_TEST_FLASH_FILE) ? 0 : -1;
}

static void test_new_flash_is_two_erased_16k_slots(void **state) {
  (void)state;
  assert_int_equal(hal_flash_slot_size(), 16384u);
  for (uint8_t s = 0; s < HAL_FLASH_SLOTS; s++) {
    const uint8_t *p = hal_flash_slot_ptr(s);
    assert_non_null(p);
    for (uint32_t i = 0; i < hal_flash_slot_size(); i++) assert_int_equal(p[i], 0xFFu);
  }
  assert_null(hal_flash_slot_ptr(2));
}

static void test_write_reads_back_and_programming_only_clears_bits(void **state) {
  const uint8_t a[8] = {0x12, 0x34, 0x56, 0x78, 0xF0, 0x0F, 0xFF, 0x00};
  const uint8_t b[4] = {0xFF, 0xFF, 0xFF, 0xFF};
  const uint8_t c[4] = {0x0F, 0xF0, 0xFF, 0xFF};
  const uint8_t *p = hal_flash_slot_ptr(0);
  (void)state;
  assert_true(hal_flash_write(0, 64, a, sizeof a));
  assert_memory_equal(p + 64, a, sizeof a);
  /* Writing 0xFF over programmed bytes changes nothing and is reported as a mismatch. */
  assert_false(hal_flash_write(0, 64, b, sizeof b));
  assert_memory_equal(p + 64, a, 4);
  /* Programming ANDs: 0x12 & 0x0F = 0x02, ... */
  assert_false(hal_flash_write(0, 64, c, sizeof c));
  assert_int_equal(p[64], 0x02u);
  assert_int_equal(p[65], 0x30u);
}

static void test_erase_restores_ff_and_leaves_the_other_slot_alone(void **state) {
  uint8_t data[256];
  (void)state;
  for (unsigned i = 0; i < sizeof data; i++) data[i] = (uint8_t)(i * 7u);
  assert_true(hal_flash_write(0, 0, data, sizeof data));
  assert_true(hal_flash_write(1, 16384u - 256u, data, sizeof data));
  assert_true(hal_flash_erase(0));
  for (uint32_t i = 0; i < 16384u; i++) assert_int_equal(hal_flash_slot_ptr(0)[i], 0xFFu);
  assert_memory_equal(hal_flash_slot_ptr(1) + 16384u - 256u, data, sizeof data);
}

static void test_misaligned_or_out_of_range_writes_are_refused_and_change_nothing(void **state) {
  const uint8_t w[8] = {0};
  (void)state;
  assert_false(hal_flash_write(0, 2, w, 4));
  assert_false(hal_flash_write(0, 0, w, 6));
  assert_false(hal_flash_write(0, 16384u - 4u, w, 8));
  assert_false(hal_flash_write(2, 0, w, 4));
  assert_false(hal_flash_erase(2));
  for (uint32_t i = 0; i < 16384u; i++) assert_int_equal(hal_flash_slot_ptr(0)[i], 0xFFu);
}

static void test_contents_persist_in_the_host_file_across_a_restart(void **state) {
  uint8_t data[64];
  (void)state;
  for (unsigned i = 0; i < sizeof data; i++) data[i] = (uint8_t)(0xA5u ^ i);
  assert_true(hal_flash_write(1, 128, data, sizeof data));
  assert_true(hal_flash_erase(0));
  /* A restart: the RAM images are rebuilt from the file alone. */
  assert_true(mps2_flash_init(SMA_TEST_FLASH_FILE));
  assert_memory_equal(hal_flash_slot_ptr(1) + 128, data, sizeof data);
  assert_int_equal(hal_flash_slot_ptr(1)[127], 0xFFu);
  assert_int_equal(hal_flash_slot_ptr(0)[0], 0xFFu);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test_setup(test_new_flash_is_two_erased_16k_slots, fresh),
      cmocka_unit_test_setup(test_write_reads_back_and_programming_only_clears_bits, fresh),
      cmocka_unit_test_setup(test_erase_restores_ff_and_leaves_the_other_slot_alone, fresh),
      cmocka_unit_test_setup(test_misaligned_or_out_of_range_writes_are_refused_and_change_nothing,
                             fresh),
      cmocka_unit_test_setup(test_contents_persist_in_the_host_file_across_a_restart, fresh),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
