/* Pattern table v1: structural parse in spec order, full validation, accessors, text dump. */
#include <string.h>

#include "sma/limits.h"
#include "sma/player.h"
#include "sma/table.h"

/* Little-endian reads byte by byte: the table may sit at any alignment in RAM or flash. */
static uint16_t rd16(const uint8_t *b, uint32_t off) {
  return (uint16_t)((uint16_t)b[off] | (uint16_t)((uint16_t)b[off + 1u] << 8));
}

static uint32_t rd32(const uint8_t *b, uint32_t off) {
  return (uint32_t)b[off] | ((uint32_t)b[off + 1u] << 8) | ((uint32_t)b[off + 2u] << 16) |
         ((uint32_t)b[off + 3u] << 24);
}

static void err_clear(sma_error *err) {
  err->code = SMA_OK;
  err->offset = -1;
  err->pattern = -1;
  err->step = -1;
  err->channel = -1;
  err->period = -1;
}

/* Records a structural error at `offset` and returns its code (the other fields stay -1). */
static sma_err fail_at(sma_error *err, sma_err code, uint32_t offset) {
  err->code = code;
  err->offset = (int32_t)offset;
  return code;
}

static int name_char_ok(uint8_t c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
         c == '-' || c == '.' || c == '+';
}

/* Spec 2.6: 1..n-1 allowed characters, then only NUL bytes to the end of the field. */
static int name_ok(const uint8_t *f, uint32_t n) {
  uint32_t i = 0;
  while (i < n && f[i] != 0u) {
    if (!name_char_ok(f[i])) return 0;
    i++;
  }
  if (i == 0u || i == n) return 0; /* empty or unterminated */
  for (; i < n; i++) {
    if (f[i] != 0u) return 0;
  }
  return 1;
}

/* Bytes of every part of a table with these counts (64-bit so no count can wrap it). */
static uint64_t computed_length(uint32_t channels, uint32_t types, uint32_t patterns,
                                uint32_t steps) {
  return (uint64_t)SMA_TABLE_HEADER_SIZE + (uint64_t)SMA_TABLE_COIL_TYPE_SIZE * types +
         (uint64_t)SMA_TABLE_CHANNEL_SIZE * channels + (uint64_t)SMA_TABLE_PATTERN_SIZE * patterns +
         (uint64_t)(4u + 2u * channels) * steps + 4u;
}

