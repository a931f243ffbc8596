/* Target test runner: runs cmocka-style test tables on the M4, reports like cmocka, and exits
   QEMU through semihosting with the number of failed tests as status (0 = all passed). */
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "cmocka.h"
#include "semihost.h"
#include "cm_startup.h"

/* setjmp/longjmp of our own: r4-r11, sp, lr and the callee-saved FP registers d8-d15. */
typedef uint32_t tcm_jmp_buf[26];
int tcm_setjmp(tcm_jmp_buf buf) __attribute__((returns_twice));
void tcm_longjmp(tcm_jmp_buf buf, int val) __attribute__((noreturn));

__asm__(
    ".syntax unified\n"
    ".thumb\n"
    ".global tcm_setjmp\n"
    ".type tcm_setjmp, %function\n"
    ".thumb_func\n"
    "tcm_setjmp:\n"
    "  mov r12, sp\n"
    "  stmia r0!, {r4-r11, r12, lr}\n"
    "  vstmia r0!, {d8-d15}\n"
    "  movs r0, #0\n"
    "  bx lr\n"
    ".size tcm_setjmp, . - tcm_setjmp\n"
    ".global tcm_longjmp\n"
    ".type tcm_longjmp, %function\n"
    ".thumb_func\n"
    "tcm_longjmp:\n"
    "  ldmia r0!, {r4-r11, r12, lr}\n"
    "  mov sp, r12\n"
    "  vldmia r0!, {d8-d15}\n"
    "  movs r0, r1\n"
    "  cmp r0, #0\n"
    "  it eq\n"
    "  moveq r0, #1\n"
    "  bx lr\n"
    ".size tcm_longjmp, . - tcm_longjmp\n");

enum { TCM_FAILED = 1, TCM_SKIPPED = 2 };

static tcm_jmp_buf tcm_env;
static int tcm_in_test;

void print_message(const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vprintf(fmt, ap);
  va_end(ap);
}

void print_error(const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vprintf(fmt, ap);
  va_end(ap);
}

static void tcm_abort_test(int why) {
  fflush(stdout);
  if (tcm_in_test) tcm_longjmp(tcm_env, why);
  printf("[  ERROR   ] assertion outside a test\n");
  fflush(stdout);
  sh_exit(2);
}

void tcm_fail(const char *file, int line, const char *fmt, ...) {
  va_list ap;
  printf("[  ERROR   ] ");
  va_start(ap, fmt);
  vprintf(fmt, ap);
  va_end(ap);
  printf("\n%s:%d: error: Failure!\n", file, line);
  tcm_abort_test(TCM_FAILED);
  for (;;) {
  }
}

void tcm_skip(const char *file, int line) {
  (void)file;
  (void)line;
  tcm_abort_test(TCM_SKIPPED);
  for (;;) {
  }
}

void tcm_truth(int v, const char *expr, const char *file, int line) {
  if (!v) tcm_fail(file, line, "%s", expr);
}

void tcm_int_equal(uintmax_t a, uintmax_t b, int want_equal, const char *ea, const char *eb,
                   const char *file, int line) {
  if ((a == b) == (want_equal != 0)) return;
  tcm_fail(file, line, "%s %s %s: 0x%llx (%lld) %s 0x%llx (%lld)", ea, want_equal ? "==" : "!=", eb,
           (unsigned long long)a, (long long)a, want_equal ? "!=" : "==", (unsigned long long)b,
           (long long)b);
}

void tcm_in_range(uintmax_t v, uintmax_t lo, uintmax_t hi, int want_in, const char *ev,
                  const char *file, int line) {
  int in = v >= lo && v <= hi;
  if (in == (want_in != 0)) return;
  tcm_fail(file, line, "%s = %llu is %sin [%llu, %llu]", ev, (unsigned long long)v,
           in ? "" : "not ", (unsigned long long)lo, (unsigned long long)hi);
}

