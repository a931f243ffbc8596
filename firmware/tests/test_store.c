/* Store: two slots, newest valid wins, and a power cut at any byte of an upload loses nothing. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#ifndef SMA_TARGET_TEST
#include <stdlib.h> /* getenv */
#endif
#include <cmocka.h>

#include "fake_hal.h"
#include "sma/proto.h"
#include "sma/store.h"
#include "test_support.h"

static ts_spec spec;
static uint8_t tab_a[SMA_TABLE_MAX_BYTES], tab_b[SMA_TABLE_MAX_BYTES], tab_c[SMA_TABLE_MAX_BYTES];
static uint32_t len_a, len_b, len_c;
static sma_store st;
static sma_table tv;
static uint8_t snapshot[2][FAKE_SLOT_SIZE];

/*
 * Valid tables that differ; 9-channel lengths are not multiples of 4 (odd step size). The
 * last step is all off: a channel on forever never reaches a steady state (E_NOT_STEADY).
 */
static uint32_t make_table(uint8_t *out, uint16_t duty, uint16_t steps, uint8_t channels) {
  uint16_t s;
  ts_spec_init(&spec, 100, channels, steps);
  for (s = 0; s + 1u < steps; s++) spec.duty[s][s % channels] = duty;
  return ts_build(&spec, out);
}

static int setup(void **state) {
  (void)state;
  fake_hal_reset(true);
  len_a = make_table(tab_a, 500, 3, 9);
  len_b = make_table(tab_b, 700, 5, 9);
  len_c = make_table(tab_c, 300, 2, 9);
  return 0;
}

static uint32_t crc_of(const uint8_t *t, uint32_t len) { return sma_get32(t + len - 4); }

/* A whole upload through the store API in blocks of `block` bytes; returns the status. */
static uint8_t upload(const uint8_t *t, uint32_t len, uint32_t block, uint8_t channels,
                      sma_error *err) {
  uint8_t slot;
  uint32_t off = 0, next = 0;
  uint8_t s = sma_store_begin(&st, len, crc_of(t, len), &slot);
  while (s == SMA_S_OK && off < len) {
    const uint32_t k = len - off < block ? len - off : block;
    s = sma_store_block(&st, off, t + off, k, &next);
    off = next;
  }
  if (s != SMA_S_OK) return s;
  return sma_store_end(&st, &tv, channels, 100, err);
}

static uint8_t boot(void) { return sma_store_boot(&st, &tv, 9, 100); }

static void empty_flash_boots_without_a_table(void **state) {
  (void)state;
  assert_int_equal(boot(), SMA_STORE_NONE);
  assert_int_equal(st.slot[0].valid, 0);
  assert_int_equal(st.slot[1].valid, 0);
}

static void an_upload_commits_and_boot_finds_it(void **state) {
  sma_error err;
  (void)state;
  boot();
  assert_int_equal(upload(tab_a, len_a, 37, 9, &err), SMA_S_OK);
  assert_int_equal(st.active, 0);
  assert_int_equal(tv.crc, crc_of(tab_a, len_a));
  assert_int_equal(boot(), 0);
  assert_int_equal(tv.crc, crc_of(tab_a, len_a));
  assert_int_equal(st.slot[0].sequence, 1);
  assert_int_equal(st.slot[0].length, len_a);
}

static void boot_picks_the_newest_valid_slot(void **state) {
  sma_error err;
  (void)state;
  boot();
  assert_int_equal(upload(tab_a, len_a, 256, 9, &err), SMA_S_OK);
  assert_int_equal(upload(tab_b, len_b, 256, 9, &err), SMA_S_OK);
  assert_int_equal(boot(), 1);
  assert_int_equal(tv.crc, crc_of(tab_b, len_b));
  /* The third upload replaces the older slot 0, never the active slot 1. */
  assert_int_equal(upload(tab_c, len_c, 256, 9, &err), SMA_S_OK);
  assert_int_equal(st.active, 0);
  assert_int_equal(boot(), 0);
  assert_int_equal(st.slot[0].sequence, 3);
  assert_int_equal(st.slot[1].sequence, 2);
  assert_int_equal(tv.crc, crc_of(tab_c, len_c));
}

static void a_rotten_newest_slot_falls_back_to_the_older(void **state) {
  sma_error err;
  (void)state;
  boot();
  assert_int_equal(upload(tab_a, len_a, 256, 9, &err), SMA_S_OK);
  assert_int_equal(upload(tab_b, len_b, 256, 9, &err), SMA_S_OK);
  fake_flash[1][SMA_STORE_HDR + 40] ^= 0x04; /* one bit of table B flips */
  assert_int_equal(boot(), 0);
  assert_int_equal(tv.crc, crc_of(tab_a, len_a));
  assert_int_equal(st.slot[1].valid, 0);
}

/*
 * Every byte on the host. On the M4 in QEMU (SMA_TARGET_TEST) every 61st byte of the erase
 * and every byte after it: a cut while erasing cannot create a valid slot either way, and each
 * cut costs a 32 KB restore there.
 */
