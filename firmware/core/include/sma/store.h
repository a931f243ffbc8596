/* Two-slot table store: uploads that survive a power cut at any byte (hal_flash.h). */
#ifndef SMA_STORE_H
#define SMA_STORE_H

#include <stdbool.h>
#include <stdint.h>

#include "sma/table.h"

/*
 * Slot layout: a 64-byte header at offset 0, the table bytes at offset 64.
 *
 * | off | type | field                                                  |
 * |   0 | u32  | magic "SMAS" (53 4D 41 53)                             |
 * |   4 | u16  | version 1                                              |
 * |   6 | u16  | header_size 64                                         |
 * |   8 | u32  | sequence (1, 2, ...: the newest valid slot wins)       |
 * |  12 | u32  | table length                                           |
 * |  16 | u32  | table CRC-32 (= the table's trailing CRC)              |
 * |  20 | u32  | CRC-32 of bytes 0..19                                   |
 * |  24 | ...  | 0xFF (unwritten)                                       |
 * |  60 | u32  | commit marker "CMIT" (43 4D 49 54), written last        |
 *
 * Upload order: erase the target slot (never the active one), program the table bytes, verify
 * them (CRC and full sma_table_validate in place), program header bytes 0..23, then the commit
 * marker. A slot is valid only with the marker, a good header CRC, and a table that validates;
 * so a cut before the marker's last byte leaves the old slot the newest valid one.
 */
#define SMA_STORE_HDR 64u
#define SMA_STORE_MAGIC 0x53414D53u  /* "SMAS" as LE u32 */
#define SMA_STORE_COMMIT 0x54494D43u /* "CMIT" as LE u32 */
#define SMA_STORE_VERSION 1u
#define SMA_STORE_NONE 0xFFu

typedef struct {
  uint8_t valid;
  uint32_t sequence;
  uint32_t length;
  uint32_t crc;
} sma_slot_info;

typedef struct {
  sma_slot_info slot[2];
  uint8_t active; /* SMA_STORE_NONE if no valid slot */
  /* upload in progress */
  uint8_t uploading;
  uint8_t target;
  uint32_t up_length;
  uint32_t up_crc;
  uint32_t up_written; /* bytes accepted (sequential) */
  uint8_t carry[4];    /* bytes not yet programmed: flash is written in 4-byte words */
  uint8_t carry_len;
} sma_store;

/*
 * Scan both slots (full validation of each) and pick the newest valid one. `t` receives the
 * parsed active table; `channels`/`tick_us` are the board's (a slot whose table does not fit
 * the board is not valid for it). Returns the active slot or SMA_STORE_NONE.
 */
uint8_t sma_store_boot(sma_store *s, sma_table *t, uint8_t channels, uint16_t tick_us);

/* Begin an upload of `length` bytes with CRC `crc`: erases the target slot (coils off first).
 * Returns an SMA_S_ status; *slot gets the target. */
uint8_t sma_store_begin(sma_store *s, uint32_t length, uint32_t crc, uint8_t *slot);

/* Program the next block. `offset` must equal the bytes written so far (else SMA_S_RANGE with
 * *next = the expected offset). */
uint8_t sma_store_block(sma_store *s, uint32_t offset, const uint8_t *data, uint32_t len,
                        uint32_t *next);

/*
 * Finish: flush, check the CRC against the announced one, validate fully in place, check the
 * channel count and tick against the board, then commit (header, marker). On success `t` is
 * the new active table. On failure the previous active slot stays active, `err` says why
 * (table errors carry their location) and the return value is the status.
 */
uint8_t sma_store_end(sma_store *s, sma_table *t, uint8_t channels, uint16_t tick_us,
                      sma_error *err);

/* Largest table this port's slots hold: min(slot size - 64, 13292). */
uint32_t sma_store_max_table(void);

/* Check a table against the board: SMA_S_BOARD_CHANNELS or SMA_E_TICK or SMA_S_OK. */
uint8_t sma_store_fits_board(const sma_table *t, uint8_t channels, uint16_t tick_us);

#endif
