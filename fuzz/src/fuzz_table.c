/* Fuzz target: the table validator (sma_table_validate, run check) on arbitrary bytes. */
#include <stdint.h>
#include <string.h>

#include "fuzz_common.h"
#include "sma/limits.h"
#include "sma/player.h"
#include "sma/proto.h"
#include "sma/table.h"

/*
 * Input: one mode byte, then the table bytes. Mode bit 0: write total_length = the bytes
 * given; bit 1: write a correct trailing CRC. Without them almost every mutation would stop at
 * E_LENGTH or E_CRC, and the fields behind the CRC (section 3, steps 4-6) would never be
 * reached; with them clear, the length and CRC checks themselves are fuzzed.
 */
#define MAX_IN (SMA_TABLE_MAX_BYTES + 64u)
#define PLAY_PERIODS_PER_PATTERN 256u
#define PLAY_PERIODS_TOTAL 1024u

static uint8_t buf[MAX_IN];

/* Verdicts over a run (SMA_FUZZ_STATS=1 prints them at exit): which checks the inputs reach. */
static unsigned long verdicts[SMA_E__COUNT], abandoned;

static void print_stats(void) {
  unsigned i;
  fprintf(stderr, "fuzz_table stats: %lu abandoned (run check too long), verdicts:", abandoned);
  for (i = 0; i < (unsigned)SMA_E__COUNT; i++) {
    if (verdicts[i]) fprintf(stderr, " %s=%lu", sma_err_name((sma_err)i), verdicts[i]);
  }
  fprintf(stderr, "\n");
}

int LLVMFuzzerInitialize(int *argc, char ***argv) {
  (void)argc;
  (void)argv;
  if (getenv("SMA_FUZZ_STATS") != NULL) atexit(print_stats);
  return 0;
}

/* Location rules of pattern-table.md section 3 for a refused table of `len` bytes. */
static void check_error(const sma_error *e, sma_err code, uint32_t len) {
  FUZZ_CHECK(code > SMA_OK && code < SMA_E__COUNT, "undocumented code %d", (int)code);
  FUZZ_CHECK(e->code == code, "err.code %d != returned %d", (int)e->code, (int)code);
  FUZZ_CHECK(strcmp(sma_err_name(code), "E_UNKNOWN") != 0, "code %d has no name", (int)code);
  if (fuzz_is_run_check_code(code)) {
    FUZZ_CHECK(e->offset == -1, "run-check error %s with offset %d", sma_err_name(code),
               (int)e->offset);
    FUZZ_CHECK(e->pattern >= 0 && e->pattern < (int32_t)SMA_MAX_PATTERNS, "pattern %d",
               (int)e->pattern);
    FUZZ_CHECK(e->step >= 0 && e->step < (int32_t)SMA_MAX_STEPS, "step %d", (int)e->step);
    FUZZ_CHECK(e->period >= 0 && e->period <= (int32_t)SMA_CHECK_MAX_PERIODS, "period %d",
               (int)e->period);
    if (code == SMA_E_NOT_STEADY) {
      FUZZ_CHECK(e->channel == -1 && e->period == (int32_t)SMA_CHECK_MAX_PERIODS,
                 "E_NOT_STEADY at channel %d period %d", (int)e->channel, (int)e->period);
    } else {
      FUZZ_CHECK(e->channel >= 0 && e->channel < (int32_t)SMA_MAX_CHANNELS, "channel %d",
                 (int)e->channel);
    }
  } else {
    FUZZ_CHECK(e->offset >= 0 && (uint32_t)e->offset <= len, "%s offset %d outside 0..%u",
               sma_err_name(code), (int)e->offset, (unsigned)len);
    FUZZ_CHECK(e->period == -1, "structural %s with period %d", sma_err_name(code), (int)e->period);
    if (code == SMA_E_TRUNCATED) FUZZ_CHECK((uint32_t)e->offset == len, "E_TRUNCATED offset");
    if (code == SMA_E_LENGTH) FUZZ_CHECK(e->offset == 8, "E_LENGTH offset %d", (int)e->offset);
    if (code == SMA_E_CRC) FUZZ_CHECK((uint32_t)e->offset == len - 4u, "E_CRC offset");
  }
}

