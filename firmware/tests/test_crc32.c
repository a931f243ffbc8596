/* Unit tests of sma_crc32: the CRC-32/ISO-HDLC check value, chaining and a bitwise reference. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "sma/table.h"
#include "test_support.h"

/* Straightforward bit-at-a-time CRC-32 to compare the nibble-table version against. */
static uint32_t crc_bitwise(const uint8_t *p, size_t n) {
  uint32_t r = 0xFFFFFFFFu;
  size_t i;
  int b;
  for (i = 0; i < n; i++) {
    r ^= p[i];
    for (b = 0; b < 8; b++) r = (r & 1u) ? (r >> 1) ^ 0xEDB88320u : r >> 1;
  }
  return ~r;
}

static void test_crc_of_check_string_is_cbf43926(void **state) {
  (void)state;
  assert_int_equal(sma_crc32(0, "123456789", 9), 0xCBF43926u);
}

static void test_crc_of_empty_input_is_zero(void **state) {
  (void)state;
  assert_int_equal(sma_crc32(0, "", 0), 0u);
  assert_int_equal(sma_crc32(0x12345678u, "", 0), 0x12345678u);
}

static void test_crc_chained_over_pieces_equals_crc_of_whole(void **state) {
  const char *s = "123456789";
  size_t cut;
  (void)state;
  for (cut = 0; cut <= 9; cut++) {
    uint32_t c = sma_crc32(0, s, cut);
    c = sma_crc32(c, s + cut, 9 - cut);
    assert_int_equal(c, 0xCBF43926u);
  }
}

static void test_crc_matches_bitwise_reference_on_random_data(void **state) {
  uint8_t buf[1000];
  uint32_t seed = 12345u;
  size_t i, n;
  (void)state;
  for (i = 0; i < sizeof buf; i++) buf[i] = (uint8_t)ts_rand(&seed);
  for (n = 0; n <= sizeof buf; n += 37) assert_int_equal(sma_crc32(0, buf, n), crc_bitwise(buf, n));
}

static void test_crc_of_known_strings_matches_zlib(void **state) {
  (void)state;
  /* zlib.crc32(b"The quick brown fox jumps over the lazy dog") */
  assert_int_equal(sma_crc32(0, "The quick brown fox jumps over the lazy dog", 43), 0x414FA339u);
  /* zlib.crc32(b"a") */
  assert_int_equal(sma_crc32(0, "a", 1), 0xE8B7BE43u);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_crc_of_check_string_is_cbf43926),
      cmocka_unit_test(test_crc_of_empty_input_is_zero),
      cmocka_unit_test(test_crc_chained_over_pieces_equals_crc_of_whole),
      cmocka_unit_test(test_crc_matches_bitwise_reference_on_random_data),
      cmocka_unit_test(test_crc_of_known_strings_matches_zlib),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
