/* Protocol framing: COBS with a 0x00 delimiter, CRC-32 per frame, and the go-back-N filter. */
#include "sma/proto.h"

#include <string.h>

#include "sma/table.h"

size_t sma_cobs_encode(const uint8_t *in, size_t len, uint8_t *out, size_t cap) {
  size_t o = 1;    /* next output byte */
  size_t code = 0; /* index of the pending code byte */
  uint8_t run = 1; /* code value so far: 1 + bytes in the current block */
  size_t i;
  for (i = 0; i < len; i++) {
    if (o >= cap) return 0;
    if (in[i] == 0u) {
      out[code] = run;
      code = o++;
      run = 1;
    } else {
      out[o++] = in[i];
      run++;
      if (run == 0xFFu) { /* a full block of 254 data bytes: no implied zero after it */
        if (o >= cap) return 0;
        out[code] = run;
        code = o++;
        run = 1;
      }
    }
  }
  if (o >= cap) return 0;
  out[code] = run;
  out[o++] = 0;
  return o;
}

int sma_cobs_decode(uint8_t *buf, size_t len) {
  size_t r = 0;
  size_t w = 0;
  while (r < len) {
    const uint8_t code = buf[r];
    size_t k;
    /* A block is the code byte and code-1 data bytes; the last one may end exactly at len. */
    if (code == 0u || r + code > len) return -1;
    r++;
    for (k = 1; k < code; k++) buf[w++] = buf[r++];
    if (code != 0xFFu && r < len) buf[w++] = 0;
  }
  return (int)w;
}

void sma_rx_init(sma_rx *rx) {
  rx->len = 0;
  rx->frame_len = 0;
  rx->overflow = 0;
  rx->error = 0;
}

sma_rx_result sma_rx_feed(sma_rx *rx, uint8_t byte) {
  int n;
  if (rx->frame_len != 0u) { /* the previous frame has been consumed: start a new one */
    rx->frame_len = 0;
    rx->len = 0;
  }
  if (byte != 0u) {
    if (rx->len < sizeof rx->buf) {
      rx->buf[rx->len++] = byte;
    } else {
      rx->overflow = 1; /* keep counting nothing: the frame is bad, wait for its delimiter */
    }
    return SMA_RX_NONE;
  }
  if (rx->len == 0u && !rx->overflow) return SMA_RX_NONE; /* idle delimiter */
  if (rx->overflow) {
    sma_rx_init(rx);
    rx->error = SMA_S_FRAME_BAD;
    return SMA_RX_ERROR;
  }
  n = sma_cobs_decode(rx->buf, rx->len);
  rx->len = 0;
  if (n < (int)SMA_FRAME_MIN || n > (int)SMA_FRAME_MAX_IN) {
    rx->error = SMA_S_FRAME_BAD;
    return SMA_RX_ERROR;
  }
  {
    const uint32_t want = sma_get32(&rx->buf[n - 4]);
    if (sma_crc32(0, rx->buf, (size_t)(n - 4)) != want) {
      rx->error = SMA_S_FRAME_CRC;
      return SMA_RX_ERROR;
    }
  }
  rx->frame_len = (uint16_t)(n - 4);
  return SMA_RX_FRAME;
}

size_t sma_frame_build(uint8_t *frame, size_t plen, uint8_t *out, size_t cap) {
  const size_t body = SMA_FRAME_HDR + plen;
  sma_put32(frame + body, sma_crc32(0, frame, body));
  return sma_cobs_encode(frame, body + SMA_FRAME_CRC, out, cap);
}

void sma_seq_reset(sma_seqfilter *f, uint8_t first) {
  memset(f, 0, sizeof *f);
  f->expected = (uint8_t)(first + 1u);
  f->connected = 1;
}

sma_seq_class sma_seq_classify(const sma_seqfilter *f, uint8_t seq, const sma_reply_entry **entry) {
  const uint8_t behind = (uint8_t)(f->expected - seq);
  size_t i;
  if (entry != NULL) *entry = NULL;
  if (seq == f->expected) return SMA_SEQ_NEW;
  if (behind >= 1u && behind <= SMA_WINDOW_MAX) {
    for (i = 0; i < SMA_WINDOW_MAX; i++) {
      const sma_reply_entry *e = &f->cache[i];
      if (e->used && e->seq == seq) {
        if (entry != NULL) *entry = e;
        return SMA_SEQ_DUP;
      }
    }
  }
  return SMA_SEQ_OUT_OF_ORDER;
}

void sma_seq_applied(sma_seqfilter *f, uint8_t seq, uint8_t reply_type, const uint8_t *payload,
                     size_t plen) {
  sma_reply_entry *e = &f->cache[f->next_slot];
  size_t i;
  /* Forget any older entry for this seq number (after 256 commands it comes round again). */
  for (i = 0; i < SMA_WINDOW_MAX; i++) {
    if (f->cache[i].used && f->cache[i].seq == seq) f->cache[i].used = 0;
  }
  e->used = 1;
  e->seq = seq;
  e->type = reply_type;
  if (plen <= SMA_REPLY_CACHE_PAYLOAD) {
    e->len = (uint8_t)plen;
    if (plen != 0u) memcpy(e->payload, payload, plen);
  } else {
    e->len = 0xFFu;
  }
  f->next_slot = (uint8_t)((f->next_slot + 1u) % SMA_WINDOW_MAX);
  f->expected = (uint8_t)(seq + 1u);
}
