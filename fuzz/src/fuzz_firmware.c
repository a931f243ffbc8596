/* Fuzz target: the whole firmware core (frame decoder, sequence filter, command dispatcher,
 * store, player, guard, telemetry) on the in-memory hal, with invariants after every step. */
#include <stdint.h>
#include <string.h>

/* The in-memory hal, except the watchdog kick: the store's validation kicks it every 16384
 * periods, which is where a too-long input is abandoned (fuzz_common.h). */
#define hal_wdt_kick fake_hal_wdt_kick
#include "fake_host.h"
#undef hal_wdt_kick
#include "fuzz_common.h"
#include "sma/firmware.h"
#include "sma/limits.h"
#include "sma/proto.h"
#include "test_support.h"

/*
 * Input: a config byte, then operations until the input ends. Config: bit 0 board
 * smadrive-22 (else smadrive-9); bits 1-2 tables installed before boot (0 none, 1 table 0,
 * 2 table 1, 3 tables 0 then 1); bit 3 boot as after a watchdog reset; bit 4 CONNECT first.
 * Operation byte: kind = low 3 bits, arg = high 5 bits:
 *   0 raw      arg+1 wire bytes from the input into the UART as they are
 *   1 frame    a well-formed frame: type byte, seq byte (0xFF: the seq the board expects),
 *              length byte, that many payload bytes (a host that gets framing right)
 *   2 ticks    (arg+1) * 8 ticks, each followed by a main-loop pass
 *   3 upload   a whole upload of table arg%3 (P = 4, 5, 10) over the protocol, as a host
 *              does it; with bit 3 of arg one byte changed (position u16, xor byte), with
 *              bit 4 the CRC fixed after the change
 *   4 skip/run arg < 16: the tick counter jumps by arg+2 (a skipped-tick fault while
 *              running); else RUN pattern (arg-16)%3 with the expected seq
 *   5 slow     the UART takes only arg*8 bytes during the next ticks operation (slow host)
 *   6 reboot   reset and boot again on the same flash, reset reason arg%5
 *   7 stall    (arg+1) * 64 ticks without a main-loop pass (loop-stall fault while running)
 * Invariants, checked as the board runs:
 *   - at every PWM period boundary, what the pins are driven with obeys every limit of the
 *     table in force (an independent model of pattern-table.md 4.2 on the driven on-times);
 *     nothing is driven while idle or with a fault latched;
 *   - every byte the board sends is part of a well-formed frame: COBS, CRC, a known type, a
 *     documented status, the documented payload sizes;
 *   - the stored table changes only when an UPLOAD_END is answered OK with that table's CRC,
 *     the new one verifies in flash, the previous slot is untouched, and a reboot brings back
 *     the table that was active; flash is never busy with a coil on (no FLASH status).
 */

/* Work per input is bounded so that the fuzzer keeps trying new inputs: a longer input only
 * adds operations that are skipped (ticks beyond the budget, uploads and reboots beyond
 * theirs; each of those validates whole tables). */
#define MAX_TICKS_PER_INPUT 4096u
#define MAX_UPLOADS_PER_INPUT 3u
#define MAX_BOOTS_PER_INPUT 3u
#define N_TABLES 3

static sma_fw fw;

void hal_wdt_kick(void) {
  fake_kicks++;
  fuzz_poll_hook();
}
static uint8_t tables[2][N_TABLES][SMA_TABLE_MAX_BYTES];
static uint32_t table_len[2][N_TABLES];
static uint8_t upbuf[SMA_TABLE_MAX_BYTES];
static uint32_t ticks_used;
static unsigned uploads_used, boots_used;
/* The booted state of each configuration (low 4 bits of the config byte). */
static int booted[16];
static sma_fw booted_fw[16];
static uint8_t booted_flash[16][2][FAKE_SLOT_SIZE];

/* What the inputs made the board do, summed over a run (SMA_FUZZ_STATS=1 prints it at exit):
 * evidence that the invariants above are exercised, not vacuous. */
static struct {
  unsigned long inputs, periods_on, commits, reboots, holds[32], faults[128], frames[256];
} stats;

