/* Unit tests of table.c: structural errors in spec order with locations, run check, dump. */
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

/* The base table: P = 100, 3 channels, 2 coil types, 2 patterns, 4 steps, valid. */
static void base_spec(ts_spec *s) {
  ts_spec_init(s, 100, 3, 4);
  s->coil_type_count = 2;
  s->types[1] = s->types[0];
  memcpy(s->types[1].name, "T1\0\0\0\0\0\0", 8);
  s->types[1].max_duty_pm = 500;
  s->channel_type[2] = 1;
  s->max_channels_on = 2;
  s->pattern_count = 2;
  s->patterns[0].step_count = 2;
  memcpy(s->patterns[1].name, "P1", 2);
  s->patterns[1].first_step = 2;
  s->patterns[1].step_count = 2;
  s->patterns[1].repeat = 3;
  s->duration[0] = 300;
  s->duty[0][0] = 1000;
  s->duty[1][1] = 10;
  s->duty[2][2] = 500;
  s->duty[3][0] = 250;
  s->duty[3][1] = 250;
}

/* Parses exactly `len` bytes copied to the heap, so ASan catches any read past the end. */
static sma_err parse_exact(const uint8_t *src, uint32_t len, sma_error *err) {
  sma_table t;
  uint8_t *copy = malloc(len > 0 ? len : 1);
  sma_err e;
  assert_non_null(copy);
  if (len > 0) memcpy(copy, src, len);
  e = sma_table_parse(&t, copy, len, err);
  free(copy);
  return e;
}

static sma_err validate_exact(const uint8_t *src, uint32_t len, sma_error *err) {
  sma_table t;
  uint8_t *copy = malloc(len > 0 ? len : 1);
  sma_err e;
  assert_non_null(copy);
  if (len > 0) memcpy(copy, src, len);
  e = sma_table_validate(&t, copy, len, err);
  free(copy);
  return e;
}

static void assert_loc(const sma_error *e, sma_err code, int32_t offset, int32_t pattern,
                       int32_t step, int32_t channel, int32_t period) {
  char got[160];
  ts_format_error(e, got, sizeof got);
  if (e->code != code || e->offset != offset || e->pattern != pattern || e->step != step ||
      e->channel != channel || e->period != period) {
    sma_error want;
    char w[160];
    want.code = code;
    want.offset = offset;
    want.pattern = pattern;
    want.step = step;
    want.channel = channel;
    want.period = period;
    ts_format_error(&want, w, sizeof w);
    fail_msg("got  %s\nwant %s", got, w);
  }
}

/* Builds the spec, applies a patch with a fixed CRC, parses; returns the error. */
static sma_error parse_patched(const ts_spec *s, uint32_t off, const uint8_t *bytes, uint32_t n) {
  uint8_t buf[SMA_TABLE_MAX_BYTES];
  sma_error err;
  const uint32_t len = ts_build(s, buf);
  memcpy(buf + off, bytes, n);
  ts_fix_crc(buf, len);
  (void)parse_exact(buf, len, &err);
  return err;
}

static sma_error parse_spec(const ts_spec *s) {
  uint8_t buf[SMA_TABLE_MAX_BYTES];
  sma_error err;
  const uint32_t len = ts_build(s, buf);
  (void)parse_exact(buf, len, &err);
  return err;
}

static sma_error validate_spec(const ts_spec *s) {
  uint8_t buf[SMA_TABLE_MAX_BYTES];
  sma_error err;
  const uint32_t len = ts_build(s, buf);
  (void)validate_exact(buf, len, &err);
  return err;
}

static sma_error patch8(const ts_spec *s, uint32_t off, uint8_t v) {
  return parse_patched(s, off, &v, 1);
}

static sma_error patch16(const ts_spec *s, uint32_t off, uint16_t v) {
  uint8_t b[2];
  ts_put16(b, 0, v);
  return parse_patched(s, off, b, 2);
}

static sma_error patch32(const ts_spec *s, uint32_t off, uint32_t v) {
  uint8_t b[4];
  ts_put32(b, 0, v);
  return parse_patched(s, off, b, 4);
}

/* Fewer rounds in QEMU, where one validation costs about a thousand times more. */
#ifdef SMA_TARGET_TEST
#define MUTATION_ROUNDS 2000u
#else
#define MUTATION_ROUNDS 20000u
#endif

/* ---- valid tables ---- */

static void test_valid_table_parses_and_validates_with_fields_decoded(void **state) {
  ts_spec s;
  uint8_t buf[SMA_TABLE_MAX_BYTES];
  sma_table t;
  sma_error err;
  uint32_t len;
  (void)state;
  base_spec(&s);
  len = ts_build(&s, buf);
  assert_int_equal(len, 32 + 2 * 40 + 3 * 12 + 2 * 24 + 4 * 10 + 4);
  assert_int_equal(sma_table_validate(&t, buf, len, &err), SMA_OK);
  assert_loc(&err, SMA_OK, -1, -1, -1, -1, -1);
  assert_int_equal(t.length, len);
  assert_int_equal(t.crc, sma_crc32(0, buf, len - 4));
  assert_int_equal(t.pwm_period_ticks, 100);
  assert_int_equal(t.channel_count, 3);
  assert_int_equal(t.coil_type_count, 2);
  assert_int_equal(t.pattern_count, 2);
  assert_int_equal(t.max_channels_on, 2);
  assert_int_equal(t.step_count, 4);
  assert_int_equal(t.step_size, 10);
  assert_int_equal(t.steps_offset, 32 + 80 + 36 + 48);
  assert_int_equal(t.coil_types[1].max_duty_pm, 500);
  assert_int_equal(t.channel_type[2], 1);
  assert_string_equal(sma_channel_name(&t, 1), "C1");
  assert_string_equal(sma_pattern_name(&t, 1), "P1");
  assert_int_equal(t.patterns[1].first_step, 2);
  assert_int_equal(t.patterns[1].repeat, 3);
  assert_int_equal(sma_step_duration(&t, 0), 300);
  assert_int_equal(sma_step_duty(&t, 3, 1), 250);
  assert_int_equal(sma_step_duty(&t, 1, 1), 10);
}

