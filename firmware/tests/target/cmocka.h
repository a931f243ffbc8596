/* Target stand-in for cmocka: the subset the core's tests use, so the same test files run on
   the Cortex-M4 in QEMU (cmocka itself is host-only). Failures longjmp out of the test. */
#ifndef SMA_TARGET_CMOCKA_H
#define SMA_TARGET_CMOCKA_H

#include <stddef.h>
#include <stdint.h>

typedef uintmax_t LargestIntegralType;
typedef void (*CMUnitTestFunction)(void **state);
typedef int (*CMFixtureFunction)(void **state);

struct CMUnitTest {
  const char *name;
  CMUnitTestFunction test_func;
  CMFixtureFunction setup_func;
  CMFixtureFunction teardown_func;
  void *initial_state;
};

#define cmocka_unit_test(f) \
  { #f, f, NULL, NULL, NULL }
#define cmocka_unit_test_setup(f, setup) \
  { #f, f, setup, NULL, NULL }
#define cmocka_unit_test_teardown(f, teardown) \
  { #f, f, NULL, teardown, NULL }
#define cmocka_unit_test_setup_teardown(f, setup, teardown) \
  { #f, f, setup, teardown, NULL }
#define cmocka_unit_test_prestate(f, state) \
  { #f, f, NULL, NULL, state }
#define cmocka_unit_test_prestate_setup_teardown(f, setup, teardown, state) \
  { #f, f, setup, teardown, state }

int tcm_run_group(const char *group, const struct CMUnitTest *tests, size_t count,
                  CMFixtureFunction setup, CMFixtureFunction teardown);
#define cmocka_run_group_tests(tests, setup, teardown) \
  tcm_run_group(__FILE__, tests, sizeof(tests) / sizeof((tests)[0]), setup, teardown)
#define cmocka_run_group_tests_name(name, tests, setup, teardown) \
  tcm_run_group(name, tests, sizeof(tests) / sizeof((tests)[0]), setup, teardown)

/* Assertion back ends (harness.c); they longjmp to the runner on failure. */
void tcm_fail(const char *file, int line, const char *fmt, ...)
    __attribute__((noreturn, format(printf, 3, 4)));
void tcm_skip(const char *file, int line) __attribute__((noreturn));
void tcm_int_equal(uintmax_t a, uintmax_t b, int want_equal, const char *ea, const char *eb,
                   const char *file, int line);
void tcm_in_range(uintmax_t v, uintmax_t lo, uintmax_t hi, int want_in, const char *ev,
                  const char *file, int line);
void tcm_memory_equal(const void *a, const void *b, size_t n, int want_equal, const char *ea,
                      const char *eb, const char *file, int line);
void tcm_string_equal(const char *a, const char *b, int want_equal, const char *ea, const char *eb,
                      const char *file, int line);
void tcm_truth(int v, const char *expr, const char *file, int line);
void print_message(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
void print_error(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

#define assert_true(c) tcm_truth(!!(c), #c, __FILE__, __LINE__)
#define assert_false(c) tcm_truth(!(c), "!(" #c ")", __FILE__, __LINE__)
#define assert_null(p) tcm_truth((p) == NULL, #p " == NULL", __FILE__, __LINE__)
#define assert_non_null(p) tcm_truth((p) != NULL, #p " != NULL", __FILE__, __LINE__)
#define assert_ptr_equal(a, b) \
  tcm_int_equal((uintmax_t)(uintptr_t)(a), (uintmax_t)(uintptr_t)(b), 1, #a, #b, __FILE__, __LINE__)
#define assert_ptr_not_equal(a, b) \
  tcm_int_equal((uintmax_t)(uintptr_t)(a), (uintmax_t)(uintptr_t)(b), 0, #a, #b, __FILE__, __LINE__)
#define assert_int_equal(a, b) \
  tcm_int_equal((uintmax_t)(a), (uintmax_t)(b), 1, #a, #b, __FILE__, __LINE__)
#define assert_int_not_equal(a, b) \
  tcm_int_equal((uintmax_t)(a), (uintmax_t)(b), 0, #a, #b, __FILE__, __LINE__)
#define assert_uint_equal assert_int_equal
#define assert_uint_not_equal assert_int_not_equal
#define assert_return_code(rc, err) tcm_truth((intmax_t)(rc) >= 0, #rc " >= 0", __FILE__, __LINE__)
#define assert_in_range(v, lo, hi) \
  tcm_in_range((uintmax_t)(v), (uintmax_t)(lo), (uintmax_t)(hi), 1, #v, __FILE__, __LINE__)
#define assert_not_in_range(v, lo, hi) \
  tcm_in_range((uintmax_t)(v), (uintmax_t)(lo), (uintmax_t)(hi), 0, #v, __FILE__, __LINE__)
#define assert_memory_equal(a, b, n) \
  tcm_memory_equal((a), (b), (size_t)(n), 1, #a, #b, __FILE__, __LINE__)
#define assert_memory_not_equal(a, b, n) \
  tcm_memory_equal((a), (b), (size_t)(n), 0, #a, #b, __FILE__, __LINE__)
#define assert_string_equal(a, b) \
  tcm_string_equal((const char *)(a), (const char *)(b), 1, #a, #b, __FILE__, __LINE__)
#define assert_string_not_equal(a, b) \
  tcm_string_equal((const char *)(a), (const char *)(b), 0, #a, #b, __FILE__, __LINE__)
#define fail() tcm_fail(__FILE__, __LINE__, "fail()")
#define fail_msg(...) tcm_fail(__FILE__, __LINE__, __VA_ARGS__)
#define skip() tcm_skip(__FILE__, __LINE__)

#endif