static void print_stats(void) {
  unsigned i;
  fprintf(stderr,
          "fuzz_firmware stats: %lu inputs, %lu periods with a coil driven, %lu commits, "
          "%lu reboots\n  channel-periods held:",
          stats.inputs, stats.periods_on, stats.commits, stats.reboots);
  for (i = 0; i < 32u; i++) {
    if (stats.holds[i]) fprintf(stderr, " %s=%lu", sma_err_name((sma_err)i), stats.holds[i]);
  }
  fprintf(stderr, "\n  faults latched in a tick:");
  for (i = 0; i < 128u; i++) {
    if (stats.faults[i]) fprintf(stderr, " %s=%lu", sma_fault_name((uint8_t)i), stats.faults[i]);
  }
  fprintf(stderr, "\n  board frames by type:");
  for (i = 0; i < 256u; i++) {
    if (stats.frames[i]) fprintf(stderr, " 0x%02X=%lu", i, stats.frames[i]);
  }
  fprintf(stderr, "\n");
}

/* ---- the tables the fuzzer can upload or boot with ------------------------------------ */

/* Reachable limits with a short period, so that the guard's holds and faults happen within
 * a few hundred ticks when patterns are mixed; each pattern alone passes the run check. */
static void fast_table(ts_spec *s, uint8_t n, uint16_t p, int variant) {
  uint8_t c;
  uint16_t k = 0;
  sma_coil_type *t;
  ts_spec_init(s, p, n, 1);
  s->max_channels_on = n < 3u ? n : 3u;
  t = &s->types[0];
  t->max_duty_pm = variant ? 900 : 800;
  t->cooldown_pm = 500;
  /* Variant 2 trades on-time for a small budget: a burst replayed over itself is held for its
   * budget before it could fault for on-time, and pulses replayed every period trip the
   * thermal limit (both only when patterns are mixed; each pattern alone passes). */
  t->max_on_ticks = variant == 2 ? 20u * p : 12u * p;
  t->cooldown_base_ticks = p / 2u;
  t->budget_burst_ticks = variant == 2 ? 3u * p : variant ? 6u * p : 10u * p;
  t->budget_sustain_pm = 500;
  /* Heat halves every period: the run check settles within a few repetitions (a slow
   * thermal constant would cost thousands of periods of validation per upload). */
  t->heat_cool_q16 = 32768;
  t->heat_gain_mk = 1000;
  t->heat_limit_mk = variant ? 1500 : 1800;
  t->heat_resume_mk = 1000;
  s->coil_type_count = 1;
  /* pattern 0 "walk": one channel at a time, 2 periods each, round the channels */
  memcpy(s->patterns[0].name, "walk", 5);
  s->patterns[0].first_step = 0;
  s->patterns[0].step_count = n;
  for (c = 0; c < n; c++, k++) {
    memset(s->duty[k], 0, sizeof s->duty[k]);
    s->duration[k] = 2u * p;
    s->duty[k][c] = 500;
  }
  /* pattern 1 "burst": two channels hard for 10 periods, then 12 periods off; repeat 3 */
  memcpy(s->patterns[1].name, "burst", 6);
  s->patterns[1].first_step = k;
  s->patterns[1].step_count = 2;
  s->patterns[1].repeat = 3;
  memset(s->duty[k], 0, sizeof s->duty[k]);
  s->duration[k] = 10u * p;
  s->duty[k][0] = 750;
  if (n > 1u) s->duty[k][1] = 750;
  k++;
  memset(s->duty[k], 0, sizeof s->duty[k]);
  s->duration[k] = 12u * p;
  k++;
  /* pattern 2 "pulse": every third channel short and light, one period on, one off */
  memcpy(s->patterns[2].name, "pulse", 6);
  s->patterns[2].first_step = k;
  s->patterns[2].step_count = 2;
  memset(s->duty[k], 0, sizeof s->duty[k]);
  s->duration[k] = p;
  for (c = 0; c < n && c < 9u; c += 3) s->duty[k][c] = variant ? 900 : 300;
  k++;
  memset(s->duty[k], 0, sizeof s->duty[k]);
  s->duration[k] = p;
  k++;
  s->pattern_count = 3;
  s->step_count = k;
}

/* Tables 0, 1, 2 (P = 4, 5, 10; variants 0, 1, 2 of the limits): the board sees the period
 * and the limits change under a running guard. */
