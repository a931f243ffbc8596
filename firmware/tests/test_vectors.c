/* Golden vectors (tests/vectors): the C validator and dump must agree with them byte for byte. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sma/table.h"
#include "test_support.h"

#define MAX_CASES 256
#define MIN_BINARY_CASES 12

/* One vector directory's file `name`, read whole (NULL if absent). */
static uint8_t *read_case_file(const char *kind, const char *name, const char *file, size_t *len) {
  char path[TS_PATH_MAX];
  snprintf(path, sizeof path, "%s/%.16s/%.127s/%.32s", SMA_VECTORS_DIR, kind, name, file);
  return ts_read_file(path, len);
}

static int list_cases(const char *kind, char (*names)[TS_NAME_MAX]) {
  char dir[TS_PATH_MAX];
  int n;
  snprintf(dir, sizeof dir, "%s/%s", SMA_VECTORS_DIR, kind);
  n = ts_list_subdirs(dir, names, MAX_CASES);
  if (n < 0) print_error("no vector directory %s\n", dir);
  return n < 0 ? 0 : n;
}

/* Valid cases with a table.bin: validation passes and the dump equals expected.txt. */
static int check_valid_cases(int *binary_cases) {
  static char names[MAX_CASES][TS_NAME_MAX];
  const int n = list_cases("valid", names);
  int i, failures = 0;
  *binary_cases = 0;
  for (i = 0; i < n; i++) {
    size_t len = 0, want_len = 0;
    uint8_t *bin = read_case_file("valid", names[i], "table.bin", &len);
    uint8_t *want;
    sma_table t;
    sma_error err;
    char *text;
    size_t text_len;
    if (bin == NULL) continue; /* source-only: checked by the Python side */
    (*binary_cases)++;
    want = read_case_file("valid", names[i], "expected.txt", &want_len);
    if (sma_table_validate(&t, bin, (uint32_t)len, &err) != SMA_OK) {
      char got[160];
      ts_format_error(&err, got, sizeof got);
      print_error("valid/%s: rejected: %s\n", names[i], got);
      failures++;
    } else if (want == NULL) {
      print_error("valid/%s: table.bin without expected.txt\n", names[i]);
      failures++;
    } else {
      text_len = sma_table_dump(&t, NULL, 0);
      text = malloc(text_len + 1u);
      assert_non_null(text);
      assert_int_equal(sma_table_dump(&t, text, text_len + 1u), text_len);
      if (text_len != want_len || memcmp(text, want, want_len) != 0) {
        print_error("valid/%s: dump differs from expected.txt\n--- C dump:\n%s--- expected:\n%s",
                    names[i], text, (const char *)want);
        failures++;
      }
      free(text);
    }
    free(want);
    free(bin);
  }
  return failures;
}

/* Invalid cases with a table.bin: validation fails with exactly the code and location. */
static int check_invalid_cases(int *binary_cases) {
  static char names[MAX_CASES][TS_NAME_MAX];
  const int n = list_cases("invalid", names);
  int i, failures = 0;
  *binary_cases = 0;
  for (i = 0; i < n; i++) {
    size_t len = 0;
    uint8_t *txt = read_case_file("invalid", names[i], "error.txt", NULL);
    uint8_t *bin;
    sma_error want, got;
    sma_table t;
    int kind;
    if (txt == NULL) {
      print_error("invalid/%s: no error.txt\n", names[i]);
      failures++;
      continue;
    }
    kind = ts_parse_error_text((const char *)txt, &want);
    free(txt);
    if (kind == 1) continue; /* SOURCE ...: a source-format error, Python only */
    if (kind < 0) {
      print_error("invalid/%s: malformed error.txt\n", names[i]);
      failures++;
      continue;
    }
    bin = read_case_file("invalid", names[i], "table.bin", &len);
    if (bin == NULL) {
      print_error("invalid/%s: binary error.txt but no table.bin\n", names[i]);
      failures++;
      continue;
    }
    (*binary_cases)++;
    (void)sma_table_validate(&t, bin, (uint32_t)len, &got);
    free(bin);
    if (got.code != want.code || got.offset != want.offset || got.pattern != want.pattern ||
        got.step != want.step || got.channel != want.channel || got.period != want.period) {
      char g[160], w[160];
      ts_format_error(&got, g, sizeof g);
      ts_format_error(&want, w, sizeof w);
      print_error("invalid/%s:\n  C says   %s\n  expected %s\n", names[i], g, w);
      failures++;
    }
  }
  return failures;
}

static void test_every_valid_vector_validates_and_dumps_its_expected_text(void **state) {
  int count = 0;
  (void)state;
  assert_int_equal(check_valid_cases(&count), 0);
  print_message("%d valid binary vectors\n", count);
}

static void test_every_invalid_vector_fails_with_exactly_its_error_and_location(void **state) {
  int count = 0;
  (void)state;
  assert_int_equal(check_invalid_cases(&count), 0);
  print_message("%d invalid binary vectors\n", count);
}

static void test_vector_set_has_at_least_12_valid_and_12_invalid_binary_cases(void **state) {
  static char names[MAX_CASES][TS_NAME_MAX];
  int valid = 0, invalid = 0, i, n;
  (void)state;
  n = list_cases("valid", names);
  for (i = 0; i < n; i++) {
    char path[TS_PATH_MAX];
    snprintf(path, sizeof path, "%s/valid/%.127s/table.bin", SMA_VECTORS_DIR, names[i]);
    valid += ts_file_exists(path);
  }
  n = list_cases("invalid", names);
  for (i = 0; i < n; i++) {
    char path[TS_PATH_MAX];
    snprintf(path, sizeof path, "%s/invalid/%.127s/table.bin", SMA_VECTORS_DIR, names[i]);
    invalid += ts_file_exists(path);
  }
  if (valid < MIN_BINARY_CASES || invalid < MIN_BINARY_CASES) {
    fail_msg("only %d valid and %d invalid binary vectors in %s (need %d of each)", valid, invalid,
             SMA_VECTORS_DIR, MIN_BINARY_CASES);
  }
}

static void test_every_truncation_of_every_valid_vector_is_rejected(void **state) {
  static char names[MAX_CASES][TS_NAME_MAX];
  const int n = list_cases("valid", names);
  int i;
  (void)state;
  for (i = 0; i < n; i++) {
    size_t len = 0, cut;
    uint8_t *bin = read_case_file("valid", names[i], "table.bin", &len);
    if (bin == NULL) continue;
    for (cut = 0; cut < len; cut++) {
      /* A heap copy of exactly `cut` bytes: any read past it is caught by ASan. */
      uint8_t *copy = malloc(cut > 0 ? cut : 1);
      sma_table t;
      sma_error err;
      assert_non_null(copy);
      memcpy(copy, bin, cut);
      assert_int_equal(sma_table_validate(&t, copy, (uint32_t)cut, &err), SMA_E_TRUNCATED);
      assert_int_equal(err.offset, (int32_t)cut);
      free(copy);
    }
    free(bin);
  }
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_every_valid_vector_validates_and_dumps_its_expected_text),
      cmocka_unit_test(test_every_invalid_vector_fails_with_exactly_its_error_and_location),
      cmocka_unit_test(test_vector_set_has_at_least_12_valid_and_12_invalid_binary_cases),
      cmocka_unit_test(test_every_truncation_of_every_valid_vector_is_rejected),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
