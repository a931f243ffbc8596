/* Fuzz target: boot-time slot choice of the store (sma_fw_init) on a fuzzed two-slot flash. */
#include <stdint.h>
#include <string.h>

/* The in-memory hal, except the watchdog kick: the store's validation kicks it every 16384
 * periods, which is where a too-long input is abandoned (fuzz_common.h). */
#define hal_wdt_kick fake_hal_wdt_kick
#include "fake_hal.h"
#undef hal_wdt_kick
#include "fuzz_common.h"
#include "sma/firmware.h"
#include "sma/proto.h"

/*
 * Input: a flags byte, then per slot: 64 header bytes, a u16 table length L, L table bytes
 * (fewer if the input ends). The rest of each slot is erased (0xFF).
 * Flags: bit 0 board smadrive-22 (else smadrive-9); bit 1 / bit 2 "seal" slot 0 / slot 1:
 * write the magic, version, header size, length L, the table's own trailing CRC, a correct
 * header CRC and the commit marker, keeping the fuzzed sequence (bytes 8..11) and padding;
 * bit 3 / bit 4 write a correct trailing CRC into slot 0's / slot 1's table; bit 5 boot as
 * after a watchdog reset. Sealing lets the fuzzer reach the table checks behind the header;
 * unsealed slots fuzz the header checks themselves.
 */
static sma_fw fw;

/* Boot outcomes over a run (SMA_FUZZ_STATS=1 prints them at exit). */
static unsigned long booted_slot[3], valid_slots[3], abandoned;

static void print_stats(void) {
  fprintf(stderr,
          "fuzz_store stats: booted slot 0: %lu, slot 1: %lu, none: %lu; inputs with 0/1/2 valid "
          "slots: %lu/%lu/%lu; %lu abandoned\n",
          booted_slot[0], booted_slot[1], booted_slot[2], valid_slots[0], valid_slots[1],
          valid_slots[2], abandoned);
}

int LLVMFuzzerInitialize(int *argc, char ***argv) {
  (void)argc;
  (void)argv;
  if (getenv("SMA_FUZZ_STATS") != NULL) atexit(print_stats);
  return 0;
}

void hal_wdt_kick(void) {
  fake_kicks++;
  fuzz_poll_hook();
}

static void seal(uint8_t *slot, uint32_t len) {
  sma_put32(slot + 0, SMA_STORE_MAGIC);
  sma_put16(slot + 4, SMA_STORE_VERSION);
  sma_put16(slot + 6, SMA_STORE_HDR);
  sma_put32(slot + 12, len);
  sma_put32(slot + 16, len >= 4u ? sma_get32(slot + SMA_STORE_HDR + len - 4u) : 0u);
  sma_put32(slot + 20, sma_crc32(0, slot, 20));
  sma_put32(slot + 60, SMA_STORE_COMMIT);
}

static void oracle_poll(void *ctx) {
  (void)ctx;
  fuzz_poll_hook();
}

