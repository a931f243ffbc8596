/* Two-slot table store: write the inactive slot, commit marker last, boot the newest valid. */
#include "sma/store.h"

#include <string.h>

#include "hal_flash.h"
#include "hal_pwm.h"
#include "hal_system.h"
#include "sma/proto.h"

#define OFF_MAGIC 0u
#define OFF_VERSION 4u
#define OFF_HSIZE 6u
#define OFF_SEQ 8u
#define OFF_LEN 12u
#define OFF_TCRC 16u
#define OFF_HCRC 20u
#define HDR_WRITTEN 24u
#define OFF_COMMIT 60u

uint8_t sma_store_fits_board(const sma_table *t, uint8_t channels, uint16_t tick_us) {
  if (t->channel_count != channels) return SMA_S_BOARD_CHANNELS;
  if (t->tick_us != tick_us) return (uint8_t)SMA_E_TICK;
  return SMA_S_OK;
}

uint32_t sma_store_max_table(void) {
  const uint32_t room = hal_flash_slot_size() - SMA_STORE_HDR;
  return room < SMA_TABLE_MAX_BYTES ? room : SMA_TABLE_MAX_BYTES;
}

/* Header checks only (cheap): fills info, returns true if the slot claims a committed table. */
/* Validation of a slow-to-settle table runs for minutes on an MCU: keep the watchdog fed. */
static void kick_watchdog(void *ctx) {
  (void)ctx;
  hal_wdt_kick();
}

static bool header_ok(uint8_t slot, sma_slot_info *info) {
  const uint8_t *p = hal_flash_slot_ptr(slot);
  memset(info, 0, sizeof *info);
  if (sma_get32(p + OFF_COMMIT) != SMA_STORE_COMMIT) return false;
  if (sma_get32(p + OFF_MAGIC) != SMA_STORE_MAGIC) return false;
  if (sma_get16(p + OFF_VERSION) != SMA_STORE_VERSION) return false;
  if (sma_get16(p + OFF_HSIZE) != SMA_STORE_HDR) return false;
  if (sma_crc32(0, p, OFF_HCRC) != sma_get32(p + OFF_HCRC)) return false;
  info->sequence = sma_get32(p + OFF_SEQ);
  info->length = sma_get32(p + OFF_LEN);
  info->crc = sma_get32(p + OFF_TCRC);
  return info->length >= SMA_TABLE_MIN_BYTES && info->length <= sma_store_max_table();
}

/* Full check of a slot: header, whole-table validation in place, CRC match, fits the board. */
static bool slot_valid(uint8_t slot, sma_slot_info *info, sma_table *t, uint8_t channels,
                       uint16_t tick_us) {
  sma_error err;
  if (!header_ok(slot, info)) return false;
  if (sma_table_validate_poll(t, hal_flash_slot_ptr(slot) + SMA_STORE_HDR, info->length, &err,
                              kick_watchdog, NULL) != SMA_OK) {
    return false;
  }
  if (t->crc != info->crc) return false;
  if (sma_store_fits_board(t, channels, tick_us) != SMA_S_OK) return false;
  info->valid = 1;
  return true;
}

/* Re-read the active slot's table into t (after t was used as scratch). */
static void load_active(const sma_store *s, sma_table *t) {
  sma_error err;
  if (s->active == SMA_STORE_NONE) return;
  (void)sma_table_parse(t, hal_flash_slot_ptr(s->active) + SMA_STORE_HDR, s->slot[s->active].length,
                        &err);
}

uint8_t sma_store_boot(sma_store *s, sma_table *t, uint8_t channels, uint16_t tick_us) {
  uint8_t i;
  memset(s, 0, sizeof *s);
  s->active = SMA_STORE_NONE;
  for (i = 0; i < HAL_FLASH_SLOTS; i++) {
    if (!slot_valid(i, &s->slot[i], t, channels, tick_us)) continue;
    if (s->active == SMA_STORE_NONE || s->slot[i].sequence > s->slot[s->active].sequence) {
      s->active = i;
    }
  }
  load_active(s, t);
  return s->active;
}

uint8_t sma_store_begin(sma_store *s, uint32_t length, uint32_t crc, uint8_t *slot) {
  uint8_t target;
  if (length < SMA_TABLE_MIN_BYTES || length > sma_store_max_table()) return SMA_S_RANGE;
  /* Never the active slot: it must stay bootable whatever happens to this upload. */
  target = s->active == SMA_STORE_NONE ? 0u : (uint8_t)(1u - s->active);
  s->uploading = 0;
  memset(&s->slot[target], 0, sizeof s->slot[target]);
  hal_pwm_all_off();
  if (!hal_flash_erase(target)) return SMA_S_FLASH;
  s->uploading = 1;
  s->target = target;
  s->up_length = length;
  s->up_crc = crc;
  s->up_written = 0;
  s->carry_len = 0;
  *slot = target;
  return SMA_S_OK;
}