void tcm_memory_equal(const void *a, const void *b, size_t n, int want_equal, const char *ea,
                      const char *eb, const char *file, int line) {
  const uint8_t *x = a;
  const uint8_t *y = b;
  size_t i;
  for (i = 0; i < n && x[i] == y[i]; i++) {
  }
  if ((i == n) == (want_equal != 0)) return;
  if (want_equal) {
    tcm_fail(file, line, "%s != %s: first difference at byte %u of %u: 0x%02x != 0x%02x", ea, eb,
             (unsigned)i, (unsigned)n, x[i], y[i]);
  }
  tcm_fail(file, line, "%s == %s over %u bytes", ea, eb, (unsigned)n);
}

void tcm_string_equal(const char *a, const char *b, int want_equal, const char *ea, const char *eb,
                      const char *file, int line) {
  int eq = (a == NULL || b == NULL) ? a == b : strcmp(a, b) == 0;
  if (eq == (want_equal != 0)) return;
  tcm_fail(file, line, "%s %s %s: \"%s\" vs \"%s\"", ea, want_equal ? "==" : "!=", eb,
           a ? a : "(null)", b ? b : "(null)");
}

/* One test: 0 passed, TCM_FAILED or TCM_SKIPPED. Kept apart so that nothing the caller
   counts lives across the setjmp. */
static int tcm_run_one(const struct CMUnitTest *t, void *group_state) {
  static void *state;
  int why;
  state = t->initial_state != NULL ? t->initial_state : group_state;
  tcm_in_test = 1;
  why = tcm_setjmp(tcm_env);
  if (why == 0) {
    if (t->setup_func != NULL && t->setup_func(&state) != 0) {
      tcm_in_test = 0;
      printf("[  ERROR   ] %s setup failed\n", t->name);
      return TCM_FAILED;
    }
    t->test_func(&state);
  }
  tcm_in_test = 0;
  if (t->teardown_func != NULL) (void)t->teardown_func(&state);
  return why;
}

int tcm_run_group(const char *group, const struct CMUnitTest *tests, size_t count,
                  CMFixtureFunction setup, CMFixtureFunction teardown) {
  void *group_state = NULL;
  size_t i, passed = 0, failed = 0, skipped = 0;
  printf("[==========] %s: Running %u test(s) on cortex-m4 (QEMU mps2-an386).\n", group,
         (unsigned)count);
  if (setup != NULL && setup(&group_state) != 0) {
    printf("[  ERROR   ] group setup failed\n");
    return (int)count;
  }
  for (i = 0; i < count; i++) {
    int why;
    printf("[ RUN      ] %s\n", tests[i].name);
    fflush(stdout);
    why = tcm_run_one(&tests[i], group_state);
    if (why == 0) {
      printf("[       OK ] %s\n", tests[i].name);
      passed++;
    } else if (why == TCM_SKIPPED) {
      printf("[  SKIPPED ] %s\n", tests[i].name);
      skipped++;
    } else {
      printf("[  FAILED  ] %s\n", tests[i].name);
      failed++;
    }
  }
  if (teardown != NULL) (void)teardown(&group_state);
  printf("[==========] %s: %u test(s) run.\n[  PASSED  ] %u test(s).\n", group, (unsigned)count,
         (unsigned)passed);
  if (skipped) printf("[  SKIPPED ] %u test(s).\n", (unsigned)skipped);
  if (failed) printf("[  FAILED  ] %u test(s).\n", (unsigned)failed);
  fflush(stdout);
  return (int)failed;
}

/* The startup code hands main's status here: it becomes QEMU's exit status. */
void cm_main_returned(int rc) {
  fflush(stdout);
  sh_exit(rc > 125 ? 125 : rc);
}

/* No coils on the test image (weak: a port test links the real one); the startup calls it. */
__attribute__((weak)) void cm_port_pins_off_at_reset(void) {}

/* A fault in a test is a crash, not a pass: report the exception and exit with 126. */
void cm_port_fatal(uint32_t exception) {
  sh_write0("\n[  CRASH   ] exception ");
  sh_write_u32(exception);
  sh_write0(" CFSR=");
  sh_write_hex32(*(volatile uint32_t *)0xE000ED28u);
  sh_write0("\n");
  sh_exit(126);
}