static void load_tables(void) {
  static ts_spec spec;
  static const uint16_t period[N_TABLES] = {4, 5, 10};
  int b, i;
  for (b = 0; b < 2; b++) {
    const uint8_t n = b ? 22u : 9u;
    for (i = 0; i < N_TABLES; i++) {
      sma_table t;
      sma_error e;
      fast_table(&spec, n, period[i], i);
      table_len[b][i] = ts_build(&spec, tables[b][i]);
      FUZZ_CHECK(sma_table_validate(&t, tables[b][i], table_len[b][i], &e) == SMA_OK,
                 "harness table %d/%d invalid: %s pattern %d step %d channel %d period %d", b, i,
                 sma_err_name(e.code), (int)e.pattern, (int)e.step, (int)e.channel, (int)e.period);
    }
  }
}

int LLVMFuzzerInitialize(int *argc, char ***argv) {
  const char *dump = getenv("SMA_FUZZ_DUMP_TABLES"); /* fuzz/make_corpus.py seeds from these */
  (void)argc;
  (void)argv;
  load_tables();
  if (getenv("SMA_FUZZ_STATS") != NULL) atexit(print_stats);
  if (dump != NULL) {
    int b, i;
    for (b = 0; b < 2; b++) {
      for (i = 0; i < N_TABLES; i++) {
        char path[1024];
        FILE *f;
        snprintf(path, sizeof path, "%s/fast%d-%d.bin", dump, i, b ? 22 : 9);
        f = fopen(path, "wb");
        FUZZ_CHECK(f != NULL && fwrite(tables[b][i], 1, table_len[b][i], f) == table_len[b][i],
                   "cannot write %s", path);
        fclose(f);
      }
    }
  }
  return 0;
}

/* ---- independent model of the limits, on what the pins are driven with --------------- */

typedef struct {
  uint64_t on_run, off_run, need_cool, level, heat;
} shadow_ch;
static shadow_ch shadow[SMA_MAX_CHANNELS];
static int shadow_ready;
static const uint8_t *shadow_table_bytes;
static uint32_t shadow_table_crc;

static void shadow_rest(const sma_table *t) {
  uint8_t c;
  for (c = 0; c < SMA_MAX_CHANNELS; c++) {
    const sma_coil_type *ct = &t->coil_types[t->channel_type[c < t->channel_count ? c : 0]];
    shadow[c].on_run = 0;
    shadow[c].off_run = SMA_COOL;
    shadow[c].need_cool = 0;
    shadow[c].level = (uint64_t)ct->budget_burst_ticks * 1000u;
    shadow[c].heat = 0;
  }
}

/* The table in force changed (upload, boot): the coils keep their state (firmware.md), the
 * budget is capped by the new type's burst. */
static void shadow_table(const sma_table *t) {
  uint8_t c;
  if (!shadow_ready) {
    shadow_rest(t);
    shadow_ready = 1;
  } else {
    for (c = 0; c < t->channel_count; c++) {
      const uint64_t cap = (uint64_t)t->coil_types[t->channel_type[c]].budget_burst_ticks * 1000u;
      if (shadow[c].level > cap) shadow[c].level = cap;
    }
  }
  shadow_table_bytes = t->bytes;
  shadow_table_crc = t->crc;
}

