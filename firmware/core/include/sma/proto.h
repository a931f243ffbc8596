/* Protocol framing: COBS + CRC-32 frames, the sequence/duplicate filter (docs/spec/protocol.md). */
#ifndef SMA_PROTO_H
#define SMA_PROTO_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define SMA_PROTO_VERSION 1u

/* Decoded frame: type, seq, aux, payload[0..SMA_PAYLOAD_MAX_*], CRC-32 (LE). */
#define SMA_FRAME_HDR 3u
#define SMA_FRAME_CRC 4u
#define SMA_FRAME_MIN (SMA_FRAME_HDR + SMA_FRAME_CRC)
#define SMA_BLOCK_MAX 256u                      /* upload block data bytes */
#define SMA_PAYLOAD_MAX_IN (4u + SMA_BLOCK_MAX) /* host -> board */
#define SMA_PAYLOAD_MAX_OUT 412u /* board -> host: identify is 68 + 22 + 8 x 40 = 410 */
#define SMA_FRAME_MAX_IN (SMA_FRAME_MIN + SMA_PAYLOAD_MAX_IN)
#define SMA_FRAME_MAX_OUT (SMA_FRAME_MIN + SMA_PAYLOAD_MAX_OUT)
/* COBS adds a code byte per started block of 254 (at least one) and a 0x00 delimiter. */
#define SMA_COBS_MAX(n) ((n) + (n) / 254u + 2u)
#define SMA_WIRE_MAX_IN SMA_COBS_MAX(SMA_FRAME_MAX_IN)
#define SMA_WIRE_MAX_OUT SMA_COBS_MAX(SMA_FRAME_MAX_OUT)
#define SMA_WINDOW_MAX 4u /* = replies remembered for duplicates */

/* Message types. Replies are the command type | 0x80. */
enum {
  SMA_MSG_CONNECT = 0x01,
  SMA_MSG_IDENTIFY = 0x02,
  SMA_MSG_STATUS = 0x03,
  SMA_MSG_UPLOAD_BEGIN = 0x10,
  SMA_MSG_UPLOAD_BLOCK = 0x11,
  SMA_MSG_UPLOAD_END = 0x12,
  SMA_MSG_RUN = 0x20,
  SMA_MSG_STOP = 0x21,
  SMA_MSG_ESTOP = 0x22,
  SMA_MSG_CLEAR_FAULT = 0x23,
  SMA_MSG_HEARTBEAT = 0x30,
  SMA_MSG_TELEMETRY_CFG = 0x31,
  SMA_MSG_TELEMETRY = 0x70, /* board -> host, unsolicited */
  SMA_MSG_ERROR = 0x7F,     /* board -> host: frame-level or sequence error */
  SMA_MSG_REPLY = 0x80
};

/* Status codes of replies: 0, the table's sma_err values 1..28, then the protocol's own. */
enum {
  SMA_S_OK = 0,
  SMA_S_FRAME_CRC = 64,      /* CRC-32 mismatch (ERROR frame) */
  SMA_S_FRAME_BAD = 65,      /* COBS invalid, shorter than 7 bytes or longer than the max */
  SMA_S_UNKNOWN_TYPE = 66,   /* type not a command */
  SMA_S_BAD_LENGTH = 67,     /* payload length wrong for the type */
  SMA_S_SEQ = 68,            /* not the expected sequence number (ERROR frame, detail=expected) */
  SMA_S_NOT_CONNECTED = 69,  /* a command other than CONNECT/ESTOP before CONNECT */
  SMA_S_BUSY = 70,           /* running (upload refused) or uploading (run refused) */
  SMA_S_STATE = 71,          /* block/end without begin, clear without a fault */
  SMA_S_RANGE = 72,          /* upload size/offset out of range (detail = expected offset) */
  SMA_S_NO_TABLE = 73,       /* no valid table stored */
  SMA_S_PATTERN = 74,        /* no such pattern */
  SMA_S_BOARD_CHANNELS = 75, /* table channel count != board channel count */
  SMA_S_FAULTED = 76,        /* run refused: a fault is latched */
  SMA_S_FLASH = 77,          /* erase/program/read-back failed */
  SMA_S_UPLOAD_CRC = 78,     /* written table's CRC != the one announced in UPLOAD_BEGIN */
  SMA_S_UPLOAD_SIZE = 79     /* UPLOAD_END before every byte was written */
};