static uint32_t cut_step(uint32_t k) {
#ifdef SMA_TARGET_TEST
  return k + 64u < FAKE_SLOT_SIZE ? 61u : 1u;
#else
  (void)k;
  return 1u;
#endif
}

/* Cut points tried and survived per test, printed and (host, SMA_STORE_CUTS_OUT=FILE) written
 * as JSON for bench/reliability.py: a point counts as survived once every check after it passed,
 * so a failing test leaves survived below tried. */
struct cut_count {
  const char *what;
  uint32_t ops, tried, survived;
};
static struct cut_count cut_counts[2];
static unsigned cut_runs;

/*
 * The power-cut property: with `active` holding a committed table, cut the power at byte k of
 * an upload of `next` for every k (erase, table, padding, header, marker), then boot: the
 * previous table must be active and intact, unless the upload completed (or the cut hit the
 * marker's very last byte and left it readable: then the complete new table).
 */
static void cut_at_every_byte(const uint8_t *next, uint32_t next_len, uint32_t keep_crc,
                              uint8_t keep_slot, const char *what) {
  sma_error err;
  uint32_t total, k;
  struct cut_count *cc = &cut_counts[cut_runs++ % 2u];
  memcpy(snapshot, fake_flash, sizeof snapshot);
  /* Count the byte operations of an uninterrupted upload. */
  boot();
  fake_flash_ops = 0;
  assert_int_equal(upload(next, next_len, 64, 9, &err), SMA_S_OK);
  total = fake_flash_ops;
  assert_true(total > FAKE_SLOT_SIZE + next_len);
  cc->what = what;
  cc->ops = total;
  cc->tried = cc->survived = 0;
  for (k = 0; k <= total; k += cut_step(k)) {
    cc->tried++;
    memcpy(fake_flash, snapshot, sizeof snapshot);
    fake_flash_power_on();
    boot();
    fake_flash_budget = (long)k;
    (void)upload(next, next_len, 64, 9, &err);
    fake_flash_power_on(); /* power returns: reset */
    if (k + 1u < total) {
      if (boot() != keep_slot || tv.crc != keep_crc) {
        fail_msg("cut at byte %u of %u: active slot %u crc %08X", (unsigned)k, (unsigned)total,
                 (unsigned)st.active, (unsigned)tv.crc);
      }
    } else if (k + 1u == total) {
      /* The marker's last byte is undefined: if it happens to read right, everything before it
       * is written and verified, so the new table is complete. Either table, never neither. */
      assert_int_not_equal(boot(), SMA_STORE_NONE);
      assert_true(tv.crc == keep_crc || tv.crc == crc_of(next, next_len));
    } else {
      assert_int_not_equal(boot(), keep_slot);
      assert_int_equal(tv.crc, crc_of(next, next_len));
    }
    cc->survived++;
  }
  print_message(
      "store power cuts, %s: %u cut points tried over %u byte operations (%s), %u "
      "survived\n",
      what, (unsigned)cc->tried, (unsigned)cc->ops,
      cut_step(0) == 1u ? "before each and after the last" : "every 61st of the erase, then each",
      (unsigned)cc->survived);
}

static void power_cut_at_every_byte_keeps_the_only_table(void **state) {
  sma_error err;
  (void)state;
  boot();
  assert_int_equal(upload(tab_a, len_a, 256, 9, &err), SMA_S_OK);
  cut_at_every_byte(tab_b, len_b, crc_of(tab_a, len_a), 0, "one table stored");
}

static void power_cut_at_every_byte_with_two_tables_keeps_the_newest(void **state) {
  sma_error err;
  (void)state;
  boot();
  assert_int_equal(upload(tab_a, len_a, 256, 9, &err), SMA_S_OK);
  assert_int_equal(upload(tab_b, len_b, 256, 9, &err), SMA_S_OK);
  /* Slot 0 (older, A) is overwritten by C; B in slot 1 must survive every cut. */
  cut_at_every_byte(tab_c, len_c, crc_of(tab_b, len_b), 1, "two tables stored");
}

static void a_table_for_another_channel_count_is_refused(void **state) {
  sma_error err;
  uint8_t t22[SMA_TABLE_MAX_BYTES];
  const uint32_t l22 = make_table(t22, 500, 2, 22);
  (void)state;
  boot();
  assert_int_equal(upload(tab_a, len_a, 256, 9, &err), SMA_S_OK);
  assert_int_equal(upload(t22, l22, 256, 9, &err), SMA_S_BOARD_CHANNELS);
  assert_int_equal(st.active, 0);
  assert_int_equal(tv.crc, crc_of(tab_a, len_a)); /* the view is the old table again */
  assert_int_equal(boot(), 0);
}