static void test_largest_table_is_13292_bytes_and_validates(void **state) {
  ts_spec s;
  uint8_t buf[SMA_TABLE_MAX_BYTES];
  sma_table t;
  sma_error err;
  unsigned i;
  (void)state;
  ts_spec_init(&s, 100, 22, 256);
  s.coil_type_count = 8;
  for (i = 1; i < 8; i++) {
    s.types[i] = s.types[0];
    s.types[i].name[1] = (char)('0' + i);
  }
  s.pattern_count = 16;
  for (i = 0; i < 16; i++) {
    s.patterns[i].name[0] = 'P';
    s.patterns[i].name[1] = (char)('a' + i);
    s.patterns[i].first_step = (uint16_t)(16 * i);
    s.patterns[i].step_count = 16;
  }
  for (i = 0; i < 256; i++) s.duty[i][i % 22] = 1000;
  assert_int_equal(ts_build(&s, buf), SMA_TABLE_MAX_BYTES);
  assert_int_equal(sma_table_validate(&t, buf, SMA_TABLE_MAX_BYTES, &err), SMA_OK);
}

static void test_null_error_pointer_is_allowed(void **state) {
  ts_spec s;
  uint8_t buf[SMA_TABLE_MAX_BYTES];
  sma_table t;
  uint32_t len;
  (void)state;
  base_spec(&s);
  len = ts_build(&s, buf);
  assert_int_equal(sma_table_validate(&t, buf, len, NULL), SMA_OK);
  assert_int_equal(sma_table_parse(&t, buf, 10, NULL), SMA_E_TRUNCATED);
}

/* ---- section 3, steps 1-3: size, magic, version, header size, length, CRC ---- */

static void test_buffer_shorter_than_36_bytes_is_truncated_at_its_length(void **state) {
  uint8_t buf[36] = {0};
  sma_error err;
  (void)state;
  assert_int_equal(parse_exact(buf, 35, &err), SMA_E_TRUNCATED);
  assert_loc(&err, SMA_E_TRUNCATED, 35, -1, -1, -1, -1);
  assert_int_equal(parse_exact(buf, 0, &err), SMA_E_TRUNCATED);
  assert_loc(&err, SMA_E_TRUNCATED, 0, -1, -1, -1, -1);
}

static void test_bad_magic_is_e_magic_at_0_before_crc(void **state) {
  ts_spec s;
  uint8_t buf[SMA_TABLE_MAX_BYTES];
  sma_error err;
  uint32_t len;
  (void)state;
  base_spec(&s);
  len = ts_build(&s, buf);
  buf[3] = 'X';
  assert_int_equal(parse_exact(buf, len, &err), SMA_E_MAGIC);
  assert_loc(&err, SMA_E_MAGIC, 0, -1, -1, -1, -1);
}

static void test_bad_version_is_e_version_at_4(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  base_spec(&s);
  err = patch16(&s, 4, 2);
  assert_loc(&err, SMA_E_VERSION, 4, -1, -1, -1, -1);
}

static void test_bad_header_size_is_e_header_size_at_6(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  base_spec(&s);
  err = patch16(&s, 6, 36);
  assert_loc(&err, SMA_E_HEADER_SIZE, 6, -1, -1, -1, -1);
}

static void test_magic_is_checked_before_version_and_header_size(void **state) {
  uint8_t buf[40] = {'S', 'M', 'A', 'X', 9, 0, 9, 0};
  sma_error err;
  (void)state;
  assert_int_equal(parse_exact(buf, 40, &err), SMA_E_MAGIC);
  memcpy(buf, "SMAT", 4);
  assert_int_equal(parse_exact(buf, 40, &err), SMA_E_VERSION);
  buf[4] = 1;
  assert_int_equal(parse_exact(buf, 40, &err), SMA_E_HEADER_SIZE);
}

static void test_buffer_shorter_than_total_length_is_truncated_at_its_length(void **state) {
  ts_spec s;
  uint8_t buf[SMA_TABLE_MAX_BYTES];
  sma_error err;
  uint32_t len;
  (void)state;
  base_spec(&s);
  len = ts_build(&s, buf);
  assert_int_equal(parse_exact(buf, len - 1, &err), SMA_E_TRUNCATED);
  assert_loc(&err, SMA_E_TRUNCATED, (int32_t)len - 1, -1, -1, -1, -1);
}

static void test_buffer_longer_than_total_length_is_e_length_at_8(void **state) {
  ts_spec s;
  uint8_t buf[SMA_TABLE_MAX_BYTES];
  sma_error err;
  uint32_t len;
  (void)state;
  base_spec(&s);
  len = ts_build(&s, buf);
  buf[len] = 0;
  assert_int_equal(parse_exact(buf, len + 1, &err), SMA_E_LENGTH);
  assert_loc(&err, SMA_E_LENGTH, 8, -1, -1, -1, -1);
}

static void test_total_length_below_minimum_with_longer_buffer_is_e_length(void **state) {
  ts_spec s;
  uint8_t buf[SMA_TABLE_MAX_BYTES];
  sma_error err;
  uint32_t len;
  (void)state;
  base_spec(&s);
  len = ts_build(&s, buf);
  ts_put32(buf, 8, 3); /* would put the CRC before the header: must not be read */
  assert_int_equal(parse_exact(buf, len, &err), SMA_E_LENGTH);
  assert_loc(&err, SMA_E_LENGTH, 8, -1, -1, -1, -1);
}

static void test_wrong_crc_is_e_crc_at_total_length_minus_4(void **state) {
  ts_spec s;
  uint8_t buf[SMA_TABLE_MAX_BYTES];
  sma_error err;
  uint32_t len;
  (void)state;
  base_spec(&s);
  len = ts_build(&s, buf);
  buf[len - 1] ^= 0x01;
  assert_int_equal(parse_exact(buf, len, &err), SMA_E_CRC);
  assert_loc(&err, SMA_E_CRC, (int32_t)len - 4, -1, -1, -1, -1);
}

static void test_crc_is_checked_before_header_fields(void **state) {
  ts_spec s;
  uint8_t buf[SMA_TABLE_MAX_BYTES];
  sma_error err;
  uint32_t len;
  (void)state;
  base_spec(&s);
  len = ts_build(&s, buf);
  ts_put16(buf, 12, 0); /* bad tick, CRC not fixed */
  assert_int_equal(parse_exact(buf, len, &err), SMA_E_CRC);
}

/* ---- section 3, step 4: header fields ---- */

static void test_tick_out_of_range_is_e_tick_at_12(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  base_spec(&s);
  err = patch16(&s, 12, 0);
  assert_loc(&err, SMA_E_TICK, 12, -1, -1, -1, -1);
  err = patch16(&s, 12, 10001);
  assert_loc(&err, SMA_E_TICK, 12, -1, -1, -1, -1);
  err = patch16(&s, 12, 10000);
  assert_int_equal(err.code, SMA_OK);
  err = patch16(&s, 12, 1);
  assert_int_equal(err.code, SMA_OK);
}