static sma_err parse_header(sma_table *t, const uint8_t *b, uint32_t len, sma_error *err) {
  uint32_t total;
  if (len < SMA_TABLE_MIN_BYTES) return fail_at(err, SMA_E_TRUNCATED, len);
  if (b[0] != 0x53u || b[1] != 0x4Du || b[2] != 0x41u || b[3] != 0x54u) {
    return fail_at(err, SMA_E_MAGIC, 0);
  }
  if (rd16(b, 4) != SMA_TABLE_VERSION) return fail_at(err, SMA_E_VERSION, 4);
  if (rd16(b, 6) != SMA_TABLE_HEADER_SIZE) return fail_at(err, SMA_E_HEADER_SIZE, 6);
  total = rd32(b, 8);
  if (len < total) return fail_at(err, SMA_E_TRUNCATED, len);
  if (len > total) return fail_at(err, SMA_E_LENGTH, 8);
  /* From here len == total >= 36, so the CRC field lies inside the buffer. */
  t->crc = sma_crc32(0, b, total - 4u);
  if (t->crc != rd32(b, total - 4u)) return fail_at(err, SMA_E_CRC, total - 4u);

  t->bytes = b;
  t->length = total;
  t->tick_us = rd16(b, 12);
  t->pwm_period_ticks = rd16(b, 14);
  t->channel_count = b[16];
  t->coil_type_count = b[17];
  t->pattern_count = b[18];
  t->max_channels_on = b[19];
  t->step_count = rd16(b, 20);
  if (t->tick_us < 1u || t->tick_us > 10000u) return fail_at(err, SMA_E_TICK, 12);
  if (t->pwm_period_ticks == 0u) return fail_at(err, SMA_E_PWM_PERIOD, 14);
  if (t->channel_count < 1u || t->channel_count > SMA_MAX_CHANNELS) {
    return fail_at(err, SMA_E_CHANNEL_COUNT, 16);
  }
  if (t->coil_type_count < 1u || t->coil_type_count > SMA_MAX_COIL_TYPES) {
    return fail_at(err, SMA_E_COIL_TYPE_COUNT, 17);
  }
  if (t->pattern_count < 1u || t->pattern_count > SMA_MAX_PATTERNS) {
    return fail_at(err, SMA_E_PATTERN_COUNT, 18);
  }
  if (t->max_channels_on < 1u || t->max_channels_on > t->channel_count) {
    return fail_at(err, SMA_E_MAX_CHANNELS_ON, 19);
  }
  if (t->step_count < 1u || t->step_count > SMA_MAX_STEPS) {
    return fail_at(err, SMA_E_STEP_COUNT, 20);
  }
  if (rd16(b, 22) != 0u) return fail_at(err, SMA_E_RESERVED, 22);
  if (rd32(b, 24) != 0u) return fail_at(err, SMA_E_RESERVED, 24);
  if (rd32(b, 28) != 0u) return fail_at(err, SMA_E_RESERVED, 28);
  if (computed_length(t->channel_count, t->coil_type_count, t->pattern_count, t->step_count) !=
      total) {
    return fail_at(err, SMA_E_LENGTH, 8);
  }
  t->step_size = 4u + 2u * (uint32_t)t->channel_count;
  t->steps_offset = SMA_TABLE_HEADER_SIZE + SMA_TABLE_COIL_TYPE_SIZE * t->coil_type_count +
                    SMA_TABLE_CHANNEL_SIZE * t->channel_count +
                    SMA_TABLE_PATTERN_SIZE * t->pattern_count;
  return SMA_OK;
}

/* Coil types (spec 2.2): each field in table order; errors carry only the offset. */
static sma_err parse_coil_types(sma_table *t, const uint8_t *b, sma_error *err) {
  uint32_t i;
  for (i = 0; i < t->coil_type_count; i++) {
    const uint32_t o = SMA_TABLE_HEADER_SIZE + SMA_TABLE_COIL_TYPE_SIZE * i;
    sma_coil_type *ct = &t->coil_types[i];
    if (!name_ok(b + o, SMA_COIL_TYPE_NAME_LEN)) return fail_at(err, SMA_E_NAME, o);
    memcpy(ct->name, b + o, SMA_COIL_TYPE_NAME_LEN);
    ct->max_duty_pm = rd16(b, o + 8u);
    ct->cooldown_pm = rd16(b, o + 10u);
    ct->max_on_ticks = rd32(b, o + 12u);
    ct->cooldown_base_ticks = rd32(b, o + 16u);
    ct->budget_burst_ticks = rd32(b, o + 20u);
    ct->budget_sustain_pm = rd16(b, o + 24u);
    ct->heat_cool_q16 = rd16(b, o + 26u);
    ct->heat_gain_mk = rd32(b, o + 28u);
    ct->heat_limit_mk = rd32(b, o + 32u);
    ct->heat_resume_mk = rd32(b, o + 36u);
    if (ct->max_duty_pm < 1u || ct->max_duty_pm > 1000u) {
      return fail_at(err, SMA_E_COIL_LIMIT, o + 8u);
    }
    /* cooldown_pm (o+10) and cooldown_base_ticks (o+16) accept any value. */
    if (ct->max_on_ticks < 1u) return fail_at(err, SMA_E_COIL_LIMIT, o + 12u);
    if (ct->budget_burst_ticks < 1u || ct->budget_burst_ticks > 4000000u) {
      return fail_at(err, SMA_E_COIL_LIMIT, o + 20u);
    }
    if (ct->budget_sustain_pm < 1u || ct->budget_sustain_pm > 1000u) {
      return fail_at(err, SMA_E_COIL_LIMIT, o + 24u);
    }
    if (ct->heat_cool_q16 < 1u) return fail_at(err, SMA_E_COIL_LIMIT, o + 26u);
    if (ct->heat_gain_mk > 1000000000u) return fail_at(err, SMA_E_COIL_LIMIT, o + 28u);
    if (ct->heat_limit_mk < 1u || ct->heat_limit_mk > 1000000000u) {
      return fail_at(err, SMA_E_COIL_LIMIT, o + 32u);
    }
    if (ct->heat_resume_mk >= ct->heat_limit_mk) return fail_at(err, SMA_E_COIL_LIMIT, o + 36u);
  }
  return SMA_OK;
}