static void an_invalid_table_is_refused_with_its_location(void **state) {
  sma_error err;
  uint8_t bad[SMA_TABLE_MAX_BYTES];
  uint32_t len;
  (void)state;
  ts_spec_init(&spec, 100, 9, 2);
  spec.types[0].max_duty_pm = 400;
  spec.duty[1][3] = 600; /* above max duty: E_DUTY at step 1 channel 3 */
  len = ts_build(&spec, bad);
  boot();
  assert_int_equal(upload(tab_a, len_a, 256, 9, &err), SMA_S_OK);
  assert_int_equal(upload(bad, len, 256, 9, &err), SMA_E_DUTY);
  assert_int_equal(err.step, 1);
  assert_int_equal(err.channel, 3);
  assert_int_equal(st.active, 0);
  assert_int_equal(boot(), 0);
}

static void a_crc_other_than_announced_is_refused(void **state) {
  uint8_t slot;
  uint32_t next;
  sma_error err;
  (void)state;
  boot();
  assert_int_equal(sma_store_begin(&st, len_a, crc_of(tab_a, len_a) ^ 1u, &slot), SMA_S_OK);
  assert_int_equal(sma_store_block(&st, 0, tab_a, len_a, &next), SMA_S_OK);
  assert_int_equal(sma_store_end(&st, &tv, 9, 100, &err), SMA_S_UPLOAD_CRC);
  assert_int_equal(boot(), SMA_STORE_NONE);
}

static void blocks_must_be_sequential_and_complete(void **state) {
  uint8_t slot;
  uint32_t next = 0;
  sma_error err;
  (void)state;
  boot();
  assert_int_equal(sma_store_block(&st, 0, tab_a, 10, &next), SMA_S_STATE);
  assert_int_equal(sma_store_begin(&st, len_a, crc_of(tab_a, len_a), &slot), SMA_S_OK);
  assert_int_equal(sma_store_block(&st, 0, tab_a, 10, &next), SMA_S_OK);
  assert_int_equal(next, 10);
  assert_int_equal(sma_store_block(&st, 20, tab_a + 20, 10, &next), SMA_S_RANGE);
  assert_int_equal(next, 10); /* tells the host where to resume */
  assert_int_equal(sma_store_block(&st, 0, tab_a, 10, &next), SMA_S_RANGE);
  assert_int_equal(sma_store_block(&st, 10, tab_a + 10, len_a, &next), SMA_S_RANGE);
  assert_int_equal(sma_store_end(&st, &tv, 9, 100, &err), SMA_S_UPLOAD_SIZE);
  assert_int_equal(err.offset, 10);
  assert_int_equal(sma_store_begin(&st, 10, 0, &slot), SMA_S_RANGE);
  assert_int_equal(sma_store_begin(&st, SMA_TABLE_MAX_BYTES + 1u, 0, &slot), SMA_S_RANGE);
}

#ifndef SMA_TARGET_TEST
/* SMA_STORE_CUTS_OUT=FILE: the cut counts as JSON (bench/reliability.py prints them). */
static void write_cut_counts(int failed) {
  const char *path = getenv("SMA_STORE_CUTS_OUT");
  unsigned i, tried = 0, survived = 0;
  FILE *f;
  if (path == NULL || *path == '\0') return;
  f = fopen(path, "w");
  if (f == NULL) {
    fprintf(stderr, "test_store: cannot write %s\n", path);
    return;
  }
  fprintf(f,
          "{\n \"what\": \"firmware/tests/test_store.c: a power cut at every flash byte "
          "operation of an upload, then a boot\",\n \"failed_tests\": %d,\n \"runs\": [",
          failed);
  for (i = 0; i < cut_runs && i < 2u; i++) {
    const struct cut_count *c = &cut_counts[i];
    fprintf(f, "%s\n  {\"what\": \"%s\", \"byte_operations\": %u, \"tried\": %u, \"survived\": %u}",
            i ? "," : "", c->what, (unsigned)c->ops, (unsigned)c->tried, (unsigned)c->survived);
    tried += c->tried;
    survived += c->survived;
  }
  fprintf(f, "\n ],\n \"tried\": %u,\n \"survived\": %u\n}\n", tried, survived);
  fclose(f);
}
#endif

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test_setup(empty_flash_boots_without_a_table, setup),
      cmocka_unit_test_setup(an_upload_commits_and_boot_finds_it, setup),
      cmocka_unit_test_setup(boot_picks_the_newest_valid_slot, setup),
      cmocka_unit_test_setup(a_rotten_newest_slot_falls_back_to_the_older, setup),
      cmocka_unit_test_setup(power_cut_at_every_byte_keeps_the_only_table, setup),
      cmocka_unit_test_setup(power_cut_at_every_byte_with_two_tables_keeps_the_newest, setup),
      cmocka_unit_test_setup(a_table_for_another_channel_count_is_refused, setup),
      cmocka_unit_test_setup(an_invalid_table_is_refused_with_its_location, setup),
      cmocka_unit_test_setup(a_crc_other_than_announced_is_refused, setup),
      cmocka_unit_test_setup(blocks_must_be_sequential_and_complete, setup),
  };
  const int failed = cmocka_run_group_tests(tests, NULL, NULL);
#ifndef SMA_TARGET_TEST
  write_cut_counts(failed);
#endif
  return failed;
}