/* One period driven with hi[] on-ticks: no limit of pattern-table.md 4.2 may be broken. */
static void shadow_period(const sma_table *t, const uint16_t *hi) {
  const uint64_t p = t->pwm_period_ticks;
  unsigned on = 0;
  uint8_t c;
  for (c = 0; c < t->channel_count; c++) {
    const sma_coil_type *ct = &t->coil_types[t->channel_type[c]];
    shadow_ch *s = &shadow[c];
    const uint64_t h = hi[c];
    const uint64_t cap = (uint64_t)ct->budget_burst_ticks * 1000u;
    uint64_t refilled = s->level + p * ct->budget_sustain_pm;
    const uint64_t heat_next =
        s->heat - ((s->heat * ct->heat_cool_q16) >> 16) + (uint64_t)ct->heat_gain_mk * h / p;
    if (refilled > cap) refilled = cap;
    if (h > 0u) {
      on++;
      FUZZ_CHECK(h <= p * ct->max_duty_pm / 1000u, "channel %u driven %u of %u ticks, max duty %u",
                 c, (unsigned)h, (unsigned)p, ct->max_duty_pm);
      FUZZ_CHECK(!(s->on_run == 0u && s->off_run < s->need_cool),
                 "channel %u on after %u ticks off, cooldown needs %u", c, (unsigned)s->off_run,
                 (unsigned)s->need_cool);
      FUZZ_CHECK(s->on_run + p <= ct->max_on_ticks, "channel %u on for %u ticks, max %u", c,
                 (unsigned)(s->on_run + p), (unsigned)ct->max_on_ticks);
      FUZZ_CHECK(h * 1000u <= refilled, "channel %u over its duty budget", c);
      FUZZ_CHECK(heat_next <= ct->heat_limit_mk, "channel %u heat %u mK above the limit %u", c,
                 (unsigned)heat_next, (unsigned)ct->heat_limit_mk);
    }
    s->level = refilled - h * 1000u;
    s->heat = heat_next;
    if (h > 0u) {
      s->on_run += p;
      if (s->on_run > 0xFFFFFFFEu) s->on_run = 0xFFFFFFFEu;
      s->off_run = SMA_COOL;
      s->need_cool = 0;
    } else {
      if (s->on_run > 0u) {
        s->need_cool = ct->cooldown_base_ticks + s->on_run * ct->cooldown_pm / 1000u;
        if (s->need_cool > 0xFFFFFFFEu) s->need_cool = 0xFFFFFFFEu;
        s->on_run = 0;
        s->off_run = 0;
      }
      if (s->off_run != SMA_COOL) {
        s->off_run += p;
        if (s->off_run >= s->need_cool) {
          s->off_run = SMA_COOL;
          s->need_cool = 0;
        }
      }
    }
  }
  FUZZ_CHECK(on <= t->max_channels_on, "%u channels driven, max %u", on, t->max_channels_on);
  if (on > 0u) stats.periods_on++;
}

/* ---- the board's output ---------------------------------------------------------------- */

static uint32_t end_ok_crc[64]; /* CRCs of UPLOAD_END OK replies since the last check */
static int end_ok_n;

static int is_cmd(uint8_t t) {
  return t == 0x01 || t == 0x02 || t == 0x03 || t == 0x10 || t == 0x11 || t == 0x12 || t == 0x20 ||
         t == 0x21 || t == 0x22 || t == 0x23 || t == 0x30 || t == 0x31;
}

static void check_frame(const uint8_t *f, int n) {
  const uint8_t type = f[0];
  const uint8_t *p = f + 3;
  const int plen = n - 7;
  FUZZ_CHECK(plen <= (int)SMA_PAYLOAD_MAX_OUT, "board payload of %d bytes", plen);
  FUZZ_CHECK(f[2] == fw.window, "aux %u is not the window %u", f[2], fw.window);
  if (type == SMA_MSG_TELEMETRY) {
    FUZZ_CHECK(plen >= 3 && plen == 3 + 8 * p[2], "telemetry payload %d for %d events", plen,
               plen >= 3 ? p[2] : -1);
    FUZZ_CHECK(f[1] == 0u, "telemetry seq %u", f[1]);
    stats.frames[type]++;
    return;
  }
  stats.frames[type]++;
  FUZZ_CHECK(plen >= 1, "reply without status");
  FUZZ_CHECK(fuzz_is_documented_status(p[0]), "undocumented status %u", p[0]);
  FUZZ_CHECK(p[0] != SMA_S_FLASH, "flash failed: a coil was on while flash was busy");
  if (type == SMA_MSG_ERROR) {
    FUZZ_CHECK(plen == 21 && (p[0] == SMA_S_FRAME_CRC || p[0] == SMA_S_FRAME_BAD ||
                              p[0] == SMA_S_SEQ || p[0] == SMA_S_NOT_CONNECTED),
               "ERROR frame status %u length %d", p[0], plen);
    return;
  }
  /* A reply is the command's type | 0x80; a type that is not a command is answered too, with
   * UNKNOWN_TYPE (protocol.md 2.2). */
  FUZZ_CHECK(type & SMA_MSG_REPLY, "board frame type 0x%02X", type);
  FUZZ_CHECK(is_cmd((uint8_t)(type & 0x7Fu)) || p[0] == SMA_S_UNKNOWN_TYPE,
             "reply 0x%02X to a non-command with status %u", type, p[0]);
  if (p[0] != SMA_S_OK) {
    FUZZ_CHECK(plen == 21, "error reply of %d bytes", plen);
    return;
  }
  switch (type & 0x7Fu) {
    case SMA_MSG_CONNECT:
      FUZZ_CHECK(plen == 7, "CONNECT reply %d", plen);
      break;
    case SMA_MSG_IDENTIFY:
      FUZZ_CHECK(plen == 68 || plen == 68 + p[21] + 40 * p[66], "IDENTIFY reply %d", plen);
      break;
    case SMA_MSG_STATUS:
      FUZZ_CHECK(plen == 50 + 5 * fw.board->channel_count, "STATUS reply %d", plen);
      break;
    case SMA_MSG_UPLOAD_END:
      FUZZ_CHECK(plen == 10, "UPLOAD_END reply %d", plen);
      if (end_ok_n < 64) end_ok_crc[end_ok_n++] = sma_get32(p + 2);
      break;
    default:
      break;
  }
}