/* Index of the first record whose name equals an earlier record's, or -1 if all differ. */
static int32_t first_duplicate(const uint8_t *b, uint32_t base, uint32_t stride, uint32_t count,
                               uint32_t name_len) {
  uint32_t j, i;
  for (j = 1; j < count; j++) {
    for (i = 0; i < j; i++) {
      if (memcmp(b + base + stride * i, b + base + stride * j, name_len) == 0) return (int32_t)j;
    }
  }
  return -1;
}

static sma_err parse_channels(sma_table *t, const uint8_t *b, sma_error *err) {
  const uint32_t base = SMA_TABLE_HEADER_SIZE + SMA_TABLE_COIL_TYPE_SIZE * t->coil_type_count;
  uint32_t i;
  int32_t dup;
  t->channels_offset = base;
  for (i = 0; i < t->channel_count; i++) {
    const uint32_t o = base + SMA_TABLE_CHANNEL_SIZE * i;
    err->channel = (int32_t)i;
    if (!name_ok(b + o, SMA_CHANNEL_NAME_LEN)) return fail_at(err, SMA_E_NAME, o);
    t->channel_type[i] = b[o + 10u];
    if (t->channel_type[i] >= t->coil_type_count) {
      return fail_at(err, SMA_E_COIL_TYPE_REF, o + 10u);
    }
    if (b[o + 11u] != 0u) return fail_at(err, SMA_E_RESERVED, o + 11u);
  }
  dup = first_duplicate(b, base, SMA_TABLE_CHANNEL_SIZE, t->channel_count, SMA_CHANNEL_NAME_LEN);
  if (dup >= 0) {
    err->channel = dup;
    return fail_at(err, SMA_E_NAME, base + SMA_TABLE_CHANNEL_SIZE * (uint32_t)dup);
  }
  err->channel = -1;
  return SMA_OK;
}

static sma_err parse_patterns(sma_table *t, const uint8_t *b, sma_error *err) {
  const uint32_t base = SMA_TABLE_HEADER_SIZE + SMA_TABLE_COIL_TYPE_SIZE * t->coil_type_count +
                        SMA_TABLE_CHANNEL_SIZE * t->channel_count;
  uint32_t i;
  int32_t dup;
  t->patterns_offset = base;
  for (i = 0; i < t->pattern_count; i++) {
    const uint32_t o = base + SMA_TABLE_PATTERN_SIZE * i;
    sma_pattern *pt = &t->patterns[i];
    err->pattern = (int32_t)i;
    if (!name_ok(b + o, SMA_PATTERN_NAME_LEN)) return fail_at(err, SMA_E_NAME, o);
    pt->first_step = rd16(b, o + 16u);
    pt->step_count = rd16(b, o + 18u);
    pt->repeat = rd16(b, o + 20u);
    pt->end_action = b[o + 22u];
    if (pt->step_count < 1u || (uint32_t)pt->first_step + pt->step_count > t->step_count) {
      return fail_at(err, SMA_E_PATTERN_RANGE, o + 16u);
    }
    if (pt->end_action != 0u) return fail_at(err, SMA_E_END_ACTION, o + 22u);
    if (b[o + 23u] != 0u) return fail_at(err, SMA_E_RESERVED, o + 23u);
  }
  dup = first_duplicate(b, base, SMA_TABLE_PATTERN_SIZE, t->pattern_count, SMA_PATTERN_NAME_LEN);
  if (dup >= 0) {
    err->pattern = dup;
    return fail_at(err, SMA_E_NAME, base + SMA_TABLE_PATTERN_SIZE * (uint32_t)dup);
  }
  err->pattern = -1;
  return SMA_OK;
}