/* Little-endian field access. */
static inline void sma_put16(uint8_t *b, uint16_t v) {
  b[0] = (uint8_t)v;
  b[1] = (uint8_t)(v >> 8);
}
static inline void sma_put32(uint8_t *b, uint32_t v) {
  b[0] = (uint8_t)v;
  b[1] = (uint8_t)(v >> 8);
  b[2] = (uint8_t)(v >> 16);
  b[3] = (uint8_t)(v >> 24);
}
static inline uint16_t sma_get16(const uint8_t *b) { return (uint16_t)(b[0] | (b[1] << 8)); }
static inline uint32_t sma_get32(const uint8_t *b) {
  return (uint32_t)b[0] | ((uint32_t)b[1] << 8) | ((uint32_t)b[2] << 16) | ((uint32_t)b[3] << 24);
}

/* COBS-encode `len` bytes and append the 0x00 delimiter; returns the wire length, 0 if it
 * does not fit in cap. In place is allowed with out = in - 3 or lower and len < 1000: the
 * output (at most 1 + len + len/254 bytes ahead of its start) never overtakes the input. */
size_t sma_cobs_encode(const uint8_t *in, size_t len, uint8_t *out, size_t cap);

/* COBS-decode in place (buf holds the bytes between delimiters); returns the decoded length
 * or -1 if the encoding is invalid (a code byte pointing past the end). */
int sma_cobs_decode(uint8_t *buf, size_t len);

/* Frame receiver: accumulates wire bytes between delimiters. */
typedef enum {
  SMA_RX_NONE = 0,  /* need more bytes */
  SMA_RX_FRAME = 1, /* a valid frame is in rx->buf[0..frame_len) (type, seq, aux, payload) */
  SMA_RX_ERROR = 2  /* a delimiter ended a bad frame: rx->error is the status code */
} sma_rx_result;

typedef struct {
  uint8_t buf[SMA_WIRE_MAX_IN];
  uint16_t len;       /* wire bytes collected */
  uint16_t frame_len; /* after SMA_RX_FRAME: decoded length without CRC (valid until next feed) */
  uint8_t overflow;
  uint8_t error;
} sma_rx;

void sma_rx_init(sma_rx *rx);
sma_rx_result sma_rx_feed(sma_rx *rx, uint8_t byte);

/*
 * Wire form of a frame into out (COBS, delimiter); returns its length, 0 if cap is too small.
 * frame[0] = type, frame[1] = seq, frame[2] = aux and frame[3..3+plen) the payload are filled
 * by the caller; the CRC is written at frame[3+plen] (the buffer needs 4 more bytes).
 */
size_t sma_frame_build(uint8_t *frame, size_t plen, uint8_t *out, size_t cap);

/*
 * Sequence filter. Commands carry seq 0..255; the board applies them in order (go-back-N):
 * only seq == expected is new. A seq among the last SMA_WINDOW_MAX applied ones is a
 * duplicate (a retransmission whose reply was lost): the stored reply is sent again and the
 * command is NOT applied again. Anything else is out of order and refused with an ERROR frame
 * naming the expected seq.
 */
#define SMA_REPLY_CACHE_PAYLOAD 21u /* the longest state-changing reply: an error */
typedef struct {
  uint8_t seq;
  uint8_t type;
  uint8_t len; /* payload length, 0xFF = not cached (reply too long: read-only command) */
  uint8_t used;
  uint8_t payload[SMA_REPLY_CACHE_PAYLOAD];
} sma_reply_entry;

typedef struct {
  uint8_t expected;
  uint8_t connected;
  uint8_t next_slot;
  sma_reply_entry cache[SMA_WINDOW_MAX];
} sma_seqfilter;

typedef enum { SMA_SEQ_NEW = 0, SMA_SEQ_DUP = 1, SMA_SEQ_OUT_OF_ORDER = 2 } sma_seq_class;

/* Reset to "expect first + 1" and forget the cache (CONNECT with seq `first`). */
void sma_seq_reset(sma_seqfilter *f, uint8_t first);

/* Classify seq; for a duplicate, *entry (if non-NULL) points to its cache entry. */
sma_seq_class sma_seq_classify(const sma_seqfilter *f, uint8_t seq, const sma_reply_entry **entry);

/* Record that `seq` was applied with this reply (cached if the payload is short), and expect
 * seq + 1 next. */
void sma_seq_applied(sma_seqfilter *f, uint8_t seq, uint8_t reply_type, const uint8_t *payload,
                     size_t plen);

#endif
