/* Boards are data: lookup by channel count and name, names and tick of each. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "sma/board.h"

static void the_circular_board_has_coils_a_to_i(void **state) {
  const sma_board *b = sma_board_by_channels(9);
  (void)state;
  assert_non_null(b);
  assert_string_equal(b->name, "smadrive-9");
  assert_int_equal(b->tick_us, 100);
  assert_string_equal(b->channel_name[0], "A");
  assert_string_equal(b->channel_name[8], "I");
  assert_ptr_equal(sma_board_by_name("smadrive-9"), b);
}

static void the_22_channel_board_exists_and_others_do_not(void **state) {
  const sma_board *b = sma_board_by_channels(22);
  (void)state;
  assert_non_null(b);
  assert_int_equal(b->channel_count, 22);
  assert_string_equal(b->channel_name[21], "CH21");
  assert_null(sma_board_by_channels(10));
  assert_null(sma_board_by_name("nope"));
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(the_circular_board_has_coils_a_to_i),
      cmocka_unit_test(the_22_channel_board_exists_and_others_do_not),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