/* Steps (spec 2.5): duration, each duty in channel order, then the channels-on count. */
static sma_err parse_steps(const sma_table *t, const uint8_t *b, sma_error *err) {
  const uint32_t p = t->pwm_period_ticks;
  uint32_t s, c;
  for (s = 0; s < t->step_count; s++) {
    const uint32_t o = t->steps_offset + t->step_size * s;
    const uint32_t dur = rd32(b, o);
    uint32_t on = 0;
    err->step = (int32_t)s;
    if (dur == 0u || dur % p != 0u) return fail_at(err, SMA_E_STEP_DURATION, o);
    for (c = 0; c < t->channel_count; c++) {
      const uint32_t d = rd16(b, o + 4u + 2u * c);
      err->channel = (int32_t)c;
      if (d > t->coil_types[t->channel_type[c]].max_duty_pm) {
        return fail_at(err, SMA_E_DUTY, o + 4u + 2u * c);
      }
      if (d > 0u) {
        if (p * d / 1000u < 1u) return fail_at(err, SMA_E_DUTY_TOO_SMALL, o + 4u + 2u * c);
        on++;
      }
    }
    err->channel = -1;
    if (on > t->max_channels_on) return fail_at(err, SMA_E_CHANNELS_ON, o);
  }
  err->step = -1;
  return SMA_OK;
}

sma_err sma_table_parse(sma_table *t, const uint8_t *bytes, uint32_t len, sma_error *err) {
  sma_error local;
  sma_err e;
  if (err == NULL) err = &local;
  err_clear(err);
  memset(t, 0, sizeof *t);
  if (bytes == NULL) return fail_at(err, SMA_E_TRUNCATED, 0);
  e = parse_header(t, bytes, len, err);
  if (e == SMA_OK) e = parse_coil_types(t, bytes, err);
  if (e == SMA_OK) e = parse_channels(t, bytes, err);
  if (e == SMA_OK) e = parse_patterns(t, bytes, err);
  if (e == SMA_OK) e = parse_steps(t, bytes, err);
  return e;
}

/* True if the guard state of every channel equals the snapshot (all five fields, spec 4.3). */
static int state_equal(const sma_limits_state *a, const sma_limits_state *b, uint32_t n) {
  uint32_t c;
  for (c = 0; c < n; c++) {
    const sma_chan_state *x = &a->ch[c];
    const sma_chan_state *y = &b->ch[c];
    if (x->on_run != y->on_run || x->off_run != y->off_run || x->need_cool != y->need_cool ||
        x->level != y->level || x->heat != y->heat) {
      return 0;
    }
  }
  return 1;
}

/*
 * Spec 4.3: play pattern `pi` from rest with back-to-back restarts, check every period with the
 * same state machine as the guard, and accept once two consecutive step-0 snapshots are equal.
 */
static sma_err run_check(const sma_table *t, uint8_t pi, sma_error *err, sma_poll_fn poll,
                         void *poll_ctx) {
  const sma_pattern *pat = &t->patterns[pi];
  sma_limits_state st;
  sma_limits_state snap;
  sma_player pl;
  uint16_t duty[SMA_MAX_CHANNELS];
  int have_snap = 0;
  uint32_t k;

  sma_limits_reset(&st, t);
  sma_player_init(&pl, t);
  (void)sma_player_start(&pl, pi);
  for (k = 0;; k++) {
    uint16_t step;
    uint16_t rep;
    bool entered0 = false;
    sma_limits_verdict v;
    if (!pl.running) (void)sma_player_start(&pl, pi); /* back-to-back run, no gap period */
    step = pl.step;
    rep = pl.rep;
    (void)sma_player_next_period(&pl, duty, &entered0);
    /* Snapshots: every repetition when repeat = 0, every (re)start of the run otherwise. */
    if (entered0 && (pat->repeat == 0u || rep == 0u)) {
      if (have_snap && state_equal(&st, &snap, t->channel_count)) return SMA_OK;
      snap = st;
      have_snap = 1;
    }
    if (poll != NULL && k % SMA_VALIDATE_POLL_PERIODS == SMA_VALIDATE_POLL_PERIODS - 1u) {
      poll(poll_ctx);
    }
    if (k >= SMA_CHECK_MAX_PERIODS) {
      err->code = SMA_E_NOT_STEADY;
      err->pattern = pi;
      err->step = step;
      err->period = (int32_t)k;
      return SMA_E_NOT_STEADY;
    }
    v = sma_limits_check(&st, t, duty);
    if (v.code != SMA_OK) {
      err->code = v.code;
      err->pattern = pi;
      err->step = step;
      err->channel = v.channel;
      err->period = (int32_t)k;
      return v.code;
    }
    sma_limits_advance(&st, t, duty);
  }
}