/* Parse every complete frame the board wrote; keep a partial one for the next call. */
static void collect(void) {
  size_t start = 0, i;
  for (i = 0; i < fake_tx_len; i++) {
    if (fake_tx[i] != 0u) continue;
    if (i > start) {
      static uint8_t buf[FAKE_TX_MAX];
      int n;
      memcpy(buf, fake_tx + start, i - start);
      FUZZ_CHECK(i - start <= SMA_WIRE_MAX_OUT, "board frame of %u wire bytes",
                 (unsigned)(i - start));
      n = sma_cobs_decode(buf, i - start);
      FUZZ_CHECK(n >= 7, "board sent bad COBS or a short frame (%d)", n);
      FUZZ_CHECK(sma_crc32(0, buf, (size_t)n - 4u) == sma_get32(buf + n - 4),
                 "board frame with a bad CRC");
      check_frame(buf, n);
    } else {
      FUZZ_CHECK(0, "board sent an empty frame");
    }
    start = i + 1;
  }
  memmove(fake_tx, fake_tx + start, fake_tx_len - start);
  fake_tx_len -= start;
}

/* ---- the stored table ------------------------------------------------------------------ */

static uint8_t active_slot = SMA_STORE_NONE;
static uint8_t slot_copy[2][FAKE_SLOT_SIZE];

static void snapshot_store(void) {
  active_slot = fw.store.active;
  memcpy(slot_copy, fake_flash, sizeof slot_copy);
}

static void check_store(void) {
  sma_table t;
  sma_error e;
  int i, found = 0;
  if (fw.store.active == active_slot &&
      (active_slot == SMA_STORE_NONE ||
       memcmp(fake_flash[active_slot], slot_copy[active_slot], FAKE_SLOT_SIZE) == 0)) {
    end_ok_n = 0;
    return; /* unchanged */
  }
  /* The active table changed: only a full, verified upload may do that. */
  FUZZ_CHECK(fw.store.active != SMA_STORE_NONE, "the stored table was lost");
  FUZZ_CHECK(fw.store.active != active_slot, "the active slot was rewritten in place");
  if (active_slot != SMA_STORE_NONE) {
    FUZZ_CHECK(memcmp(fake_flash[active_slot], slot_copy[active_slot], FAKE_SLOT_SIZE) == 0,
               "the previous slot was touched by the upload");
  }
  FUZZ_CHECK(fw.have_table, "new table but none in force");
  FUZZ_CHECK(sma_table_validate(&t, fake_flash[fw.store.active] + SMA_STORE_HDR,
                                sma_get32(fake_flash[fw.store.active] + 12), &e) == SMA_OK,
             "the committed table does not verify in flash: %s", sma_err_name(e.code));
  FUZZ_CHECK(t.crc == fw.table.crc && t.channel_count == fw.board->channel_count &&
                 t.tick_us == fw.board->tick_us,
             "committed table differs from the one in force or does not fit the board");
  for (i = 0; i < end_ok_n; i++) found |= end_ok_crc[i] == t.crc;
  FUZZ_CHECK(found, "table 0x%08X committed without an UPLOAD_END OK reply", (unsigned)t.crc);
  end_ok_n = 0;
  stats.commits++;
  snapshot_store();
}

/* ---- driving the board ------------------------------------------------------------------ */

static void table_check(void) {
  if (fw.have_table && (fw.table.bytes != shadow_table_bytes || fw.table.crc != shadow_table_crc)) {
    shadow_table(&fw.table);
  }
}

static void poll(void) {
  fuzz_polls = 0; /* the pass's own kick counts as one */
  sma_fw_poll(&fw);
  collect();
  table_check();
}