static void test_pwm_period_zero_is_e_pwm_period_at_14(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  base_spec(&s);
  err = patch16(&s, 14, 0);
  assert_loc(&err, SMA_E_PWM_PERIOD, 14, -1, -1, -1, -1);
}

static void test_count_fields_out_of_range_are_reported_at_their_offsets(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  base_spec(&s);
  err = patch8(&s, 16, 0);
  assert_loc(&err, SMA_E_CHANNEL_COUNT, 16, -1, -1, -1, -1);
  err = patch8(&s, 16, 23);
  assert_loc(&err, SMA_E_CHANNEL_COUNT, 16, -1, -1, -1, -1);
  err = patch8(&s, 17, 0);
  assert_loc(&err, SMA_E_COIL_TYPE_COUNT, 17, -1, -1, -1, -1);
  err = patch8(&s, 17, 9);
  assert_loc(&err, SMA_E_COIL_TYPE_COUNT, 17, -1, -1, -1, -1);
  err = patch8(&s, 18, 0);
  assert_loc(&err, SMA_E_PATTERN_COUNT, 18, -1, -1, -1, -1);
  err = patch8(&s, 18, 17);
  assert_loc(&err, SMA_E_PATTERN_COUNT, 18, -1, -1, -1, -1);
  err = patch8(&s, 19, 0);
  assert_loc(&err, SMA_E_MAX_CHANNELS_ON, 19, -1, -1, -1, -1);
  err = patch8(&s, 19, 4); /* > channel_count = 3 */
  assert_loc(&err, SMA_E_MAX_CHANNELS_ON, 19, -1, -1, -1, -1);
  err = patch16(&s, 20, 0);
  assert_loc(&err, SMA_E_STEP_COUNT, 20, -1, -1, -1, -1);
  err = patch16(&s, 20, 257);
  assert_loc(&err, SMA_E_STEP_COUNT, 20, -1, -1, -1, -1);
}

static void test_nonzero_reserved_header_fields_are_e_reserved_at_their_offsets(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  base_spec(&s);
  err = patch16(&s, 22, 1);
  assert_loc(&err, SMA_E_RESERVED, 22, -1, -1, -1, -1);
  err = patch32(&s, 24, 0x80000000u);
  assert_loc(&err, SMA_E_RESERVED, 24, -1, -1, -1, -1);
  err = patch32(&s, 28, 1);
  assert_loc(&err, SMA_E_RESERVED, 28, -1, -1, -1, -1);
}

static void test_header_fields_are_checked_in_table_order(void **state) {
  ts_spec s;
  uint8_t buf[SMA_TABLE_MAX_BYTES];
  sma_error err;
  uint32_t len;
  (void)state;
  base_spec(&s);
  len = ts_build(&s, buf);
  ts_put32(buf, 28, 1);
  buf[18] = 0;
  ts_put16(buf, 20, 0);
  ts_fix_crc(buf, len);
  (void)parse_exact(buf, len, &err);
  assert_loc(&err, SMA_E_PATTERN_COUNT, 18, -1, -1, -1, -1);
  buf[18] = 2;
  ts_fix_crc(buf, len);
  (void)parse_exact(buf, len, &err);
  assert_loc(&err, SMA_E_STEP_COUNT, 20, -1, -1, -1, -1);
  ts_put16(buf, 20, 4);
  ts_fix_crc(buf, len);
  (void)parse_exact(buf, len, &err);
  assert_loc(&err, SMA_E_RESERVED, 28, -1, -1, -1, -1);
}

static void test_counts_disagreeing_with_total_length_are_e_length_at_8(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  base_spec(&s);
  err = patch8(&s, 16, 2); /* 2 channels: computed size differs */
  assert_loc(&err, SMA_E_LENGTH, 8, -1, -1, -1, -1);
  err = patch16(&s, 20, 5);
  assert_loc(&err, SMA_E_LENGTH, 8, -1, -1, -1, -1);
}

static void test_length_is_checked_after_reserved_fields(void **state) {
  ts_spec s;
  uint8_t buf[SMA_TABLE_MAX_BYTES];
  sma_error err;
  uint32_t len;
  (void)state;
  base_spec(&s);
  len = ts_build(&s, buf);
  buf[17] = 1; /* size mismatch */
  ts_put16(buf, 22, 1);
  ts_fix_crc(buf, len);
  (void)parse_exact(buf, len, &err);
  assert_loc(&err, SMA_E_RESERVED, 22, -1, -1, -1, -1);
}

/* ---- section 3, step 5: coil types ---- */

static void test_bad_coil_type_names_are_e_name_at_the_name_field(void **state) {
  ts_spec s;
  sma_error err;
  const uint32_t o = 32 + 40; /* type 1 */
  (void)state;
  base_spec(&s);
  err = parse_patched(&s, o, (const uint8_t *)"\0\0\0\0\0\0\0\0", 8); /* empty */
  assert_loc(&err, SMA_E_NAME, (int32_t)o, -1, -1, -1, -1);
  err = parse_patched(&s, o, (const uint8_t *)"ABCDEFGH", 8); /* unterminated */
  assert_loc(&err, SMA_E_NAME, (int32_t)o, -1, -1, -1, -1);
  err = parse_patched(&s, o, (const uint8_t *)"AB\0C\0\0\0\0", 8); /* non-NUL after NUL */
  assert_loc(&err, SMA_E_NAME, (int32_t)o, -1, -1, -1, -1);
  err = parse_patched(&s, o, (const uint8_t *)"A B\0\0\0\0\0", 8); /* space */
  assert_loc(&err, SMA_E_NAME, (int32_t)o, -1, -1, -1, -1);
  err = parse_patched(&s, o, (const uint8_t *)"A/B\0\0\0\0\0", 8);
  assert_loc(&err, SMA_E_NAME, (int32_t)o, -1, -1, -1, -1);
  err = parse_patched(&s, o, (const uint8_t *)"\xC3\xA9\0\0\0\0\0\0", 8);
  assert_loc(&err, SMA_E_NAME, (int32_t)o, -1, -1, -1, -1);
  err = parse_patched(&s, o, (const uint8_t *)"aZ09_-.+", 8); /* 8 chars: no NUL left */
  assert_loc(&err, SMA_E_NAME, (int32_t)o, -1, -1, -1, -1);
  err = parse_patched(&s, o, (const uint8_t *)"aZ9_-.+\0", 8); /* 7 chars: longest valid */
  assert_int_equal(err.code, SMA_OK);
}

