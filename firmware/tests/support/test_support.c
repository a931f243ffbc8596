/* Host-only helpers for the core's cmocka tests: files, golden-vector dirs, a table builder. */
#include "test_support.h"

#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

uint8_t *ts_read_file(const char *path, size_t *len) {
  FILE *f = fopen(path, "rb");
  uint8_t *buf;
  long n;
  if (f == NULL) return NULL;
  if (fseek(f, 0, SEEK_END) != 0 || (n = ftell(f)) < 0 || fseek(f, 0, SEEK_SET) != 0) {
    fclose(f);
    return NULL;
  }
  buf = malloc((size_t)n + 1u);
  if (buf == NULL || fread(buf, 1, (size_t)n, f) != (size_t)n) {
    free(buf);
    fclose(f);
    return NULL;
  }
  fclose(f);
  buf[n] = 0;
  if (len != NULL) *len = (size_t)n;
  return buf;
}

/* Only stdio and dirent, so the same helpers run on the target with its stand-in libc. */
int ts_file_exists(const char *path) {
  FILE *f = fopen(path, "rb");
  if (f == NULL) return 0;
  fclose(f);
  return 1;
}

static int is_dir(const char *path) {
  DIR *d = opendir(path);
  if (d == NULL) return 0;
  closedir(d);
  return 1;
}

static int cmp_names(const void *a, const void *b) { return strcmp((const char *)a, b); }

int ts_list_subdirs(const char *dir, char (*names)[TS_NAME_MAX], int cap) {
  DIR *d = opendir(dir);
  struct dirent *e;
  int n = 0, i, kept = 0;
  if (d == NULL) return -1;
  while ((e = readdir(d)) != NULL && n < cap) {
    const size_t len = strlen(e->d_name);
    if (e->d_name[0] == '.' || len >= TS_NAME_MAX) continue;
    memcpy(names[n], e->d_name, len + 1u);
    n++;
  }
  closedir(d);
  /* Only now test each entry: a minimal opendir() may allow one open directory at a time. */
  for (i = 0; i < n; i++) {
    char path[TS_PATH_MAX];
    snprintf(path, sizeof path, "%s/%s", dir, names[i]);
    if (!is_dir(path)) continue;
    if (kept != i) memcpy(names[kept], names[i], TS_NAME_MAX);
    kept++;
  }
  qsort(names, (size_t)kept, sizeof names[0], cmp_names);
  return kept;
}

sma_err ts_err_from_name(const char *name) {
  int i;
  for (i = 0; i < (int)SMA_E__COUNT; i++) {
    if (strcmp(sma_err_name((sma_err)i), name) == 0) return (sma_err)i;
  }
  return SMA_E__COUNT;
}

/* One `key=N` or `key=-` token at *p; advances *p past it. */
static int parse_field(const char **p, const char *key, int32_t *out) {
  const size_t kl = strlen(key);
  const char *s = *p;
  while (*s == ' ') s++;
  if (strncmp(s, key, kl) != 0 || s[kl] != '=') return -1;
  s += kl + 1u;
  if (*s == '-') {
    *out = -1;
    s++;
  } else {
    long v = 0;
    if (*s < '0' || *s > '9') return -1;
    while (*s >= '0' && *s <= '9') {
      v = v * 10 + (*s - '0');
      if (v > 0x7FFFFFFFL) return -1;
      s++;
    }
    *out = (int32_t)v;
  }
  if (*s != ' ' && *s != '\n' && *s != '\r' && *s != '\0') return -1;
  *p = s;
  return 0;
}

int ts_parse_error_text(const char *text, sma_error *out) {
  char code[32];
  size_t n = 0;
  const char *p = text;
  if (strncmp(text, "SOURCE", 6) == 0) return 1;
  while (*p != ' ' && *p != '\0' && *p != '\n' && n + 1u < sizeof code) code[n++] = *p++;
  code[n] = '\0';
  out->code = ts_err_from_name(code);
  if (out->code == SMA_E__COUNT) return -1;
  if (parse_field(&p, "offset", &out->offset) || parse_field(&p, "pattern", &out->pattern) ||
      parse_field(&p, "step", &out->step) || parse_field(&p, "channel", &out->channel) ||
      parse_field(&p, "period", &out->period)) {
    return -1;
  }
  return 0;
}

static void fmt_num(char *buf, size_t cap, int32_t v) {
  if (v < 0) {
    snprintf(buf, cap, "-");
  } else {
    snprintf(buf, cap, "%ld", (long)v);
  }
}

void ts_format_error(const sma_error *e, char *buf, size_t cap) {
  char o[16], pa[16], st[16], ch[16], pe[16];
  fmt_num(o, sizeof o, e->offset);
  fmt_num(pa, sizeof pa, e->pattern);
  fmt_num(st, sizeof st, e->step);
  fmt_num(ch, sizeof ch, e->channel);
  fmt_num(pe, sizeof pe, e->period);
  snprintf(buf, cap, "%s offset=%s pattern=%s step=%s channel=%s period=%s", sma_err_name(e->code),
           o, pa, st, ch, pe);
}

