/* Telemetry: dense sequence numbers, counted losses, and a slow host loses events not replies. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <cmocka.h>

#include "fake_host.h"
#include "test_support.h"

static sma_tlm t;
static uint8_t buf[SMA_PAYLOAD_MAX_OUT];
static sma_fw fw;
static ts_spec spec;
static uint8_t table[SMA_TABLE_MAX_BYTES];
static host_event ev[20000];

static int setup(void **state) {
  (void)state;
  fake_hal_reset(true);
  host_reset();
  sma_tlm_init(&t);
  return 0;
}

static void a_full_ring_counts_its_losses_and_reports_them_in_order(void **state) {
  uint32_t i;
  uint16_t n;
  (void)state;
  t.enabled = SMA_TLM_EDGES | SMA_TLM_EVENTS;
  for (i = 0; i < 100; i++) sma_tlm_push(&t, i, SMA_EV_EDGE, 1, 1, 0);
  assert_int_equal(sma_tlm_pending(&t), SMA_TLM_RING);
  assert_int_equal(t.lost_total, 100 - SMA_TLM_RING);
  n = sma_tlm_take(&t, buf, 10);
  assert_int_equal(n, 3 + 10 * 8);
  assert_int_equal(sma_get16(buf), 0);
  assert_int_equal(buf[2], 10);
  assert_int_equal(sma_get32(buf + 3 + 9 * 8), 9);
  sma_tlm_push(&t, 500, SMA_EV_EDGE, 2, 0, 0);
  while ((n = sma_tlm_take(&t, buf, 32)) != 0u) {
    if (buf[2] < 32) break;
  }
  /* the last two events: LOST (count 36) then the edge at 500, numbered on densely */
  assert_int_equal(sma_get16(buf) + buf[2], SMA_TLM_RING + 2);
  {
    const uint8_t *lost = buf + 3 + 8u * (buf[2] - 2u);
    const uint8_t *edge = lost + 8;
    assert_int_equal(lost[4], SMA_EV_LOST);
    assert_int_equal(sma_get32(lost), 100 - SMA_TLM_RING);
    assert_int_equal(edge[4], SMA_EV_EDGE);
    assert_int_equal(sma_get32(edge), 500);
  }
}

static void disabled_classes_are_not_queued(void **state) {
  (void)state;
  t.enabled = SMA_TLM_EVENTS;
  sma_tlm_push(&t, 1, SMA_EV_EDGE, 0, 1, 0);
  assert_int_equal(sma_tlm_pending(&t), 0);
  sma_tlm_push(&t, 1, SMA_EV_FAULT, 0xFF, 96, 0);
  assert_int_equal(sma_tlm_pending(&t), 1);
  t.enabled = 0;
  sma_tlm_push(&t, 1, SMA_EV_FAULT, 0xFF, 96, 0);
  assert_int_equal(sma_tlm_pending(&t), 1);
}

/* 22 channels toggling every 10 ticks through a UART that takes 12 bytes per tick. */
static void a_slow_host_loses_counted_events_but_every_reply_arrives(void **state) {
  const uint8_t mask = SMA_TLM_EDGES | SMA_TLM_EVENTS, zero = 0;
  uint32_t len, i, lost = 0;
  uint16_t s, c;
  int n, k, replies = 0;
  uint8_t seq = 3;
  (void)state;
  ts_spec_init(&spec, 10, 22, 2);
  for (s = 0; s < 2; s++) {
    for (c = 0; c < 22; c++) spec.duty[s][c] = (uint16_t)(s == 0 ? 500 : 0);
  }
  len = ts_build(&spec, table);
  assert_int_equal(host_install(table, len, 22), 0);
  sma_fw_init(&fw, sma_board_by_channels(22), HAL_RESET_POWER_ON);
  host_cmd(&fw, SMA_MSG_CONNECT, 0, NULL, 0);
  host_cmd(&fw, SMA_MSG_TELEMETRY_CFG, 1, &mask, 1);
  host_cmd(&fw, SMA_MSG_RUN, 2, &zero, 1);
  fake_tx_room = 256;
  for (i = 0; i < 4000; i++) {
    /* a 256-byte TX buffer draining 12 bytes per tick: ~115200 baud against 100 us ticks */
    fake_tx_room = fake_tx_room + 12u > 256u ? 256u : fake_tx_room + 12u;
    fake_now++;
    sma_fw_tick(&fw, fake_now);
    if (i % 500 == 0) host_send(SMA_MSG_STATUS, seq++, NULL, 0);
    sma_fw_poll(&fw);
  }
  /* a fast host again: the ring drains, and the next event brings the LOST report */
  fake_tx_room = FAKE_TX_MAX;
  for (i = 0; i < 200; i++) sma_fw_poll(&fw);
  host_run_ticks(&fw, 1); /* tick 4001: a step-0 boundary, 22 rising edges */
  for (i = 0; i < 200; i++) sma_fw_poll(&fw);
  host_collect();
  for (k = 0; k < host_rx_n; k++) {
    if (host_rx[k].type == (SMA_MSG_STATUS | SMA_MSG_REPLY)) replies++;
  }
  assert_int_equal(replies, 8);
  n = host_events(ev, 20000);
  {
    uint32_t got = 0, produced;
    for (k = 0; k < n; k++) {
      if (k > 0) assert_int_equal(ev[k].seq, (uint16_t)(ev[k - 1].seq + 1u)); /* wire: no gap */
      if (ev[k].kind == SMA_EV_LOST) {
        lost += ev[k].tick;
      } else {
        got++;
      }
    }
    /* produced: the run start, and 44 edges per step-0 period (boundaries 1, 21, ..., 4001) */
    produced = 1u + 44u * (4000u / 20u + 1u);
    assert_true(lost > 0);
    assert_int_equal(fw.tlm.lost_pending, 0);
    assert_int_equal(got + lost, produced - 22u); /* the last 22 falls are still to come */
    assert_int_equal(fw.tlm.lost_total, lost);
  }
  assert_int_equal(sma_fw_state(&fw), SMA_STATE_RUNNING);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test_setup(a_full_ring_counts_its_losses_and_reports_them_in_order, setup),
      cmocka_unit_test_setup(disabled_classes_are_not_queued, setup),
      cmocka_unit_test_setup(a_slow_host_loses_counted_events_but_every_reply_arrives, setup),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