static void test_each_coil_limit_out_of_range_is_e_coil_limit_at_its_field(void **state) {
  ts_spec s;
  sma_error err;
  const uint32_t o = 32 + 40; /* type 1 */
  (void)state;
  base_spec(&s);
  err = patch16(&s, o + 8, 0);
  assert_loc(&err, SMA_E_COIL_LIMIT, (int32_t)o + 8, -1, -1, -1, -1);
  err = patch16(&s, o + 8, 1001);
  assert_loc(&err, SMA_E_COIL_LIMIT, (int32_t)o + 8, -1, -1, -1, -1);
  err = patch32(&s, o + 12, 0);
  assert_loc(&err, SMA_E_COIL_LIMIT, (int32_t)o + 12, -1, -1, -1, -1);
  err = patch32(&s, o + 20, 0);
  assert_loc(&err, SMA_E_COIL_LIMIT, (int32_t)o + 20, -1, -1, -1, -1);
  err = patch32(&s, o + 20, 4000001);
  assert_loc(&err, SMA_E_COIL_LIMIT, (int32_t)o + 20, -1, -1, -1, -1);
  err = patch16(&s, o + 24, 0);
  assert_loc(&err, SMA_E_COIL_LIMIT, (int32_t)o + 24, -1, -1, -1, -1);
  err = patch16(&s, o + 24, 1001);
  assert_loc(&err, SMA_E_COIL_LIMIT, (int32_t)o + 24, -1, -1, -1, -1);
  err = patch16(&s, o + 26, 0);
  assert_loc(&err, SMA_E_COIL_LIMIT, (int32_t)o + 26, -1, -1, -1, -1);
  err = patch32(&s, o + 28, 1000000001u);
  assert_loc(&err, SMA_E_COIL_LIMIT, (int32_t)o + 28, -1, -1, -1, -1);
  err = patch32(&s, o + 32, 0);
  assert_loc(&err, SMA_E_COIL_LIMIT, (int32_t)o + 32, -1, -1, -1, -1);
  err = patch32(&s, o + 32, 1000000001u);
  assert_loc(&err, SMA_E_COIL_LIMIT, (int32_t)o + 32, -1, -1, -1, -1);
  err = patch32(&s, o + 36, 1000000000u); /* resume == limit */
  assert_loc(&err, SMA_E_COIL_LIMIT, (int32_t)o + 36, -1, -1, -1, -1);
}

static void test_coil_limits_at_their_bounds_are_accepted(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  base_spec(&s);
  s.types[0].max_duty_pm = 1000;
  s.types[0].cooldown_pm = 65535;
  s.types[0].max_on_ticks = 0xFFFFFFFFu;
  s.types[0].cooldown_base_ticks = 0xFFFFFFFFu;
  s.types[0].budget_burst_ticks = 4000000;
  s.types[0].budget_sustain_pm = 1000;
  s.types[0].heat_cool_q16 = 65535;
  s.types[0].heat_gain_mk = 1000000000u;
  s.types[0].heat_limit_mk = 1000000000u;
  s.types[0].heat_resume_mk = 999999999u;
  s.types[1].max_duty_pm = 1;
  s.types[1].max_on_ticks = 1;
  s.types[1].budget_burst_ticks = 1;
  s.types[1].budget_sustain_pm = 1;
  s.types[1].heat_cool_q16 = 1;
  s.types[1].heat_gain_mk = 0;
  s.types[1].heat_limit_mk = 1;
  s.types[1].heat_resume_mk = 0;
  s.duty[2][2] = 0;
  err = parse_spec(&s);
  assert_loc(&err, SMA_OK, -1, -1, -1, -1, -1);
}

static void test_coil_type_fields_are_checked_in_table_order(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  base_spec(&s);
  s.types[0].heat_cool_q16 = 0;
  s.types[0].max_on_ticks = 0;
  s.types[1].max_duty_pm = 0;
  err = parse_spec(&s);
  assert_loc(&err, SMA_E_COIL_LIMIT, 32 + 12, -1, -1, -1, -1);
  s.types[0].max_on_ticks = 1;
  memcpy(s.types[0].name, "T 0", 3);
  err = parse_spec(&s);
  assert_loc(&err, SMA_E_NAME, 32, -1, -1, -1, -1);
}

static void test_coil_types_may_share_a_name(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  base_spec(&s);
  memcpy(s.types[1].name, s.types[0].name, 8);
  err = parse_spec(&s);
  assert_int_equal(err.code, SMA_OK);
}

/* ---- channels ---- */

static void test_bad_channel_name_is_e_name_with_channel_index(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  base_spec(&s);
  memcpy(s.channel_name[1], "C#1", 3);
  err = parse_spec(&s);
  assert_loc(&err, SMA_E_NAME, (int32_t)ts_off_channel(&s, 1), -1, -1, 1, -1);
  memcpy(s.channel_name[1], "ABCDEFGHIJ", 10); /* unterminated */
  err = parse_spec(&s);
  assert_loc(&err, SMA_E_NAME, (int32_t)ts_off_channel(&s, 1), -1, -1, 1, -1);
}

static void test_channel_coil_type_out_of_range_is_e_coil_type_ref(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  base_spec(&s);
  s.channel_type[2] = 2;
  err = parse_spec(&s);
  assert_loc(&err, SMA_E_COIL_TYPE_REF, (int32_t)ts_off_channel(&s, 2) + 10, -1, -1, 2, -1);
}

static void test_channel_reserved_byte_is_e_reserved(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  base_spec(&s);
  err = patch8(&s, ts_off_channel(&s, 0) + 11, 1);
  assert_loc(&err, SMA_E_RESERVED, (int32_t)ts_off_channel(&s, 0) + 11, -1, -1, 0, -1);
}

static void test_duplicate_channel_name_is_reported_at_the_later_record(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  base_spec(&s);
  memcpy(s.channel_name[2], "C0", 3);
  err = parse_spec(&s);
  assert_loc(&err, SMA_E_NAME, (int32_t)ts_off_channel(&s, 2), -1, -1, 2, -1);
}

static void test_channel_uniqueness_is_checked_after_the_whole_list(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  base_spec(&s);
  memcpy(s.channel_name[1], "C0", 3);
  s.channel_type[2] = 7; /* a later record error wins over the earlier duplicate */
  err = parse_spec(&s);
  assert_loc(&err, SMA_E_COIL_TYPE_REF, (int32_t)ts_off_channel(&s, 2) + 10, -1, -1, 2, -1);
}