void ts_spec_init(ts_spec *s, uint16_t pwm_period, uint8_t channels, uint16_t steps) {
  unsigned i;
  memset(s, 0, sizeof *s);
  s->tick_us = 100;
  s->pwm_period = pwm_period;
  s->channel_count = channels;
  s->coil_type_count = 1;
  s->pattern_count = 1;
  s->max_channels_on = channels;
  s->step_count = steps;
  memcpy(s->types[0].name, "T0", 2);
  s->types[0].max_duty_pm = 1000;
  s->types[0].cooldown_pm = 0;
  s->types[0].max_on_ticks = 0xFFFFFFFFu;
  s->types[0].cooldown_base_ticks = 0;
  s->types[0].budget_burst_ticks = 4000000u;
  s->types[0].budget_sustain_pm = 1000;
  s->types[0].heat_cool_q16 = 65535;
  s->types[0].heat_gain_mk = 0;
  s->types[0].heat_limit_mk = 1000000000u;
  s->types[0].heat_resume_mk = 0;
  for (i = 0; i < channels && i < SMA_MAX_CHANNELS; i++) {
    snprintf(s->channel_name[i], SMA_CHANNEL_NAME_LEN, "C%u", i);
  }
  memcpy(s->patterns[0].name, "P0", 2);
  s->patterns[0].first_step = 0;
  s->patterns[0].step_count = steps;
  s->patterns[0].repeat = 0;
  for (i = 0; i < steps && i < SMA_MAX_STEPS; i++) s->duration[i] = pwm_period;
}

void ts_put16(uint8_t *b, uint32_t off, uint16_t v) {
  b[off] = (uint8_t)v;
  b[off + 1] = (uint8_t)(v >> 8);
}

void ts_put32(uint8_t *b, uint32_t off, uint32_t v) {
  ts_put16(b, off, (uint16_t)v);
  ts_put16(b, off + 2, (uint16_t)(v >> 16));
}

void ts_fix_crc(uint8_t *b, uint32_t len) { ts_put32(b, len - 4, sma_crc32(0, b, len - 4)); }

uint32_t ts_off_type(const ts_spec *s, uint32_t i) {
  (void)s;
  return 32u + 40u * i;
}

uint32_t ts_off_channel(const ts_spec *s, uint32_t i) {
  return ts_off_type(s, s->coil_type_count) + 12u * i;
}

uint32_t ts_off_pattern(const ts_spec *s, uint32_t i) {
  return ts_off_channel(s, s->channel_count) + 24u * i;
}

uint32_t ts_off_step(const ts_spec *s, uint32_t i) {
  return ts_off_pattern(s, s->pattern_count) + (4u + 2u * s->channel_count) * i;
}

uint32_t ts_build(const ts_spec *s, uint8_t *out) {
  const uint32_t len = ts_off_step(s, s->step_count) + 4u;
  unsigned i, c;
  memset(out, 0, len);
  memcpy(out, "SMAT", 4);
  ts_put16(out, 4, 1);
  ts_put16(out, 6, 32);
  ts_put32(out, 8, len);
  ts_put16(out, 12, s->tick_us);
  ts_put16(out, 14, s->pwm_period);
  out[16] = s->channel_count;
  out[17] = s->coil_type_count;
  out[18] = s->pattern_count;
  out[19] = s->max_channels_on;
  ts_put16(out, 20, s->step_count);
  for (i = 0; i < s->coil_type_count; i++) {
    const sma_coil_type *t = &s->types[i];
    const uint32_t o = ts_off_type(s, i);
    memcpy(out + o, t->name, 8);
    ts_put16(out, o + 8, t->max_duty_pm);
    ts_put16(out, o + 10, t->cooldown_pm);
    ts_put32(out, o + 12, t->max_on_ticks);
    ts_put32(out, o + 16, t->cooldown_base_ticks);
    ts_put32(out, o + 20, t->budget_burst_ticks);
    ts_put16(out, o + 24, t->budget_sustain_pm);
    ts_put16(out, o + 26, t->heat_cool_q16);
    ts_put32(out, o + 28, t->heat_gain_mk);
    ts_put32(out, o + 32, t->heat_limit_mk);
    ts_put32(out, o + 36, t->heat_resume_mk);
  }
  for (i = 0; i < s->channel_count; i++) {
    const uint32_t o = ts_off_channel(s, i);
    memcpy(out + o, s->channel_name[i], 10);
    out[o + 10] = s->channel_type[i];
  }
  for (i = 0; i < s->pattern_count; i++) {
    const ts_pattern *p = &s->patterns[i];
    const uint32_t o = ts_off_pattern(s, i);
    memcpy(out + o, p->name, 16);
    ts_put16(out, o + 16, p->first_step);
    ts_put16(out, o + 18, p->step_count);
    ts_put16(out, o + 20, p->repeat);
    out[o + 22] = p->end_action;
  }
  for (i = 0; i < s->step_count; i++) {
    const uint32_t o = ts_off_step(s, i);
    ts_put32(out, o, s->duration[i]);
    for (c = 0; c < s->channel_count; c++) ts_put16(out, o + 4 + 2 * c, s->duty[i][c]);
  }
  ts_fix_crc(out, len);
  return len;
}

uint32_t ts_rand(uint32_t *state) {
  uint32_t x = *state;
  x ^= x << 13;
  x ^= x >> 17;
  x ^= x << 5;
  *state = x;
  return x;
}
