/* Protocol: framing, CRC, duplicates, reordering, window overrun, unknown and bad frames. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <cmocka.h>

#include "fake_host.h"
#include "test_support.h"

static sma_fw fw;
static ts_spec spec;
static uint8_t table[SMA_TABLE_MAX_BYTES];
static uint32_t table_len;

static int setup(void **state) {
  (void)state;
  fake_hal_reset(true);
  host_reset();
  ts_spec_init(&spec, 100, 9, 40);
  {
    int s;
    for (s = 0; s < 39; s++) spec.duty[s][s % 9] = (uint16_t)(100 + s);
  }
  table_len = ts_build(&spec, table);
  return 0;
}

static void boot_connected(void) {
  const host_frame *f;
  sma_fw_init(&fw, sma_board_by_channels(9), HAL_RESET_POWER_ON);
  f = host_cmd(&fw, SMA_MSG_CONNECT, 9, NULL, 0);
  assert_non_null(f);
  assert_int_equal(f->type, SMA_MSG_CONNECT | SMA_MSG_REPLY);
  assert_int_equal(f->p[0], 0);
}

static void block_payload(uint8_t *p, uint32_t off, uint32_t n) {
  sma_put32(p, off);
  memcpy(p + 4, table + off, n);
}

static void begin_upload(uint8_t seq) {
  uint8_t p[8];
  const host_frame *f;
  sma_put32(p, table_len);
  sma_put32(p + 4, sma_get32(table + table_len - 4));
  f = host_cmd(&fw, SMA_MSG_UPLOAD_BEGIN, seq, p, 8);
  assert_non_null(f);
  assert_int_equal(f->p[0], 0);
}

static void cobs_round_trips_every_length_and_run(void **state) {
  static uint8_t in[700], enc[720], dec[720];
  uint32_t rnd = 7;
  size_t len, i;
  (void)state;
  for (len = 0; len < 700; len++) {
    for (i = 0; i < len; i++) {
      const uint32_t r = ts_rand(&rnd);
      /* mix of zeros, long non-zero runs (254/255 boundaries) and random bytes */
      in[i] = (uint8_t)((len % 3 == 0) ? (r % 7 == 0 ? 0 : r | 1u) : (i % 300 == 299 ? 0 : 0xA5));
    }
    {
      const size_t n = sma_cobs_encode(in, len, enc, sizeof enc);
      int d;
      assert_true(n > 0 && n <= SMA_COBS_MAX(len));
      for (i = 0; i + 1 < n; i++) assert_int_not_equal(enc[i], 0);
      assert_int_equal(enc[n - 1], 0);
      memcpy(dec, enc, n - 1);
      d = sma_cobs_decode(dec, n - 1);
      assert_int_equal(d, (int)len);
      assert_memory_equal(dec, in, len);
    }
  }
}

static void cobs_refuses_a_code_past_the_end(void **state) {
  uint8_t b[4] = {5, 1, 2, 3};
  uint8_t z[2] = {0, 1};
  (void)state;
  assert_int_equal(sma_cobs_decode(b, 4), -1);
  assert_int_equal(sma_cobs_decode(z, 2), -1);
}

static void a_corrupted_byte_is_a_crc_error_and_changes_nothing(void **state) {
  uint8_t w[64], p[8];
  size_t n;
  const host_frame *f;
  (void)state;
  boot_connected();
  sma_put32(p, table_len);
  sma_put32(p + 4, sma_get32(table + table_len - 4));
  n = host_wire(SMA_MSG_UPLOAD_BEGIN, 10, p, 8, w, sizeof w);
  w[5] ^= 0x10;
  fake_rx_push(w, n);
  sma_fw_poll(&fw);
  host_collect();
  f = host_last_reply();
  assert_int_equal(f->type, SMA_MSG_ERROR);
  assert_int_equal(f->p[0], SMA_S_FRAME_CRC);
  assert_int_equal(f->seq, 10); /* the seq the board expects next */
  assert_int_equal(fw.store.uploading, 0);
  begin_upload(10); /* the intact frame is applied */
  assert_int_equal(fw.store.uploading, 1);
}