static void test_channel_names_differing_only_in_case_are_distinct(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  base_spec(&s);
  memcpy(s.channel_name[0], "abc", 4);
  memcpy(s.channel_name[1], "ABC", 4);
  err = parse_spec(&s);
  assert_int_equal(err.code, SMA_OK);
}

/* ---- patterns ---- */

static void test_bad_pattern_name_is_e_name_with_pattern_index(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  base_spec(&s);
  memset(s.patterns[1].name, 0, 16);
  err = parse_spec(&s);
  assert_loc(&err, SMA_E_NAME, (int32_t)ts_off_pattern(&s, 1), 1, -1, -1, -1);
}

static void test_pattern_step_range_errors_are_at_first_step(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  base_spec(&s);
  s.patterns[1].step_count = 0;
  err = parse_spec(&s);
  assert_loc(&err, SMA_E_PATTERN_RANGE, (int32_t)ts_off_pattern(&s, 1) + 16, 1, -1, -1, -1);
  s.patterns[1].step_count = 3; /* 2 + 3 > 4 */
  err = parse_spec(&s);
  assert_loc(&err, SMA_E_PATTERN_RANGE, (int32_t)ts_off_pattern(&s, 1) + 16, 1, -1, -1, -1);
  s.patterns[1].first_step = 0xFFFF; /* must not wrap in 16 bits */
  s.patterns[1].step_count = 2;
  err = parse_spec(&s);
  assert_loc(&err, SMA_E_PATTERN_RANGE, (int32_t)ts_off_pattern(&s, 1) + 16, 1, -1, -1, -1);
  s.patterns[1].first_step = 0; /* overlapping patterns are fine */
  s.patterns[1].step_count = 4;
  err = parse_spec(&s);
  assert_int_equal(err.code, SMA_OK);
}

static void test_nonzero_end_action_is_e_end_action(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  base_spec(&s);
  s.patterns[0].end_action = 1;
  err = parse_spec(&s);
  assert_loc(&err, SMA_E_END_ACTION, (int32_t)ts_off_pattern(&s, 0) + 22, 0, -1, -1, -1);
}

static void test_pattern_reserved_byte_is_e_reserved(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  base_spec(&s);
  err = patch8(&s, ts_off_pattern(&s, 1) + 23, 0x80);
  assert_loc(&err, SMA_E_RESERVED, (int32_t)ts_off_pattern(&s, 1) + 23, 1, -1, -1, -1);
}

static void test_duplicate_pattern_name_is_reported_at_the_later_record(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  base_spec(&s);
  memcpy(s.patterns[1].name, "P0", 3);
  err = parse_spec(&s);
  assert_loc(&err, SMA_E_NAME, (int32_t)ts_off_pattern(&s, 1), 1, -1, -1, -1);
}

/* ---- steps ---- */

static void test_bad_step_duration_is_e_step_duration_with_global_step(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  base_spec(&s);
  s.duration[3] = 0;
  err = parse_spec(&s);
  assert_loc(&err, SMA_E_STEP_DURATION, (int32_t)ts_off_step(&s, 3), -1, 3, -1, -1);
  s.duration[3] = 150; /* not a multiple of P = 100 */
  err = parse_spec(&s);
  assert_loc(&err, SMA_E_STEP_DURATION, (int32_t)ts_off_step(&s, 3), -1, 3, -1, -1);
}

static void test_duty_above_channel_type_max_is_e_duty_at_the_duty_field(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  base_spec(&s);
  s.duty[2][2] = 501; /* channel 2 is type 1, max 500 */
  err = parse_spec(&s);
  assert_loc(&err, SMA_E_DUTY, (int32_t)ts_off_step(&s, 2) + 4 + 4, -1, 2, 2, -1);
  s.duty[2][2] = 500;
  err = parse_spec(&s);
  assert_int_equal(err.code, SMA_OK);
}

static void test_duty_giving_zero_high_ticks_is_e_duty_too_small(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  base_spec(&s);
  s.duty[1][1] = 9; /* floor(100 * 9 / 1000) = 0 */
  err = parse_spec(&s);
  assert_loc(&err, SMA_E_DUTY_TOO_SMALL, (int32_t)ts_off_step(&s, 1) + 4 + 2, -1, 1, 1, -1);
  s.duty[1][1] = 10; /* exactly one tick */
  err = parse_spec(&s);
  assert_int_equal(err.code, SMA_OK);
}

static void test_duties_are_checked_in_channel_order(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  base_spec(&s);
  s.duty[0][1] = 1;    /* too small, channel 1 */
  s.duty[0][2] = 1000; /* above max, channel 2 */
  err = parse_spec(&s);
  assert_loc(&err, SMA_E_DUTY_TOO_SMALL, (int32_t)ts_off_step(&s, 0) + 6, -1, 0, 1, -1);
}

static void test_step_with_too_many_channels_on_is_e_channels_on_at_the_record(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  base_spec(&s);
  s.duty[3][2] = 100; /* three on, max 2 */
  err = parse_spec(&s);
  assert_loc(&err, SMA_E_CHANNELS_ON, (int32_t)ts_off_step(&s, 3), -1, 3, -1, -1);
}

static void test_unused_steps_are_validated_too(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  base_spec(&s);
  s.patterns[1].step_count = 1; /* step 3 unused */
  s.duty[3][0] = 3;
  err = parse_spec(&s);
  assert_loc(&err, SMA_E_DUTY_TOO_SMALL, (int32_t)ts_off_step(&s, 3) + 4, -1, 3, 0, -1);
}

/* ---- robustness ---- */

static void test_every_truncation_of_a_valid_table_is_rejected_as_truncated(void **state) {
  ts_spec s;
  uint8_t buf[SMA_TABLE_MAX_BYTES];
  sma_error err;
  uint32_t len, n;
  (void)state;
  base_spec(&s);
  len = ts_build(&s, buf);
  for (n = 0; n < len; n++) {
    assert_int_equal(validate_exact(buf, n, &err), SMA_E_TRUNCATED);
    assert_int_equal(err.offset, (int32_t)n);
  }
}