static void tick(int with_poll) {
  const int boundary = fw.have_table && fw.period_ticks != 0u && fw.in_period == 0u;
  const unsigned calls = fake_period_calls;
  const uint8_t fault_before = fw.fault.reason;
  static const uint16_t zero[SMA_MAX_CHANNELS];
  if (ticks_used >= MAX_TICKS_PER_INPUT) return;
  ticks_used++;
  table_check();
  fake_now++;
  sma_fw_tick(&fw, fake_now);
  if (boundary) {
    /* hal_pwm_period drives the period; a fault at the boundary drives nothing instead. */
    shadow_period(&fw.table, fake_period_calls != calls ? fake_hi : zero);
    if (fw.held_mask != 0u) {
      uint8_t c;
      for (c = 0; c < fw.board->channel_count; c++) {
        if (fw.held_mask & (1u << c)) stats.holds[fw.guard.hold_code[c] & 31u]++;
      }
    }
  }
  if (fw.fault.reason != fault_before) stats.faults[fw.fault.reason & 127u]++;
  if (sma_fault_active(&fw.fault) || !fw.running) {
    FUZZ_CHECK(fake_levels == 0u, "coils 0x%X on while %s", (unsigned)fake_levels,
               sma_fault_active(&fw.fault) ? "a fault is latched" : "idle");
  }
  if (with_poll) poll();
}

static void push_frame(uint8_t type, uint8_t seq, const uint8_t *p, size_t plen) {
  uint8_t f[SMA_FRAME_HDR + 300 + SMA_FRAME_CRC];
  uint8_t w[SMA_COBS_MAX(sizeof f)];
  size_t n;
  f[0] = type;
  f[1] = seq;
  f[2] = 0;
  if (plen) memcpy(f + 3, p, plen);
  n = sma_frame_build(f, plen, w, sizeof w);
  fake_rx_push(w, n);
}

/* A command with the expected seq, then main-loop passes until the board has answered. */
static void host_command(uint8_t type, const uint8_t *p, size_t plen) {
  int i;
  if (!fw.seq.connected) {
    push_frame(SMA_MSG_CONNECT, 0, NULL, 0);
    poll();
  }
  push_frame(type, fw.seq.expected, p, plen);
  for (i = 0; i < 4; i++) poll();
}

static void upload(const uint8_t *t, uint32_t len) {
  uint8_t p[4 + SMA_BLOCK_MAX];
  uint32_t off = 0;
  sma_put32(p, len);
  sma_put32(p + 4, sma_get32(t + len - 4));
  host_command(SMA_MSG_UPLOAD_BEGIN, p, 8);
  while (off < len) {
    const uint32_t k = len - off > SMA_BLOCK_MAX ? SMA_BLOCK_MAX : len - off;
    sma_put32(p, off);
    memcpy(p + 4, t + off, k);
    host_command(SMA_MSG_UPLOAD_BLOCK, p, 4 + k);
    off += k;
  }
  host_command(SMA_MSG_UPLOAD_END, NULL, 0);
}