/* An accepted table obeys every structural rule, re-read here from the parsed view. */
static void check_structure(const sma_table *t, const uint8_t *bytes, uint32_t len) {
  uint16_t s;
  uint8_t c, p;
  FUZZ_CHECK(t->length == len && t->bytes == bytes, "view does not describe the bytes");
  FUZZ_CHECK(t->crc == sma_get32(bytes + len - 4u), "crc field");
  FUZZ_CHECK(t->crc == sma_crc32(0, bytes, len - 4u), "accepted with a wrong CRC");
  FUZZ_CHECK(t->channel_count >= 1u && t->channel_count <= SMA_MAX_CHANNELS, "channels");
  FUZZ_CHECK(t->max_channels_on >= 1u && t->max_channels_on <= t->channel_count, "max_on");
  FUZZ_CHECK(t->pwm_period_ticks >= 1u, "pwm period 0");
  for (c = 0; c < t->channel_count; c++) {
    FUZZ_CHECK(t->channel_type[c] < t->coil_type_count, "channel %u type ref", c);
    FUZZ_CHECK(strlen(sma_channel_name(t, c)) >= 1u, "empty channel name");
  }
  for (p = 0; p < t->pattern_count; p++) {
    const sma_pattern *pt = &t->patterns[p];
    FUZZ_CHECK(pt->step_count >= 1u && pt->first_step + pt->step_count <= t->step_count,
               "pattern %u range", p);
  }
  for (s = 0; s < t->step_count; s++) {
    const uint32_t d = sma_step_duration(t, s);
    unsigned on = 0;
    FUZZ_CHECK(d > 0u && d % t->pwm_period_ticks == 0u, "step %u duration %u", s, (unsigned)d);
    for (c = 0; c < t->channel_count; c++) {
      const uint16_t duty = sma_step_duty(t, s, c);
      const sma_coil_type *ct = &t->coil_types[t->channel_type[c]];
      if (duty == 0u) continue;
      on++;
      FUZZ_CHECK(duty <= ct->max_duty_pm, "step %u channel %u duty %u > max %u", s, c, duty,
                 ct->max_duty_pm);
      FUZZ_CHECK((uint32_t)t->pwm_period_ticks * duty / 1000u >= 1u, "duty below one tick");
    }
    FUZZ_CHECK(on <= t->max_channels_on, "step %u has %u channels on", s, on);
  }
}

/*
 * The promise of an accepted table (pattern-table.md 4.4): played by the player, pattern by
 * pattern, back to back from rest, the guard never holds nor faults a channel. Bounded here;
 * the validator itself proved it for the whole (periodic) run.
 */
static void check_play(const sma_table *t) {
  uint32_t total = 0;
  uint8_t p;
  for (p = 0; p < t->pattern_count && total < PLAY_PERIODS_TOTAL; p++) {
    sma_limits_state ls;
    sma_player pl;
    uint32_t k;
    sma_limits_reset(&ls, t);
    sma_player_init(&pl, t);
    FUZZ_CHECK(sma_player_start(&pl, p) == SMA_OK, "pattern %u does not start", p);
    for (k = 0; k < PLAY_PERIODS_PER_PATTERN && total < PLAY_PERIODS_TOTAL; k++, total++) {
      uint16_t duty[SMA_MAX_CHANNELS], driven[SMA_MAX_CHANNELS];
      sma_limits_verdict v;
      uint8_t c;
      if (!sma_player_next_period(&pl, duty, NULL)) {
        /* A finite pattern ended: the worst case starts it again in the next period. */
        FUZZ_CHECK(sma_player_start(&pl, p) == SMA_OK, "restart");
        FUZZ_CHECK(sma_player_next_period(&pl, duty, NULL), "restarted run has no period");
      }
      v = sma_limits_step(&ls, t, duty, driven);
      FUZZ_CHECK(v.code == SMA_OK && v.held_mask == 0u && v.fault_mask == 0u,
                 "accepted table breaches %s at pattern %u period %u channel %d",
                 sma_err_name(v.code), p, (unsigned)k, (int)v.channel);
      for (c = 0; c < t->channel_count; c++) {
        FUZZ_CHECK(driven[c] == duty[c], "guard changed channel %u", c);
      }
    }
  }
}

static void bounded_poll(void *ctx) {
  (void)ctx;
  fuzz_poll_hook();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  sma_table t, tp;
  sma_error e, ep;
  sma_err r, rp;
  uint32_t len;
  static char text[64 * 1024];
  if (size < 1u || size - 1u > MAX_IN) return 0;
  len = (uint32_t)(size - 1u);
  memcpy(buf, data + 1, len);
  if ((data[0] & 1u) && len >= 12u) sma_put32(buf + 8, len);
  if ((data[0] & 2u) && len >= 8u) sma_put32(buf + len - 4u, sma_crc32(0, buf, len - 4u));

  fuzz_polls = 0;
  fuzz_bounded = 1;
  if (setjmp(fuzz_escape) != 0) { /* run check too long for fuzzing: abandoned */
    abandoned++;
    return 0;
  }
  r = sma_table_validate_poll(&t, buf, len, &e, bounded_poll, NULL);
  fuzz_bounded = 0;
  verdicts[r]++;
  /* The structural parse is the validator's first half: same verdict unless the run check
   * is what refused it. */
  rp = sma_table_parse(&tp, buf, len, &ep);
  if (r == SMA_OK || fuzz_is_run_check_code(r)) {
    FUZZ_CHECK(rp == SMA_OK, "validate says %s but parse says %s", sma_err_name(r),
               sma_err_name(rp));
  } else {
    FUZZ_CHECK(rp == r && ep.offset == e.offset && ep.pattern == e.pattern && ep.step == e.step &&
                   ep.channel == e.channel,
               "parse (%s @%d) and validate (%s @%d) disagree", sma_err_name(rp), (int)ep.offset,
               sma_err_name(r), (int)e.offset);
  }
  if (r != SMA_OK) {
    check_error(&e, r, len);
    return 0;
  }
  FUZZ_CHECK(e.code == SMA_OK, "accepted with err.code %d", (int)e.code);
  check_structure(&t, buf, len);
  {
    const size_t need = sma_table_dump(&t, text, sizeof text);
    FUZZ_CHECK(need < sizeof text && strlen(text) == need, "dump of %u bytes", (unsigned)need);
  }
  check_play(&t);
  return 0;
}
