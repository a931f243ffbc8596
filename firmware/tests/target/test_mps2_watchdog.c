/* The mps2 port's watchdog (mps2_system.c) in QEMU: kicks keep the board alive, a hung loop is
   reset by the watchdog, and the next boot reports the reset as a watchdog reset. The image
   boots twice: first it kicks, then hangs; after the reset it runs the assertions. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <cmocka.h>

#include "hal_system.h"
#include "mps2_port.h"
#include "mps2_regs.h"

#define TIMEOUT_MS 20u
#define KICKED 0xC0FFEE01u

/* Survives the reset (like the port's own reset note). */
static volatile uint32_t phase __attribute__((section(".noinit")));
static volatile uint32_t lowest_before_kick __attribute__((section(".noinit")));

static void first_boot_kick_then_hang(void) {
  const uint32_t load = TIMEOUT_MS * (MPS2_SYSCLK_HZ / 1000u);
  phase = 0u;
  hal_wdt_start(TIMEOUT_MS);
  /* Five times: let the count run below a quarter, kick, and see it reloaded. */
  for (int i = 0; i < 5; i++) {
    while (WDOG_VALUE > load / 4u) {
    }
    lowest_before_kick = WDOG_VALUE;
    hal_wdt_kick();
    if (WDOG_VALUE < load / 2u) {
      printf("kick did not reload the watchdog (value %lu)\n", (unsigned long)WDOG_VALUE);
      exit(1);
    }
  }
  phase = KICKED;
  /* A hung main loop: only the watchdog gets us out of here (~40 s of guest time). */
  for (volatile uint32_t spin = 0; spin < 200000000u; spin++) {
  }
  printf("the watchdog did not reset a hung loop\n");
  exit(1);
}

static void test_watchdog_expiry_resets_and_reports_a_watchdog_reset(void **state) {
  (void)state;
  assert_int_equal(hal_reset_reason(), HAL_RESET_WATCHDOG);
}

static void test_kicks_kept_the_board_alive_before_the_hang(void **state) {
  (void)state;
  assert_int_equal(phase, KICKED);
  assert_true(lowest_before_kick <= TIMEOUT_MS * (MPS2_SYSCLK_HZ / 1000u) / 4u);
}

int main(void) {
  mps2_system_boot();
  if (hal_reset_reason() != HAL_RESET_WATCHDOG) first_boot_kick_then_hang();
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_watchdog_expiry_resets_and_reports_a_watchdog_reset),
      cmocka_unit_test(test_kicks_kept_the_board_alive_before_the_hang),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