/* The slot rule of docs/firmware.md (The store), written out from the spec, not the code. */
static int oracle_valid(uint8_t i, uint8_t channels, uint32_t *seq) {
  const uint8_t *p = fake_flash[i];
  const uint32_t len = sma_get32(p + 12);
  const uint32_t max = FAKE_SLOT_SIZE - SMA_STORE_HDR < SMA_TABLE_MAX_BYTES
                           ? FAKE_SLOT_SIZE - SMA_STORE_HDR
                           : SMA_TABLE_MAX_BYTES;
  sma_table t;
  sma_error e;
  *seq = sma_get32(p + 8);
  if (memcmp(p + 60, "CMIT", 4) != 0 || memcmp(p, "SMAS", 4) != 0) return 0;
  if (sma_get16(p + 4) != 1u || sma_get16(p + 6) != 64u) return 0;
  if (sma_crc32(0, p, 20) != sma_get32(p + 20)) return 0;
  if (len < SMA_TABLE_MIN_BYTES || len > max) return 0;
  if (sma_table_validate_poll(&t, p + SMA_STORE_HDR, len, &e, oracle_poll, NULL) != SMA_OK) {
    return 0;
  }
  if (t.crc != sma_get32(p + 16)) return 0;
  return t.channel_count == channels && t.tick_us == 100u;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  const uint8_t *end = data + size;
  const uint8_t *in = data;
  uint8_t flags, i, want = SMA_STORE_NONE;
  uint32_t lens[2] = {0, 0}, seqs[2] = {0, 0};
  int valid[2];
  const sma_board *board;
  if (size < 1u) return 0;
  flags = *in++;
  fake_hal_reset(true);
  for (i = 0; i < 2u; i++) {
    size_t h = (size_t)(end - in) < SMA_STORE_HDR ? (size_t)(end - in) : SMA_STORE_HDR;
    uint32_t len = 0;
    memcpy(fake_flash[i], in, h);
    in += h;
    if (end - in >= 2) {
      len = sma_get16(in);
      in += 2;
    }
    if (len > FAKE_SLOT_SIZE - SMA_STORE_HDR) len = FAKE_SLOT_SIZE - SMA_STORE_HDR;
    if (len > (uint32_t)(end - in)) len = (uint32_t)(end - in);
    memcpy(fake_flash[i] + SMA_STORE_HDR, in, len);
    in += len;
    if ((flags & (8u << i)) && len >= 8u) {
      sma_put32(fake_flash[i] + SMA_STORE_HDR + len - 4u,
                sma_crc32(0, fake_flash[i] + SMA_STORE_HDR, len - 4u));
    }
    if (flags & (2u << i)) seal(fake_flash[i], len);
    lens[i] = len;
  }
  board = sma_board_by_channels((flags & 1u) ? 22u : 9u);
  FUZZ_CHECK(board != NULL, "no board");
  fuzz_polls = 0;
  fuzz_bounded = 1;
  if (setjmp(fuzz_escape) != 0) {
    fuzz_bounded = 0;
    abandoned++;
    return 0; /* a table too slow to validate for fuzzing: abandoned */
  }
  for (i = 0; i < 2u; i++) {
    valid[i] = oracle_valid(i, board->channel_count, &seqs[i]);
    if (valid[i] && (want == SMA_STORE_NONE || seqs[i] > seqs[want])) want = i;
  }

  fuzz_polls = 0;
  sma_fw_init(&fw, board, (flags & 32u) ? HAL_RESET_WATCHDOG : HAL_RESET_POWER_ON);
  fuzz_bounded = 0;

  FUZZ_CHECK(fake_levels == 0u, "a coil is on after boot");
  for (i = 0; i < 2u; i++) {
    FUZZ_CHECK(fw.store.slot[i].valid == (uint8_t)valid[i], "slot %u valid=%u, expected %d", i,
               fw.store.slot[i].valid, valid[i]);
  }
  booted_slot[want == SMA_STORE_NONE ? 2 : want]++;
  valid_slots[valid[0] + valid[1]]++;
  FUZZ_CHECK(fw.store.active == want, "boot picked slot %u, expected %u", fw.store.active, want);
  FUZZ_CHECK(fw.have_table == (want != SMA_STORE_NONE), "have_table %d", (int)fw.have_table);
  if (want != SMA_STORE_NONE) {
    const uint8_t *p = fake_flash[want];
    /* The table the board plays is the verified bytes of the chosen slot, read in place. */
    FUZZ_CHECK(fw.table.bytes == p + SMA_STORE_HDR, "table not read from the chosen slot");
    FUZZ_CHECK(fw.table.length == sma_get32(p + 12) && fw.table.crc == sma_get32(p + 16),
               "active table length/crc differ from the slot header");
    FUZZ_CHECK(fw.table.crc == sma_crc32(0, fw.table.bytes, fw.table.length - 4u),
               "active table is corrupt");
    FUZZ_CHECK(fw.store.slot[want].sequence == seqs[want], "sequence");
  }
  (void)lens;
  FUZZ_CHECK(sma_fw_state(&fw) == ((flags & 32u) ? SMA_STATE_FAULT : SMA_STATE_IDLE),
             "state after boot %d", (int)sma_fw_state(&fw));
  return 0;
}