static void truncated_and_oversized_frames_are_refused(void **state) {
  uint8_t w[SMA_WIRE_MAX_IN + 64], junk[400];
  size_t n;
  const host_frame *f;
  (void)state;
  boot_connected();
  n = host_wire(SMA_MSG_STATUS, 10, NULL, 0, w, sizeof w);
  w[n - 3] = 0; /* delimiter two bytes early: truncated */
  fake_rx_push(w, n - 2);
  sma_fw_poll(&fw);
  host_collect();
  f = host_last_reply();
  assert_int_equal(f->type, SMA_MSG_ERROR);
  assert_true(f->p[0] == SMA_S_FRAME_CRC || f->p[0] == SMA_S_FRAME_BAD);
  fake_rx_push((const uint8_t[]){3, 1, 1, 0}, 4); /* decodes to 3 bytes: too short */
  sma_fw_poll(&fw);
  host_collect();
  assert_int_equal(host_last_reply()->p[0], SMA_S_FRAME_BAD);
  memset(junk, 0x41, sizeof junk); /* longer than any frame */
  fake_rx_push(junk, sizeof junk);
  fake_rx_push((const uint8_t[]){0}, 1);
  sma_fw_poll(&fw);
  host_collect();
  assert_int_equal(host_last_reply()->p[0], SMA_S_FRAME_BAD);
  f = host_cmd(&fw, SMA_MSG_STATUS, 10, NULL, 0); /* and the link still works */
  assert_int_equal(f->type, SMA_MSG_STATUS | SMA_MSG_REPLY);
  assert_int_equal(f->p[0], 0);
}

static void a_duplicate_is_answered_again_but_not_applied_twice(void **state) {
  uint8_t p[4 + SMA_BLOCK_MAX];
  host_frame first;
  const host_frame *f;
  uint8_t run0 = 0;
  (void)state;
  boot_connected();
  begin_upload(10);
  block_payload(p, 0, 100);
  f = host_cmd(&fw, SMA_MSG_UPLOAD_BLOCK, 11, p, 104);
  first = *f;
  assert_int_equal(sma_get32(first.p + 1), 100);
  /* the reply was "lost": the host sends the same frame again */
  f = host_cmd(&fw, SMA_MSG_UPLOAD_BLOCK, 11, p, 104);
  assert_int_equal(f->type, first.type);
  assert_int_equal(f->len, first.len);
  assert_memory_equal(f->p, first.p, first.len);
  assert_int_equal(fw.store.up_written, 100);
  /* run, stop, then a late duplicate of the run must not start it again */
  block_payload(p, 100, table_len - 100 > 256 ? 256 : table_len - 100);
  {
    uint32_t off = 100;
    uint8_t seq = 12;
    while (off < table_len) {
      const uint32_t k = table_len - off > 256 ? 256 : table_len - off;
      block_payload(p, off, k);
      f = host_cmd(&fw, SMA_MSG_UPLOAD_BLOCK, seq++, p, 4 + k);
      assert_int_equal(f->p[0], 0);
      off += k;
    }
    f = host_cmd(&fw, SMA_MSG_UPLOAD_END, seq++, NULL, 0);
    assert_int_equal(f->p[0], 0);
    f = host_cmd(&fw, SMA_MSG_RUN, seq, &run0, 1);
    assert_int_equal(f->p[0], 0);
    host_run_ticks(&fw, 5);
    assert_int_equal(sma_fw_state(&fw), SMA_STATE_RUNNING);
    f = host_cmd(&fw, SMA_MSG_STOP, (uint8_t)(seq + 1), NULL, 0);
    assert_int_equal(f->p[0], 0);
    f = host_cmd(&fw, SMA_MSG_RUN, seq, &run0, 1);
    assert_int_equal(f->type, SMA_MSG_RUN | SMA_MSG_REPLY);
    assert_int_equal(f->p[0], 0);
    host_run_ticks(&fw, 200);
    assert_int_equal(sma_fw_state(&fw), SMA_STATE_IDLE);
  }
}

static void reordered_frames_are_refused_until_the_expected_one_arrives(void **state) {
  uint8_t p0[4 + 64], p1[4 + 64];
  const host_frame *f;
  (void)state;
  boot_connected();
  begin_upload(10);
  block_payload(p0, 0, 64);
  block_payload(p1, 64, 64);
  f = host_cmd(&fw, SMA_MSG_UPLOAD_BLOCK, 12, p1, 68); /* 11 was overtaken */
  assert_int_equal(f->type, SMA_MSG_ERROR);
  assert_int_equal(f->p[0], SMA_S_SEQ);
  assert_int_equal(f->seq, 11);
  assert_int_equal(sma_get32(f->p + 1), 11);
  assert_int_equal(fw.store.up_written, 0);
  f = host_cmd(&fw, SMA_MSG_UPLOAD_BLOCK, 11, p0, 68);
  assert_int_equal(f->p[0], 0);
  f = host_cmd(&fw, SMA_MSG_UPLOAD_BLOCK, 12, p1, 68);
  assert_int_equal(f->p[0], 0);
  assert_int_equal(fw.store.up_written, 128);
  f = host_cmd(&fw, SMA_MSG_STATUS, 200, NULL, 0); /* far away: also out of order */
  assert_int_equal(f->p[0], SMA_S_SEQ);
}