static void test_every_single_byte_change_is_rejected(void **state) {
  ts_spec s;
  uint8_t buf[SMA_TABLE_MAX_BYTES];
  sma_error err;
  uint32_t len, i;
  uint32_t seed = 0xC0FFEEu;
  (void)state;
  base_spec(&s);
  len = ts_build(&s, buf);
  for (i = 0; i < len; i++) {
    const uint8_t old = buf[i];
    buf[i] = (uint8_t)(old ^ (uint8_t)(1u + ts_rand(&seed) % 255u));
    assert_int_not_equal(validate_exact(buf, len, &err), SMA_OK);
    buf[i] = old;
  }
}

static void test_random_mutations_with_fixed_crc_never_read_out_of_bounds(void **state) {
  ts_spec s;
  uint8_t base[SMA_TABLE_MAX_BYTES];
  uint8_t buf[SMA_TABLE_MAX_BYTES];
  sma_error err;
  uint32_t len, iter;
  uint32_t seed = 0x5EEDu;
  (void)state;
  base_spec(&s);
  /* A finite on-time makes a mutation that leaves a coil on for ever fail fast (E_ON_TIME)
     instead of playing 2^22 periods to E_NOT_STEADY. */
  s.types[0].max_on_ticks = 400;
  s.types[1].max_on_ticks = 400;
  len = ts_build(&s, base);
  for (iter = 0; iter < MUTATION_ROUNDS; iter++) {
    const uint32_t flips = 1 + ts_rand(&seed) % 4;
    uint32_t f;
    memcpy(buf, base, len);
    for (f = 0; f < flips; f++) buf[ts_rand(&seed) % (len - 4)] = (uint8_t)ts_rand(&seed);
    ts_fix_crc(buf, len);
    (void)validate_exact(buf, len, &err);
    assert_true((unsigned)err.code < (unsigned)SMA_E__COUNT);
    if (err.code != SMA_OK) assert_true(err.offset >= -1 && err.offset <= (int32_t)len);
  }
}

/* ---- run check (section 4.3) ---- */

/* One channel, P = 100; the single coil type is permissive unless a test narrows it. */
static void run_spec(ts_spec *s, uint16_t steps) { ts_spec_init(s, 100, 1, steps); }

static void test_on_time_breach_in_one_run_is_located_by_step_and_period(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  run_spec(&s, 2);
  s.types[0].max_on_ticks = 400;
  s.duration[0] = 200; /* off */
  s.duration[1] = 500; /* on for 5 periods: the 5th breaks 400 ticks */
  s.duty[1][0] = 1000;
  err = validate_spec(&s);
  assert_loc(&err, SMA_E_ON_TIME, -1, 0, 1, 0, 2 + 4);
}

static void test_on_time_across_the_wrap_of_a_forever_pattern_is_caught(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  run_spec(&s, 3);
  s.types[0].max_on_ticks = 300;
  s.duration[0] = 200; /* on 2 */
  s.duration[1] = 100; /* off 1 */
  s.duration[2] = 200; /* on 2: with the wrap, 4 periods on */
  s.duty[0][0] = 1000;
  s.duty[2][0] = 1000;
  err = validate_spec(&s);
  /* periods 0-1 step 0, 2 step 1, 3-4 step 2, then 5-6 step 0: period 6 is the 4th on. */
  assert_loc(&err, SMA_E_ON_TIME, -1, 0, 0, 0, 6);
  s.types[0].max_on_ticks = 400; /* just enough */
  err = validate_spec(&s);
  assert_loc(&err, SMA_OK, -1, -1, -1, -1, -1);
}

static void test_finite_pattern_is_checked_back_to_back(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  run_spec(&s, 3);
  s.patterns[0].repeat = 1;
  s.types[0].max_on_ticks = 300;
  s.duration[0] = 200;
  s.duration[1] = 100;
  s.duration[2] = 200;
  s.duty[0][0] = 1000;
  s.duty[2][0] = 1000;
  err = validate_spec(&s);
  assert_loc(&err, SMA_E_ON_TIME, -1, 0, 0, 0, 6);
}

static void test_cooldown_between_back_to_back_runs_is_caught(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  run_spec(&s, 2);
  s.patterns[0].repeat = 2;
  s.types[0].cooldown_base_ticks = 100;
  s.types[0].cooldown_pm = 500; /* 2 periods on need 100 + 100 ticks off */
  s.duration[0] = 200;
  s.duty[0][0] = 1000;
  s.duration[1] = 100; /* only one period off */
  err = validate_spec(&s);
  assert_loc(&err, SMA_E_COOLDOWN, -1, 0, 0, 0, 3);
  s.duration[1] = 200; /* exactly the cooldown */
  err = validate_spec(&s);
  assert_loc(&err, SMA_OK, -1, -1, -1, -1, -1);
}

static void test_budget_breach_is_found_after_the_burst_is_spent(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  run_spec(&s, 2);
  s.types[0].budget_burst_ticks = 1000;
  s.types[0].budget_sustain_pm = 500;
  s.duration[0] = 100; /* on 1 period, off 1: average 500 = sustain, never breaks */
  s.duty[0][0] = 1000;
  s.duration[1] = 100;
  err = validate_spec(&s);
  assert_loc(&err, SMA_OK, -1, -1, -1, -1, -1);
  s.duration[0] = 300; /* on 3, off 1: 3/4 > 1/2, drains 50 ticks per period */
  err = validate_spec(&s);
  assert_int_equal(err.code, SMA_E_BUDGET);
  assert_int_equal(err.pattern, 0);
  assert_int_equal(err.step, 0);
  assert_int_equal(err.channel, 0);
  assert_int_equal(err.offset, -1);
  /* the first run spends 150 of the 1000 burst ticks, each later run 100: run 9 fails */
  assert_int_equal(err.period, 37);
}

static void test_thermal_breach_of_the_steady_state_is_caught(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  run_spec(&s, 2);
  s.types[0].heat_cool_q16 = 6554; /* about 10 % per period */
  s.types[0].heat_gain_mk = 10000; /* steady rise at full duty about 100 000 mK */
  s.types[0].heat_limit_mk = 50000;
  s.types[0].heat_resume_mk = 30000;
  s.duty[0][0] = 1000; /* on, off, on, off ...: the on-period peak settles near 52 600 mK */
  err = validate_spec(&s);
  assert_int_equal(err.code, SMA_E_THERMAL);
  assert_int_equal(err.step, 0);
  assert_int_equal(err.channel, 0);
  assert_true(err.period > 10 && err.period % 2 == 0);
  s.duty[0][0] = 800; /* peak near 42 100 mK */
  err = validate_spec(&s);
  assert_loc(&err, SMA_OK, -1, -1, -1, -1, -1);
}