sma_err sma_table_validate_poll(sma_table *t, const uint8_t *bytes, uint32_t len, sma_error *err,
                                sma_poll_fn poll, void *poll_ctx) {
  sma_error local;
  sma_err e;
  uint8_t p;
  if (err == NULL) err = &local;
  e = sma_table_parse(t, bytes, len, err);
  for (p = 0; e == SMA_OK && p < t->pattern_count; p++) e = run_check(t, p, err, poll, poll_ctx);
  return e;
}

sma_err sma_table_validate(sma_table *t, const uint8_t *bytes, uint32_t len, sma_error *err) {
  return sma_table_validate_poll(t, bytes, len, err, NULL, NULL);
}

const char *sma_channel_name(const sma_table *t, uint8_t channel) {
  return (const char *)(t->bytes + t->channels_offset + SMA_TABLE_CHANNEL_SIZE * channel);
}

const char *sma_pattern_name(const sma_table *t, uint8_t pattern) {
  return (const char *)(t->bytes + t->patterns_offset + SMA_TABLE_PATTERN_SIZE * pattern);
}

uint32_t sma_step_duration(const sma_table *t, uint16_t step) {
  if (step >= t->step_count) return 0;
  return rd32(t->bytes, t->steps_offset + t->step_size * step);
}

uint16_t sma_step_duty(const sma_table *t, uint16_t step, uint8_t channel) {
  if (step >= t->step_count || channel >= t->channel_count) return 0;
  return rd16(t->bytes, t->steps_offset + t->step_size * step + 4u + 2u * (uint32_t)channel);
}

const char *sma_err_name(sma_err code) {
  static const char *const names[SMA_E__COUNT] = {
      "OK",
      "E_TRUNCATED",
      "E_MAGIC",
      "E_VERSION",
      "E_HEADER_SIZE",
      "E_LENGTH",
      "E_CRC",
      "E_TICK",
      "E_PWM_PERIOD",
      "E_CHANNEL_COUNT",
      "E_COIL_TYPE_COUNT",
      "E_PATTERN_COUNT",
      "E_MAX_CHANNELS_ON",
      "E_NAME",
      "E_COIL_LIMIT",
      "E_COIL_TYPE_REF",
      "E_PATTERN_RANGE",
      "E_END_ACTION",
      "E_STEP_DURATION",
      "E_DUTY",
      "E_DUTY_TOO_SMALL",
      "E_CHANNELS_ON",
      "E_COOLDOWN",
      "E_ON_TIME",
      "E_BUDGET",
      "E_THERMAL",
      "E_STEP_COUNT",
      "E_NOT_STEADY",
      "E_RESERVED",
  };
  if ((unsigned)code >= (unsigned)SMA_E__COUNT) return "E_UNKNOWN";
  return names[code];
}

/* snprintf-like output without libc: writes what fits, always counts the full length. */
typedef struct {
  char *buf;
  size_t cap;
  size_t len;
} text_out;

static void out_char(text_out *o, char c) {
  if (o->cap > 0u && o->len < o->cap - 1u) o->buf[o->len] = c;
  o->len++;
}

static void out_str(text_out *o, const char *s) {
  while (*s != '\0') out_char(o, *s++);
}