static void boot(const sma_board *board, uint8_t reason) {
  fake_now = 0;
  fake_levels = 0;
  fake_rx_head = fake_rx_tail = 0;
  fake_tx_len = 0;
  fake_tx_room = FAKE_TX_MAX;
  shadow_ready = 0;
  shadow_table_bytes = NULL;
  fuzz_polls = 0;
  sma_fw_init(&fw, board, reason);
  FUZZ_CHECK(fake_levels == 0u, "coils on after boot");
  table_check();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  const uint8_t *in = data, *end = data + size;
  const sma_board *board;
  uint8_t cfg;
  int b;
  if (size < 1u) return 0;
  fuzz_bounded = 0;
  if (setjmp(fuzz_escape) != 0) {
    fuzz_bounded = 0;
    return 0; /* a validation too long for fuzzing: the input is abandoned */
  }
  cfg = *in++;
  b = cfg & 1;
  board = sma_board_by_channels(b ? 22u : 9u);
  ticks_used = 0;
  stats.inputs++;
  uploads_used = boots_used = 0;
  end_ok_n = 0;
  if (!booted[cfg & 15u]) {
    fake_hal_reset(true);
    if (cfg & 2u) {
      FUZZ_CHECK(host_install(tables[b][0], table_len[b][0], board->channel_count) == 0, "install");
    }
    if (cfg & 4u) {
      FUZZ_CHECK(host_install(tables[b][1], table_len[b][1], board->channel_count) == 0, "install");
    }
    boot(board, (cfg & 8u) ? HAL_RESET_WATCHDOG : HAL_RESET_POWER_ON);
    memcpy(booted_flash[cfg & 15u], fake_flash, sizeof fake_flash);
    booted_fw[cfg & 15u] = fw;
    booted[cfg & 15u] = 1;
  } else {
    /* Boot is deterministic: restore its result instead of validating both slots again (the
     * reboot operation still boots for real). fw.table reads the same static flash array. */
    fake_hal_reset(false);
    memcpy(fake_flash, booted_flash[cfg & 15u], sizeof fake_flash);
    fw = booted_fw[cfg & 15u];
    shadow_ready = 0;
    shadow_table_bytes = NULL;
    table_check();
  }
  snapshot_store();
  fuzz_bounded = 1;
  if (cfg & 16u) {
    push_frame(SMA_MSG_CONNECT, 0, NULL, 0);
    poll();
  }

  while (in < end) {
    const uint8_t op = *in++;
    const uint8_t kind = op & 7u, arg = op >> 3;
    uint32_t i, n;
    switch (kind) {
      case 0: /* raw wire bytes */
        n = (uint32_t)arg + 1u;
        if (n > (uint32_t)(end - in)) n = (uint32_t)(end - in);
        fake_rx_push(in, n);
        in += n;
        poll();
        break;
      case 1: { /* a well-formed frame, any content */
        uint8_t type, seq, len;
        if (end - in < 3) {
          in = end;
          break;
        }
        type = in[0];
        seq = in[1] == 0xFFu ? fw.seq.expected : in[1];
        len = in[2];
        in += 3;
        if (len > (uint32_t)(end - in)) len = (uint8_t)(end - in);
        push_frame(type, seq, in, len);
        in += len;
        poll();
        break;
      }
      case 2:
        for (i = 0; i < ((uint32_t)arg + 1u) * 8u; i++) tick(1);
        break;
      case 3: { /* a real upload, maybe with one byte changed */
        const int k = arg % 3;
        uint32_t len = table_len[b][k];
        memcpy(upbuf, tables[b][k], len);
        if ((arg & 8u) && end - in >= 3) {
          upbuf[sma_get16(in) % len] ^= in[2];
          in += 3;
          if (arg & 16u) sma_put32(upbuf + len - 4, sma_crc32(0, upbuf, len - 4));
        }
        if (uploads_used++ < MAX_UPLOADS_PER_INPUT) upload(upbuf, len);
        break;
      }
      case 4:
        if (arg < 16u) { /* skipped ticks */
          fake_now += (uint32_t)arg + 1u;
          tick(1);
        } else { /* RUN by index: mixing patterns is what drives the guard to hold */
          const uint8_t pat = (uint8_t)((arg - 16u) % 3u);
          host_command(SMA_MSG_RUN, &pat, 1);
        }
        break;
      case 5: /* slow host for the next few ticks, then it catches up */
        fake_tx_room = (size_t)arg * 8u;
        for (i = 0; i < 64u; i++) tick(1);
        fake_tx_room = FAKE_TX_MAX;
        poll();
        break;
      case 6: { /* reset: the committed table must come back */
        const uint8_t had = fw.have_table;
        const uint32_t crc = fw.table.crc;
        if (boots_used++ >= MAX_BOOTS_PER_INPUT) break;
        stats.reboots++;
        fake_tx_room = FAKE_TX_MAX;
        poll();
        check_store();
        boot(board, (uint8_t)(arg % 5u));
        FUZZ_CHECK(fw.have_table == had && (!had || fw.table.crc == crc),
                   "after a reset the board has %s table 0x%08X (before: %s 0x%08X)",
                   fw.have_table ? "a" : "no", (unsigned)fw.table.crc, had ? "a" : "no",
                   (unsigned)crc);
        snapshot_store();
        break;
      }
      case 7:
        for (i = 0; i < ((uint32_t)arg + 1u) * 64u; i++) tick(0);
        poll();
        break;
      default:
        break;
    }
    fake_tx_room = FAKE_TX_MAX;
    check_store();
  }
  /* Drain: everything the board still has to say must be well-formed too. */
  poll();
  poll();
  check_store();
  fuzz_bounded = 0;
  return 0;
}