/* Program whole words from carry + data; keep the tail (< 4 bytes) in carry. */
static bool program(sma_store *s, const uint8_t *data, uint32_t len) {
  uint8_t buf[64];
  uint32_t flash_off = SMA_STORE_HDR + s->up_written - s->carry_len;
  uint32_t n = s->carry_len;
  memcpy(buf, s->carry, s->carry_len);
  hal_pwm_all_off();
  while (len > 0u) {
    const uint32_t take = (uint32_t)sizeof buf - n < len ? (uint32_t)sizeof buf - n : len;
    uint32_t whole;
    memcpy(buf + n, data, take);
    n += take;
    data += take;
    len -= take;
    whole = n & ~3u;
    if (whole != 0u) {
      if (!hal_flash_write(s->target, flash_off, buf, whole)) return false;
      flash_off += whole;
      memmove(buf, buf + whole, n - whole);
      n -= whole;
    }
  }
  memcpy(s->carry, buf, n);
  s->carry_len = (uint8_t)n;
  return true;
}

uint8_t sma_store_block(sma_store *s, uint32_t offset, const uint8_t *data, uint32_t len,
                        uint32_t *next) {
  *next = s->up_written;
  if (!s->uploading) return SMA_S_STATE;
  if (offset != s->up_written || len == 0u || len > s->up_length - s->up_written) {
    return SMA_S_RANGE;
  }
  if (!program(s, data, len)) {
    s->uploading = 0;
    return SMA_S_FLASH;
  }
  s->up_written += len;
  *next = s->up_written;
  return SMA_S_OK;
}

uint8_t sma_store_end(sma_store *s, sma_table *t, uint8_t channels, uint16_t tick_us,
                      sma_error *err) {
  uint8_t hdr[HDR_WRITTEN];
  uint8_t marker[4];
  uint32_t seq = 0;
  uint8_t st;
  uint8_t i;
  err->code = SMA_OK;
  err->offset = err->pattern = err->step = err->channel = err->period = -1;
  if (!s->uploading) return SMA_S_STATE;
  if (s->up_written != s->up_length) {
    err->offset = (int32_t)s->up_written;
    return SMA_S_UPLOAD_SIZE;
  }
  s->uploading = 0;
  if (s->carry_len != 0u) {
    /* Pad the last word with 0xFF, which programs nothing. */
    uint8_t word[4] = {0xFF, 0xFF, 0xFF, 0xFF};
    memcpy(word, s->carry, s->carry_len);
    hal_pwm_all_off();
    if (!hal_flash_write(s->target, SMA_STORE_HDR + s->up_written - s->carry_len, word, 4)) {
      return SMA_S_FLASH;
    }
    s->carry_len = 0;
  }
  /* Verify what flash now holds, not what was sent: t is scratch until the commit. */
  st = (uint8_t)sma_table_validate_poll(t, hal_flash_slot_ptr(s->target) + SMA_STORE_HDR,
                                        s->up_length, err, kick_watchdog, NULL);
  if (st == SMA_OK && t->crc != s->up_crc) st = SMA_S_UPLOAD_CRC;
  if (st == SMA_OK) {
    st = sma_store_fits_board(t, channels, tick_us);
    /* E_TICK is a table error: the reply locates it at the tick_us field (pattern-table.md 3). */
    if (st == (uint8_t)SMA_E_TICK) {
      err->code = SMA_E_TICK;
      err->offset = 12;
    }
  }
  if (st != SMA_OK) {
    load_active(s, t);
    return st;
  }
  for (i = 0; i < HAL_FLASH_SLOTS; i++) {
    if (s->slot[i].valid && s->slot[i].sequence > seq) seq = s->slot[i].sequence;
  }
  seq++;
  memset(hdr, 0xFF, sizeof hdr);
  sma_put32(hdr + OFF_MAGIC, SMA_STORE_MAGIC);
  sma_put16(hdr + OFF_VERSION, SMA_STORE_VERSION);
  sma_put16(hdr + OFF_HSIZE, SMA_STORE_HDR);
  sma_put32(hdr + OFF_SEQ, seq);
  sma_put32(hdr + OFF_LEN, s->up_length);
  sma_put32(hdr + OFF_TCRC, t->crc);
  sma_put32(hdr + OFF_HCRC, sma_crc32(0, hdr, OFF_HCRC));
  sma_put32(marker, SMA_STORE_COMMIT);
  hal_pwm_all_off();
  /* Header first, commit marker last: until the marker is complete the slot is not valid. */
  if (!hal_flash_write(s->target, 0, hdr, sizeof hdr) ||
      !hal_flash_write(s->target, OFF_COMMIT, marker, sizeof marker)) {
    load_active(s, t);
    return SMA_S_FLASH;
  }
  s->slot[s->target].valid = 1;
  s->slot[s->target].sequence = seq;
  s->slot[s->target].length = s->up_length;
  s->slot[s->target].crc = t->crc;
  s->active = s->target;
  return SMA_S_OK;
}