/* A name field: characters up to the first NUL or the field's end. */
static void out_name(text_out *o, const char *s, size_t n) {
  size_t i;
  for (i = 0; i < n && s[i] != '\0'; i++) out_char(o, s[i]);
}

static void out_u32(text_out *o, uint32_t v) {
  char tmp[10];
  int n = 0;
  do {
    tmp[n++] = (char)('0' + (int)(v % 10u));
    v /= 10u;
  } while (v != 0u);
  while (n > 0) out_char(o, tmp[--n]);
}

static void out_hex8(text_out *o, uint32_t v) {
  int shift;
  for (shift = 28; shift >= 0; shift -= 4) out_char(o, "0123456789ABCDEF"[(v >> shift) & 0xFu]);
}

static void out_field(text_out *o, const char *key, uint32_t v) {
  out_char(o, ' ');
  out_str(o, key);
  out_char(o, '=');
  out_u32(o, v);
}

size_t sma_table_dump(const sma_table *t, char *buf, size_t cap) {
  text_out o;
  uint32_t i, c;
  o.buf = buf;
  o.cap = cap;
  o.len = 0;
  out_str(&o, "table v1 crc=0x");
  out_hex8(&o, t->crc);
  out_field(&o, "length", t->length);
  out_field(&o, "tick_us", t->tick_us);
  out_field(&o, "pwm_period", t->pwm_period_ticks);
  out_field(&o, "channels", t->channel_count);
  out_field(&o, "max_on", t->max_channels_on);
  out_char(&o, '\n');
  for (i = 0; i < t->coil_type_count; i++) {
    const sma_coil_type *ct = &t->coil_types[i];
    out_str(&o, "type ");
    out_u32(&o, i);
    out_char(&o, ' ');
    out_name(&o, ct->name, SMA_COIL_TYPE_NAME_LEN);
    out_field(&o, "max_duty", ct->max_duty_pm);
    out_field(&o, "max_on", ct->max_on_ticks);
    out_field(&o, "cool_base", ct->cooldown_base_ticks);
    out_field(&o, "cool_pm", ct->cooldown_pm);
    out_field(&o, "burst", ct->budget_burst_ticks);
    out_field(&o, "sustain", ct->budget_sustain_pm);
    out_field(&o, "cool_q16", ct->heat_cool_q16);
    out_field(&o, "gain", ct->heat_gain_mk);
    out_field(&o, "limit", ct->heat_limit_mk);
    out_field(&o, "resume", ct->heat_resume_mk);
    out_char(&o, '\n');
  }
  for (i = 0; i < t->channel_count; i++) {
    out_str(&o, "channel ");
    out_u32(&o, i);
    out_char(&o, ' ');
    out_name(&o, sma_channel_name(t, (uint8_t)i), SMA_CHANNEL_NAME_LEN);
    out_field(&o, "type", t->channel_type[i]);
    out_char(&o, '\n');
  }
  for (i = 0; i < t->pattern_count; i++) {
    const sma_pattern *pt = &t->patterns[i];
    out_str(&o, "pattern ");
    out_u32(&o, i);
    out_char(&o, ' ');
    out_name(&o, sma_pattern_name(t, (uint8_t)i), SMA_PATTERN_NAME_LEN);
    out_field(&o, "steps", pt->first_step);
    out_char(&o, '+');
    out_u32(&o, pt->step_count);
    out_field(&o, "repeat", pt->repeat);
    if (pt->end_action == 0u) {
      out_str(&o, " end=off");
    } else {
      out_field(&o, "end", pt->end_action);
    }
    out_char(&o, '\n');
  }
  for (i = 0; i < t->step_count; i++) {
    out_str(&o, "step ");
    out_u32(&o, i);
    out_field(&o, "duration", sma_step_duration(t, (uint16_t)i));
    out_str(&o, " duty=");
    for (c = 0; c < t->channel_count; c++) {
      if (c > 0u) out_char(&o, ',');
      out_u32(&o, sma_step_duty(t, (uint16_t)i, (uint8_t)c));
    }
    out_char(&o, '\n');
  }
  if (cap > 0u) buf[o.len < cap ? o.len : cap - 1u] = '\0';
  return o.len;
}
