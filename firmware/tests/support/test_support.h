/* Host-only helpers for the core's cmocka tests: files, golden-vector dirs, a table builder. */
#ifndef SMA_TEST_SUPPORT_H
#define SMA_TEST_SUPPORT_H

#include <stddef.h>
#include <stdint.h>

#include "sma/table.h"

#define TS_NAME_MAX 128
#define TS_PATH_MAX 1024

/* Whole file into a malloc'd buffer (with one extra NUL byte); NULL if it cannot be read. */
uint8_t *ts_read_file(const char *path, size_t *len);
int ts_file_exists(const char *path);

/* Names of the subdirectories of `dir`, sorted; returns the count (<= cap), -1 if no dir. */
int ts_list_subdirs(const char *dir, char (*names)[TS_NAME_MAX], int cap);

/* Error code from its stable name ("E_CRC"); SMA_E__COUNT if unknown. */
sma_err ts_err_from_name(const char *name);

/*
 * Parses a vector's error.txt: `E_CODE offset=N pattern=N step=N channel=N period=N`, `-`
 * for -1. Returns 0 on success, 1 for a source-only line (`SOURCE ...`), -1 if malformed.
 */
int ts_parse_error_text(const char *text, sma_error *out);

/* Formats an error like error.txt (without newline) into buf. */
void ts_format_error(const sma_error *e, char *buf, size_t cap);

/* A pattern record as written (the parsed sma_pattern reads its name in place instead). */
typedef struct {
  char name[SMA_PATTERN_NAME_LEN];
  uint16_t first_step;
  uint16_t step_count;
  uint16_t repeat;
  uint8_t end_action;
} ts_pattern;

/* Everything a table v1 holds, written by ts_build exactly as given (invalid values too). */
typedef struct {
  uint16_t tick_us;
  uint16_t pwm_period;
  uint8_t channel_count;
  uint8_t coil_type_count;
  uint8_t pattern_count;
  uint8_t max_channels_on;
  uint16_t step_count;
  sma_coil_type types[SMA_MAX_COIL_TYPES];
  char channel_name[SMA_MAX_CHANNELS][SMA_CHANNEL_NAME_LEN];
  uint8_t channel_type[SMA_MAX_CHANNELS];
  ts_pattern patterns[SMA_MAX_PATTERNS];
  uint32_t duration[SMA_MAX_STEPS];
  uint16_t duty[SMA_MAX_STEPS][SMA_MAX_CHANNELS];
} ts_spec;

/*
 * A valid spec: tick 100 us, PWM period `pwm_period` ticks, `channels` channels of one coil
 * type "T0" whose limits can never be reached (duty 1000, no cooldown, unlimited on-time,
 * sustain 1000, no heating), max_on = channels, `steps` steps of one period with all duties
 * 0, one pattern "P0" over all steps with repeat 0.
 */
void ts_spec_init(ts_spec *s, uint16_t pwm_period, uint8_t channels, uint16_t steps);

/* Serialises the spec with a correct CRC into out (>= SMA_TABLE_MAX_BYTES); returns length. */
uint32_t ts_build(const ts_spec *s, uint8_t *out);

/* Patch helpers (little-endian), and recomputation of the trailing CRC of a len-byte table. */
void ts_put16(uint8_t *b, uint32_t off, uint16_t v);
void ts_put32(uint8_t *b, uint32_t off, uint32_t v);
void ts_fix_crc(uint8_t *b, uint32_t len);

/* Byte offsets of records in a table built from `s`. */
uint32_t ts_off_type(const ts_spec *s, uint32_t i);
uint32_t ts_off_channel(const ts_spec *s, uint32_t i);
uint32_t ts_off_pattern(const ts_spec *s, uint32_t i);
uint32_t ts_off_step(const ts_spec *s, uint32_t i);

/* Deterministic PRNG for fuzz-style tests (xorshift32). */
uint32_t ts_rand(uint32_t *state);

#endif