/*
 * The window: the board advertises how many maximal frames its receive ring holds. A host
 * that sends more while the board is busy loses only the excess (counted), nothing is applied
 * twice or out of order, and go-back-N from the expected seq completes the upload.
 */
static void a_window_overrun_loses_only_the_excess_frames(void **state) {
  uint8_t p[4 + SMA_BLOCK_MAX];
  const host_frame *f;
  uint8_t seq = 11, i;
  uint32_t off;
  (void)state;
  fake_hal_reset(true);
  fake_rx_cap = 2u * SMA_WIRE_MAX_IN;
  boot_connected();
  assert_int_equal(fw.window, 2);
  begin_upload(10);
  /* 5 full blocks at once, the board not polling meanwhile */
  for (i = 0; i < 5; i++) {
    block_payload(p, 256u * i, 256);
    host_send(SMA_MSG_UPLOAD_BLOCK, (uint8_t)(11 + i), p, 260);
  }
  assert_true(fake_rx_drop > 0);
  for (i = 0; i < 10; i++) sma_fw_poll(&fw);
  host_collect();
  assert_int_equal(fw.store.up_written, 512); /* exactly the two frames that fit */
  assert_int_equal(fw.seq.expected, 13);
  /* a 0x00 ends the partial frame left in the ring (answered with an ERROR), then go back to
   * the expected seq, this time within the window */
  fake_rx_push((const uint8_t[]){0}, 1);
  sma_fw_poll(&fw);
  host_collect();
  assert_int_equal(host_last_reply()->type, SMA_MSG_ERROR);
  assert_int_equal(host_last_reply()->seq, 13);
  seq = fw.seq.expected;
  off = fw.store.up_written;
  while (off < table_len) {
    const uint32_t k = table_len - off > 256 ? 256 : table_len - off;
    const unsigned dropped = fake_rx_drop;
    block_payload(p, off, k);
    f = host_cmd(&fw, SMA_MSG_UPLOAD_BLOCK, seq++, p, 4 + k);
    assert_int_equal(f->p[0], 0);
    assert_int_equal(fake_rx_drop, dropped);
    off += k;
  }
  f = host_cmd(&fw, SMA_MSG_UPLOAD_END, seq++, NULL, 0);
  assert_int_equal(f->p[0], 0);
  assert_int_equal(fw.table.crc, sma_get32(table + table_len - 4));
  f = host_cmd(&fw, SMA_MSG_STATUS, seq, NULL, 0);
  assert_int_equal(sma_get32(f->p + 31), fake_rx_drop); /* status reports the loss */
}

static void a_window_respecting_host_never_overflows(void **state) {
  uint8_t p[4 + SMA_BLOCK_MAX];
  uint8_t seq = 11;
  uint32_t off = 0;
  (void)state;
  fake_hal_reset(true);
  fake_rx_cap = 2u * SMA_WIRE_MAX_IN;
  boot_connected();
  begin_upload(10);
  host_collect();
  {
    int inflight = 0, seen = host_rx_n;
    while (off < table_len || inflight > 0) { /* at most `window` unacknowledged */
      while (inflight < fw.window && off < table_len) {
        const uint32_t n = table_len - off > 256 ? 256 : table_len - off;
        block_payload(p, off, n);
        host_send(SMA_MSG_UPLOAD_BLOCK, seq++, p, 4 + n);
        off += n;
        inflight++;
      }
      sma_fw_poll(&fw);
      host_collect();
      for (; seen < host_rx_n; seen++) {
        assert_int_equal(host_rx[seen].type, SMA_MSG_UPLOAD_BLOCK | SMA_MSG_REPLY);
        assert_int_equal(host_rx[seen].p[0], 0);
        inflight--;
      }
    }
  }
  assert_int_equal(fake_rx_drop, 0);
  assert_int_equal(fw.store.up_written, table_len);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test_setup(cobs_round_trips_every_length_and_run, setup),
      cmocka_unit_test_setup(cobs_refuses_a_code_past_the_end, setup),
      cmocka_unit_test_setup(a_corrupted_byte_is_a_crc_error_and_changes_nothing, setup),
      cmocka_unit_test_setup(truncated_and_oversized_frames_are_refused, setup),
      cmocka_unit_test_setup(a_duplicate_is_answered_again_but_not_applied_twice, setup),
      cmocka_unit_test_setup(reordered_frames_are_refused_until_the_expected_one_arrives, setup),
      cmocka_unit_test_setup(a_window_overrun_loses_only_the_excess_frames, setup),
      cmocka_unit_test_setup(a_window_respecting_host_never_overflows, setup),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
