/* posix port: the firmware as a host process (pty UART, file flash, PWM trace, virtual time). */
#include <errno.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "hal_pwm.h"
#include "hal_system.h"
#include "posix_port.h"
#include "sma/firmware.h"

/* Virtual time: most passes a running board may make without touching the pty (see main). */
#define VT_BURST 16u

/* The port's one instance of the firmware context (the core has no globals). */
static sma_fw fw;

static void usage(void) {
  fprintf(stderr,
          "usage: sma_posix --flash FILE [--pty PATH] [--channels 9|22] [--virtual-time]\n"
          "                 [--trace FILE] [--exit-after-ticks N] [--install TABLE.bin]\n"
          "                 [--run INDEX] [--telemetry-stdout] [--power-cut-after-bytes N]\n"
          "                 [--reset-reason power|watchdog|software|pin] [--hang-after-ticks N]\n"
          "see docs/firmware.md\n");
  exit(2);
}

static uint64_t mono_us(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

/* Upload a table file through the store exactly as the protocol would (begin, blocks, end). */
static int install(const char *path) {
  static uint8_t buf[SMA_TABLE_MAX_BYTES + 1];
  FILE *f = fopen(path, "rb");
  size_t len;
  uint8_t slot;
  uint8_t st;
  uint32_t off = 0;
  uint32_t next;
  sma_error err;
  if (f == NULL) {
    fprintf(stderr, "sma_posix: --install: cannot open %s\n", path);
    return -1;
  }
  len = fread(buf, 1, sizeof buf, f);
  fclose(f);
  if (len < 4) {
    fprintf(stderr, "sma_posix: --install: %s: too short\n", path);
    return -1;
  }
  st = sma_store_begin(&fw.store, (uint32_t)len,
                       (uint32_t)buf[len - 4] | ((uint32_t)buf[len - 3] << 8) |
                           ((uint32_t)buf[len - 2] << 16) | ((uint32_t)buf[len - 1] << 24),
                       &slot);
  while (st == SMA_S_OK && off < len) {
    const uint32_t k = len - off > SMA_BLOCK_MAX ? SMA_BLOCK_MAX : (uint32_t)(len - off);
    st = sma_store_block(&fw.store, off, buf + off, k, &next);
    off = next;
  }
  fw.have_table = false;
  if (st == SMA_S_OK) {
    st = sma_store_end(&fw.store, &fw.table, fw.board->channel_count, fw.board->tick_us, &err);
  }
  sma_fw_table_changed(&fw, st == SMA_S_OK);
  if (st != SMA_S_OK) {
    fprintf(stderr,
            "sma_posix: --install %s: status %u (offset %d pattern %d step %d channel %d)\n", path,
            st, (int)err.offset, (int)err.pattern, (int)err.step, (int)err.channel);
    return -1;
  }
  fprintf(stderr, "sma_posix: installed %s in slot %u crc=0x%08X\n", path, slot,
          (unsigned)fw.table.crc);
  return 0;
}

int main(int argc, char **argv) {
  const char *pty = NULL, *flash = NULL, *trace = NULL, *inst = NULL;
  int channels = 9, virt = 0, run = -1;
  long power_cut = -1;
  unsigned long long exit_after = 0, hang_after = 0;
  hal_reset_reason_t reason = HAL_RESET_POWER_ON;
  const sma_board *board;
  uint32_t tick = 0;
  uint64_t t0;
  unsigned burst;
  int i;

  /* Reset: outputs off before anything else (hal_system.h boot order), and say so. */
  hal_pwm_all_off();
  fprintf(stderr, "sma_posix: reset: all channels off\n");

  for (i = 1; i < argc; i++) {
    const char *a = argv[i];
    const char *v = i + 1 < argc ? argv[i + 1] : NULL;
    if (strcmp(a, "--virtual-time") == 0) {
      virt = 1;
      continue;
    }
    if (v == NULL) usage();
    i++;
    if (strcmp(a, "--pty") == 0) {
      pty = v;
    } else if (strcmp(a, "--flash") == 0) {
      flash = v;
    } else if (strcmp(a, "--trace") == 0) {
      trace = v;
    } else if (strcmp(a, "--channels") == 0) {
      channels = atoi(v);
    } else if (strcmp(a, "--exit-after-ticks") == 0) {
      exit_after = strtoull(v, NULL, 10);
    } else if (strcmp(a, "--hang-after-ticks") == 0) {
      hang_after = strtoull(v, NULL, 10);
    } else if (strcmp(a, "--install") == 0) {
      inst = v;
    } else if (strcmp(a, "--run") == 0) {
      run = atoi(v);
    } else if (strcmp(a, "--power-cut-after-bytes") == 0) {
      power_cut = atol(v);
    } else if (strcmp(a, "--reset-reason") == 0) {
      if (strcmp(v, "watchdog") == 0) {
        reason = HAL_RESET_WATCHDOG;
      } else if (strcmp(v, "software") == 0) {
        reason = HAL_RESET_SOFTWARE;
      } else if (strcmp(v, "pin") == 0) {
        reason = HAL_RESET_PIN;
      } else if (strcmp(v, "power") != 0) {
        usage();
      }
    } else {
      usage();
    }
  }
  board = sma_board_by_channels((uint8_t)channels);
  if (flash == NULL || board == NULL) usage();
  if (posix_flash_open(flash, power_cut) != 0) {
    fprintf(stderr, "sma_posix: cannot open flash file %s: %s\n", flash, strerror(errno));
    return 1;
  }
  if (trace != NULL && posix_trace_open(trace) != 0) {
    fprintf(stderr, "sma_posix: cannot open trace %s: %s\n", trace, strerror(errno));
    return 1;
  }
  if (pty != NULL && posix_pty_open(pty) != 0) {
    fprintf(stderr, "sma_posix: cannot create pty at %s: %s\n", pty, strerror(errno));
    return 1;
  }
  posix_set_reset_reason(reason);
  hal_pwm_init(board->channel_count);
  hal_wdt_start(SMA_WDT_TIMEOUT_MS);
  sma_fw_init(&fw, board, (uint8_t)hal_reset_reason());
  if (inst != NULL && install(inst) != 0) return 1;
  fprintf(stderr, "sma_posix: board %s, %u channels, active slot %d, crc 0x%08X, %s time%s%s\n",
          board->name, board->channel_count,
          fw.store.active == SMA_STORE_NONE ? -1 : (int)fw.store.active,
          fw.have_table ? (unsigned)fw.table.crc : 0u, virt ? "virtual" : "real",
          pty != NULL ? ", pty " : "", pty != NULL ? pty : "");
  if (run >= 0) {
    if (!fw.have_table || run >= fw.table.pattern_count) {
      fprintf(stderr, "sma_posix: --run %d: no such pattern\n", run);
      return 1;
    }
    fw.run_pattern = (uint8_t)run;
    fw.run_request = 1;
    fw.running = true;
  }
  printf("READY\n");
  fflush(stdout);

  t0 = mono_us();
  for (;;) {
    posix_io_pump();
    sma_fw_poll(&fw);
    posix_io_pump();
    if (exit_after != 0u && tick >= exit_after) break;
    if (hang_after != 0u && tick >= hang_after) {
      fprintf(stderr, "sma_posix: --hang-after-ticks: main loop hangs now\n");
      for (;;) pause(); /* a hung loop: only the watchdog gets us out */
    }
    if (virt) {
      /*
       * Virtual time: one tick per pass, but time stands still while output is waiting (so
       * telemetry is never lost) and, with a pty, while the board is idle with nothing to
       * read (so the host's think time costs no board time).
       */
      if (sma_fw_output_pending(&fw) || posix_tx_used() > 4096u) {
        struct pollfd p = {posix_pty_fd(), POLLOUT | POLLIN, 0};
        if (posix_tx_used() > 4096u) poll(&p, 1, 50);
        continue;
      }
      if (pty != NULL && !fw.running && posix_rx_used() == 0u) {
        struct pollfd p = {posix_pty_fd(), POLLIN, 0};
        posix_trace_flush();
        poll(&p, 1, 100);
        continue;
      }
      tick++;
      posix_tick = tick;
      sma_fw_tick(&fw, tick);
      posix_pwm_after_tick(tick);
      /*
       * Speed (bench/soak.py plays 24 board hours): while a pattern runs and nothing is in
       * flight either way, the pty syscalls are most of a pass's cost. So run up to
       * VT_BURST passes without them: the same poll and tick per pass, in the same order,
       * leaving the burst as soon as a byte is waiting in the receive ring, any output is
       * pending or the run ends. Host bytes are then read up to VT_BURST ticks later in
       * board time, some microseconds of wall time: no more than the host's own jitter.
       */
      for (burst = 1; pty != NULL && burst < VT_BURST; burst++) {
        if (!fw.running || posix_rx_used() != 0u || posix_tx_used() != 0u ||
            sma_fw_output_pending(&fw)) {
          break;
        }
        if ((exit_after != 0u && tick >= exit_after) || (hang_after != 0u && tick >= hang_after)) {
          break;
        }
        sma_fw_poll(&fw);
        if (posix_tx_used() != 0u || sma_fw_output_pending(&fw)) break;
        tick++;
        posix_tick = tick;
        sma_fw_tick(&fw, tick);
        posix_pwm_after_tick(tick);
      }
    } else {
      const uint64_t due = (mono_us() - t0) / board->tick_us;
      int guard = 0;
      while ((uint64_t)tick < due && guard++ < 10000) {
        tick++;
        posix_tick = tick;
        sma_fw_tick(&fw, tick);
        posix_pwm_after_tick(tick);
        /* catching up after the host OS kept us off the CPU: that is not a hung loop */
        if ((guard & 63) == 0) sma_fw_poll(&fw);
      }
      if (posix_rx_used() == 0u && !sma_fw_output_pending(&fw)) {
        struct timespec ts = {0, (long)board->tick_us * 1000L};
        posix_trace_flush();
        if (pty != NULL) {
          struct pollfd p = {posix_pty_fd(), POLLIN, 0};
          ppoll(&p, 1, &ts, NULL);
        } else {
          nanosleep(&ts, NULL);
        }
      }
    }
  }
  hal_pwm_all_off();
  posix_trace_close();
  fprintf(stderr, "sma_posix: exit at tick %u, state %d, fault %s\n", (unsigned)tick,
          (int)sma_fw_state(&fw), sma_fault_name(fw.fault.reason));
  return 0;
}
