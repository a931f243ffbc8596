/* Pattern table v1: constants, parsed view and validator API (spec: docs/spec/pattern-table.md). */
#ifndef SMA_TABLE_H
#define SMA_TABLE_H

#include <stddef.h>
#include <stdint.h>

#define SMA_TABLE_VERSION 1u
#define SMA_TABLE_HEADER_SIZE 32u
#define SMA_TABLE_COIL_TYPE_SIZE 40u
#define SMA_TABLE_CHANNEL_SIZE 12u
#define SMA_TABLE_PATTERN_SIZE 24u
#define SMA_MAX_CHANNELS 22u
#define SMA_MAX_COIL_TYPES 8u
#define SMA_MAX_PATTERNS 16u
#define SMA_MAX_STEPS 256u
#define SMA_TABLE_MAX_BYTES 13292u
#define SMA_TABLE_MIN_BYTES 36u
#define SMA_COIL_TYPE_NAME_LEN 8u
#define SMA_CHANNEL_NAME_LEN 10u
#define SMA_PATTERN_NAME_LEN 16u
#define SMA_CHECK_MAX_PERIODS (1ul << 22)
#define SMA_COOL 0xFFFFFFFFu

/* Error codes: values are part of the spec (section 5) and of the protocol. */
typedef enum {
  SMA_OK = 0,
  SMA_E_TRUNCATED = 1,
  SMA_E_MAGIC = 2,
  SMA_E_VERSION = 3,
  SMA_E_HEADER_SIZE = 4,
  SMA_E_LENGTH = 5,
  SMA_E_CRC = 6,
  SMA_E_TICK = 7,
  SMA_E_PWM_PERIOD = 8,
  SMA_E_CHANNEL_COUNT = 9,
  SMA_E_COIL_TYPE_COUNT = 10,
  SMA_E_PATTERN_COUNT = 11,
  SMA_E_MAX_CHANNELS_ON = 12,
  SMA_E_NAME = 13,
  SMA_E_COIL_LIMIT = 14,
  SMA_E_COIL_TYPE_REF = 15,
  SMA_E_PATTERN_RANGE = 16,
  SMA_E_END_ACTION = 17,
  SMA_E_STEP_DURATION = 18,
  SMA_E_DUTY = 19,
  SMA_E_DUTY_TOO_SMALL = 20,
  SMA_E_CHANNELS_ON = 21,
  SMA_E_COOLDOWN = 22,
  SMA_E_ON_TIME = 23,
  SMA_E_BUDGET = 24,
  SMA_E_THERMAL = 25,
  SMA_E_STEP_COUNT = 26,
  SMA_E_NOT_STEADY = 27,
  SMA_E_RESERVED = 28,
  SMA_E__COUNT
} sma_err;

/* Where an error was found; -1 where a field does not apply. */
typedef struct {
  sma_err code;
  int32_t offset;  /* byte offset of the offending field (structural errors) */
  int32_t pattern; /* run-check errors and pattern/step errors */
  int32_t step;
  int32_t channel;
  int32_t period; /* run check: period index from the start of the run */
} sma_error;

/* Limits of one coil type, decoded (units as in the spec, section 2.2). */
typedef struct {
  char name[SMA_COIL_TYPE_NAME_LEN];
  uint16_t max_duty_pm;
  uint16_t cooldown_pm;
  uint32_t max_on_ticks;
  uint32_t cooldown_base_ticks;
  uint32_t budget_burst_ticks;
  uint16_t budget_sustain_pm;
  uint16_t heat_cool_q16;
  uint32_t heat_gain_mk;
  uint32_t heat_limit_mk;
  uint32_t heat_resume_mk;
} sma_coil_type;

/* Names are not copied out of the table (they cost 476 bytes of RAM at 22 channels and 16
 * patterns): read them in place with sma_channel_name() and sma_pattern_name(). */
typedef struct {
  uint16_t first_step;
  uint16_t step_count;
  uint16_t repeat; /* 0 = until stopped */
  uint8_t end_action;
} sma_pattern;

/* A validated table, read in place: no copy of the steps is made. `bytes` must outlive it. */
typedef struct {
  const uint8_t *bytes;
  uint32_t length;
  uint32_t crc;
  uint16_t tick_us;
  uint16_t pwm_period_ticks;
  uint8_t channel_count;
  uint8_t coil_type_count;
  uint8_t pattern_count;
  uint8_t max_channels_on;
  uint16_t step_count;
  sma_coil_type coil_types[SMA_MAX_COIL_TYPES];
  uint8_t channel_type[SMA_MAX_CHANNELS];
  sma_pattern patterns[SMA_MAX_PATTERNS];
  uint32_t channels_offset; /* byte offset of channel record 0 */
  uint32_t patterns_offset; /* byte offset of pattern record 0 */
  uint32_t steps_offset;    /* byte offset of step 0 */
  uint32_t step_size;       /* 4 + 2 * channel_count */
} sma_table;

/* Names of a parsed table, read in place: NUL-terminated (the parser checked it), valid while
 * `bytes` is. Index < channel_count / pattern_count. */
const char *sma_channel_name(const sma_table *t, uint8_t channel);
const char *sma_pattern_name(const sma_table *t, uint8_t pattern);

/* CRC-32/ISO-HDLC. Start with crc = 0 for a new computation; chainable over pieces. */
uint32_t sma_crc32(uint32_t crc, const void *data, size_t len);

/* Structural parse and checks (spec section 3, steps 1-5): fills `t`, no run check. */
sma_err sma_table_parse(sma_table *t, const uint8_t *bytes, uint32_t len, sma_error *err);

/*
 * Full validation: parse plus the worst-case run check of every pattern (section 4.3). `err`
 * (may be NULL) gets the first error's code and location (section 3). No heap, about 1.2 kB
 * of stack on a Cortex-M4; the run check plays up to 2^22 periods per pattern.
 */
sma_err sma_table_validate(sma_table *t, const uint8_t *bytes, uint32_t len, sma_error *err);

/* As sma_table_validate, calling poll(poll_ctx) every SMA_VALIDATE_POLL_PERIODS periods of the
 * run check (the board kicks its watchdog there: a table slow to settle can take minutes). */
typedef void (*sma_poll_fn)(void *ctx);
#define SMA_VALIDATE_POLL_PERIODS 1024u
sma_err sma_table_validate_poll(sma_table *t, const uint8_t *bytes, uint32_t len, sma_error *err,
                                sma_poll_fn poll, void *poll_ctx);

/* Step accessors on a parsed table (index < step_count, channel < channel_count). */
uint32_t sma_step_duration(const sma_table *t, uint16_t step);
uint16_t sma_step_duty(const sma_table *t, uint16_t step, uint8_t channel);

/* Stable names of error codes ("E_CRC", "OK", ...). */
const char *sma_err_name(sma_err code);

/* Canonical text form (spec section 7) into buf; returns the length it needs (like snprintf). */
size_t sma_table_dump(const sma_table *t, char *buf, size_t cap);

#endif