static void test_channel_on_in_every_period_without_breach_is_e_not_steady(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  run_spec(&s, 1); /* unlimited on-time: the on-run grows for ever, never periodic */
  s.duty[0][0] = 500;
  err = validate_spec(&s);
  assert_loc(&err, SMA_E_NOT_STEADY, -1, 0, 0, -1, (int32_t)SMA_CHECK_MAX_PERIODS);
}

#ifndef SMA_TARGET_TEST
static void count_poll(void *ctx) { (*(uint32_t *)ctx)++; }

static void test_validate_poll_is_called_through_a_long_run_check(void **state) {
  ts_spec s;
  sma_error err;
  uint8_t buf[SMA_TABLE_MAX_BYTES];
  sma_table t;
  uint32_t polls = 0;
  uint32_t len;
  (void)state;
  run_spec(&s, 1); /* never periodic: the check plays all 2^22 periods */
  s.duty[0][0] = 500;
  len = ts_build(&s, buf);
  assert_int_equal(sma_table_validate_poll(&t, buf, len, &err, count_poll, &polls),
                   SMA_E_NOT_STEADY);
  /* one call per SMA_VALIDATE_POLL_PERIODS periods, so a watchdog is fed all the way */
  assert_int_equal(polls, SMA_CHECK_MAX_PERIODS / SMA_VALIDATE_POLL_PERIODS);
}
#endif

static void test_second_pattern_error_carries_its_pattern_index(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  run_spec(&s, 2);
  s.pattern_count = 2;
  s.patterns[0].step_count = 1;
  memcpy(s.patterns[1].name, "P1", 2);
  s.patterns[1].first_step = 1;
  s.patterns[1].step_count = 1;
  s.types[0].max_on_ticks = 100;
  s.duration[1] = 200;
  s.duty[1][0] = 1000;
  err = validate_spec(&s);
  assert_loc(&err, SMA_E_ON_TIME, -1, 1, 0, 0, 1);
}

static void test_pwm_period_longer_than_max_on_breaks_at_period_0(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  run_spec(&s, 1);
  s.types[0].max_on_ticks = 99;
  s.duty[0][0] = 10;
  err = validate_spec(&s);
  assert_loc(&err, SMA_E_ON_TIME, -1, 0, 0, 0, 0);
}

static void test_run_not_periodic_within_2_pow_22_periods_is_e_not_steady(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  ts_spec_init(&s, 1, 1, 1);
  s.duration[0] = SMA_CHECK_MAX_PERIODS + 1; /* the second snapshot comes too late */
  err = validate_spec(&s);
  assert_loc(&err, SMA_E_NOT_STEADY, -1, 0, 0, -1, (int32_t)SMA_CHECK_MAX_PERIODS);
}

static void test_snapshot_at_exactly_2_pow_22_periods_still_counts(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  ts_spec_init(&s, 1, 1, 1);
  s.duration[0] = SMA_CHECK_MAX_PERIODS;
  err = validate_spec(&s);
  assert_loc(&err, SMA_OK, -1, -1, -1, -1, -1);
}

static void test_finite_pattern_snapshots_only_at_each_restart(void **state) {
  ts_spec s;
  sma_error err;
  (void)state;
  ts_spec_init(&s, 1, 1, 1);
  s.duration[0] = 1500000;
  s.patterns[0].repeat = 3; /* restart after 4 500 000 periods: too late */
  err = validate_spec(&s);
  assert_loc(&err, SMA_E_NOT_STEADY, -1, 0, 0, -1, (int32_t)SMA_CHECK_MAX_PERIODS);
  s.patterns[0].repeat = 0; /* every repetition is a snapshot */
  err = validate_spec(&s);
  assert_loc(&err, SMA_OK, -1, -1, -1, -1, -1);
  s.patterns[0].repeat = 2; /* restart at 3 000 000 */
  err = validate_spec(&s);
  assert_loc(&err, SMA_OK, -1, -1, -1, -1, -1);
}

/* ---- names and text ---- */

static void test_every_error_code_has_its_stable_name(void **state) {
  (void)state;
  assert_string_equal(sma_err_name(SMA_OK), "OK");
  assert_string_equal(sma_err_name(SMA_E_TRUNCATED), "E_TRUNCATED");
  assert_string_equal(sma_err_name(SMA_E_CRC), "E_CRC");
  assert_string_equal(sma_err_name(SMA_E_THERMAL), "E_THERMAL");
  assert_string_equal(sma_err_name(SMA_E_STEP_COUNT), "E_STEP_COUNT");
  assert_string_equal(sma_err_name(SMA_E_NOT_STEADY), "E_NOT_STEADY");
  assert_string_equal(sma_err_name(SMA_E_RESERVED), "E_RESERVED");
  assert_string_equal(sma_err_name(SMA_E__COUNT), "E_UNKNOWN");
  {
    int i;
    for (i = 0; i < (int)SMA_E__COUNT; i++) {
      assert_int_equal(ts_err_from_name(sma_err_name((sma_err)i)), i);
    }
  }
}

static void test_dump_prints_the_canonical_text_form(void **state) {
  ts_spec s;
  uint8_t buf[SMA_TABLE_MAX_BYTES];
  sma_table t;
  char text[2048];
  char want[2048];
  uint32_t len;
  size_t n;
  (void)state;
  base_spec(&s);
  len = ts_build(&s, buf);
  assert_int_equal(sma_table_validate(&t, buf, len, NULL), SMA_OK);
  n = sma_table_dump(&t, text, sizeof text);
  snprintf(want, sizeof want,
           "table v1 crc=0x%08X length=%u tick_us=100 pwm_period=100 channels=3 max_on=2\n"
           "type 0 T0 max_duty=1000 max_on=4294967295 cool_base=0 cool_pm=0 burst=4000000 "
           "sustain=1000 cool_q16=65535 gain=0 limit=1000000000 resume=0\n"
           "type 1 T1 max_duty=500 max_on=4294967295 cool_base=0 cool_pm=0 burst=4000000 "
           "sustain=1000 cool_q16=65535 gain=0 limit=1000000000 resume=0\n"
           "channel 0 C0 type=0\n"
           "channel 1 C1 type=0\n"
           "channel 2 C2 type=1\n"
           "pattern 0 P0 steps=0+2 repeat=0 end=off\n"
           "pattern 1 P1 steps=2+2 repeat=3 end=off\n"
           "step 0 duration=300 duty=1000,0,0\n"
           "step 1 duration=100 duty=0,10,0\n"
           "step 2 duration=100 duty=0,0,500\n"
           "step 3 duration=100 duty=250,250,0\n",
           (unsigned)t.crc, (unsigned)len);
  assert_string_equal(text, want);
  assert_int_equal(n, strlen(want));
}

static void test_dump_into_a_short_buffer_truncates_and_reports_the_full_length(void **state) {
  ts_spec s;
  uint8_t buf[SMA_TABLE_MAX_BYTES];
  sma_table t;
  char full[2048];
  char small[21];
  size_t n;
  uint32_t len;
  (void)state;
  base_spec(&s);
  len = ts_build(&s, buf);
  assert_int_equal(sma_table_parse(&t, buf, len, NULL), SMA_OK);
  n = sma_table_dump(&t, full, sizeof full);
  memset(small, 'x', sizeof small);
  assert_int_equal(sma_table_dump(&t, small, sizeof small), n);
  assert_int_equal(small[20], '\0');
  assert_memory_equal(small, full, 20);
  assert_int_equal(sma_table_dump(&t, NULL, 0), n);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_valid_table_parses_and_validates_with_fields_decoded),
      cmocka_unit_test(test_largest_table_is_13292_bytes_and_validates),
      cmocka_unit_test(test_null_error_pointer_is_allowed),
      cmocka_unit_test(test_buffer_shorter_than_36_bytes_is_truncated_at_its_length),
      cmocka_unit_test(test_bad_magic_is_e_magic_at_0_before_crc),
      cmocka_unit_test(test_bad_version_is_e_version_at_4),
      cmocka_unit_test(test_bad_header_size_is_e_header_size_at_6),
      cmocka_unit_test(test_magic_is_checked_before_version_and_header_size),
      cmocka_unit_test(test_buffer_shorter_than_total_length_is_truncated_at_its_length),
      cmocka_unit_test(test_buffer_longer_than_total_length_is_e_length_at_8),
      cmocka_unit_test(test_total_length_below_minimum_with_longer_buffer_is_e_length),
      cmocka_unit_test(test_wrong_crc_is_e_crc_at_total_length_minus_4),
      cmocka_unit_test(test_crc_is_checked_before_header_fields),
      cmocka_unit_test(test_tick_out_of_range_is_e_tick_at_12),
      cmocka_unit_test(test_pwm_period_zero_is_e_pwm_period_at_14),
      cmocka_unit_test(test_count_fields_out_of_range_are_reported_at_their_offsets),
      cmocka_unit_test(test_nonzero_reserved_header_fields_are_e_reserved_at_their_offsets),
      cmocka_unit_test(test_header_fields_are_checked_in_table_order),
      cmocka_unit_test(test_counts_disagreeing_with_total_length_are_e_length_at_8),
      cmocka_unit_test(test_length_is_checked_after_reserved_fields),
      cmocka_unit_test(test_bad_coil_type_names_are_e_name_at_the_name_field),
      cmocka_unit_test(test_each_coil_limit_out_of_range_is_e_coil_limit_at_its_field),
      cmocka_unit_test(test_coil_limits_at_their_bounds_are_accepted),
      cmocka_unit_test(test_coil_type_fields_are_checked_in_table_order),
      cmocka_unit_test(test_coil_types_may_share_a_name),
      cmocka_unit_test(test_bad_channel_name_is_e_name_with_channel_index),
      cmocka_unit_test(test_channel_coil_type_out_of_range_is_e_coil_type_ref),
      cmocka_unit_test(test_channel_reserved_byte_is_e_reserved),
      cmocka_unit_test(test_duplicate_channel_name_is_reported_at_the_later_record),
      cmocka_unit_test(test_channel_uniqueness_is_checked_after_the_whole_list),
      cmocka_unit_test(test_channel_names_differing_only_in_case_are_distinct),
      cmocka_unit_test(test_bad_pattern_name_is_e_name_with_pattern_index),
      cmocka_unit_test(test_pattern_step_range_errors_are_at_first_step),
      cmocka_unit_test(test_nonzero_end_action_is_e_end_action),
      cmocka_unit_test(test_pattern_reserved_byte_is_e_reserved),
      cmocka_unit_test(test_duplicate_pattern_name_is_reported_at_the_later_record),
      cmocka_unit_test(test_bad_step_duration_is_e_step_duration_with_global_step),
      cmocka_unit_test(test_duty_above_channel_type_max_is_e_duty_at_the_duty_field),
      cmocka_unit_test(test_duty_giving_zero_high_ticks_is_e_duty_too_small),
      cmocka_unit_test(test_duties_are_checked_in_channel_order),
      cmocka_unit_test(test_step_with_too_many_channels_on_is_e_channels_on_at_the_record),
      cmocka_unit_test(test_unused_steps_are_validated_too),
      cmocka_unit_test(test_every_truncation_of_a_valid_table_is_rejected_as_truncated),
      cmocka_unit_test(test_every_single_byte_change_is_rejected),
      cmocka_unit_test(test_random_mutations_with_fixed_crc_never_read_out_of_bounds),
      cmocka_unit_test(test_on_time_breach_in_one_run_is_located_by_step_and_period),
      cmocka_unit_test(test_on_time_across_the_wrap_of_a_forever_pattern_is_caught),
      cmocka_unit_test(test_finite_pattern_is_checked_back_to_back),
      cmocka_unit_test(test_cooldown_between_back_to_back_runs_is_caught),
      cmocka_unit_test(test_budget_breach_is_found_after_the_burst_is_spent),
      cmocka_unit_test(test_thermal_breach_of_the_steady_state_is_caught),
      cmocka_unit_test(test_channel_on_in_every_period_without_breach_is_e_not_steady),
#ifndef SMA_TARGET_TEST /* another 2^22-period run: the M4 in QEMU already plays five */
      cmocka_unit_test(test_validate_poll_is_called_through_a_long_run_check),
#endif
      cmocka_unit_test(test_second_pattern_error_carries_its_pattern_index),
      cmocka_unit_test(test_pwm_period_longer_than_max_on_breaks_at_period_0),
      cmocka_unit_test(test_run_not_periodic_within_2_pow_22_periods_is_e_not_steady),
      cmocka_unit_test(test_snapshot_at_exactly_2_pow_22_periods_still_counts),
      cmocka_unit_test(test_finite_pattern_snapshots_only_at_each_restart),
      cmocka_unit_test(test_every_error_code_has_its_stable_name),
      cmocka_unit_test(test_dump_prints_the_canonical_text_form),
      cmocka_unit_test(test_dump_into_a_short_buffer_truncates_and_reports_the_full_length),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
