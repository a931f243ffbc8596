/* posix hal: pty UART with rings, file-backed flash with power cuts, traced PWM, watchdog. */
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/time.h>
#include <termios.h>
#include <unistd.h>

#include "hal_clock.h"
#include "hal_flash.h"
#include "hal_pwm.h"
#include "hal_system.h"
#include "hal_uart.h"
#include "posix_port.h"
#include "sma/table.h"

#define SLOT_SIZE 16384u
#define RX_CAP 4096u
#define TX_CAP 65536u

uint32_t posix_tick;

/* ---- PWM: the outputs as a trace of edges ("tick channel level" per line) ---- */

static struct {
  uint8_t n;
  uint16_t hi[SMA_MAX_CHANNELS];
  uint16_t period;
  uint32_t start;
  bool active;
  uint32_t levels;
} pwm;

static FILE *trace;
static int trace_dirty; /* edges written since the last flush */

static void set_level(uint8_t c, int level) {
  const uint32_t bit = 1u << c;
  if (((pwm.levels & bit) != 0u) == (level != 0)) return;
  pwm.levels = level ? (pwm.levels | bit) : (pwm.levels & ~bit);
  if (trace != NULL) {
    fprintf(trace, "%u %u %d\n", (unsigned)posix_tick, (unsigned)c, level);
    trace_dirty = 1;
  }
}

void hal_pwm_init(uint8_t channel_count) {
  hal_pwm_all_off();
  pwm.n = channel_count;
}

void hal_pwm_period(const uint16_t *hi_ticks, uint8_t channel_count, uint16_t period_ticks) {
  uint8_t c;
  pwm.period = period_ticks;
  pwm.start = posix_tick;
  pwm.active = true;
  for (c = 0; c < channel_count && c < SMA_MAX_CHANNELS; c++) {
    pwm.hi[c] = hi_ticks[c];
    set_level(c, hi_ticks[c] > 0u);
  }
}

void hal_pwm_all_off(void) {
  uint8_t c;
  for (c = 0; c < SMA_MAX_CHANNELS; c++) {
    if (pwm.levels & (1u << c)) set_level(c, 0);
    pwm.hi[c] = 0;
  }
  pwm.levels = 0;
  pwm.active = false;
}

uint32_t hal_pwm_levels(void) { return pwm.levels; }

void posix_pwm_after_tick(uint32_t tick) {
  uint32_t el;
  uint8_t c;
  if (!pwm.active) return;
  el = tick - pwm.start;
  if (el >= pwm.period) { /* nobody renewed the period: everything goes low (hal_pwm.h) */
    hal_pwm_all_off();
    return;
  }
  for (c = 0; c < pwm.n; c++) {
    if ((pwm.levels & (1u << c)) && pwm.hi[c] < pwm.period && el >= pwm.hi[c]) set_level(c, 0);
  }
}

int posix_trace_open(const char *path) {
  trace = fopen(path, "w");
  if (trace == NULL) return -1;
  setvbuf(trace, NULL, _IOFBF, 1 << 16);
  return 0;
}

/* Called when the loop is about to wait: a reader of the file (hil) sees every edge so far. */
void posix_trace_flush(void) {
  if (trace != NULL && trace_dirty) fflush(trace);
  trace_dirty = 0;
}

void posix_trace_close(void) {
  if (trace != NULL) fclose(trace);
  trace = NULL;
}

/* ---- clock ---- */

uint32_t hal_ticks(void) { return posix_tick; }

/* ---- UART on a pseudo-terminal ---- */

static int pty_master = -1;
static int pty_slave = -1;
static uint8_t rx_ring[RX_CAP];
static size_t rx_head, rx_tail; /* free-running counters */
static uint8_t tx_ring[TX_CAP];
static size_t tx_head, tx_tail;
static uint32_t rx_dropped;

int posix_pty_open(const char *link_path) {
  struct termios tio;
  const char *name;
  pty_master = posix_openpt(O_RDWR | O_NOCTTY);
  if (pty_master < 0 || grantpt(pty_master) != 0 || unlockpt(pty_master) != 0) return -1;
  name = ptsname(pty_master);
  if (name == NULL) return -1;
  /* Keep our own slave fd open so the master never sees a hangup between host sessions. */
  pty_slave = open(name, O_RDWR | O_NOCTTY);
  if (pty_slave < 0) return -1;
  if (tcgetattr(pty_slave, &tio) == 0) {
    cfmakeraw(&tio);
    tcsetattr(pty_slave, TCSANOW, &tio);
  }
  fcntl(pty_master, F_SETFL, fcntl(pty_master, F_GETFL) | O_NONBLOCK);
  unlink(link_path);
  if (symlink(name, link_path) != 0) return -1;
  return 0;
}

int posix_pty_fd(void) { return pty_master; }
size_t posix_rx_used(void) { return rx_head - rx_tail; }
size_t posix_tx_used(void) { return tx_head - tx_tail; }

bool posix_io_pump(void) {
  bool moved = false;
  uint8_t buf[1024];
  ssize_t n;
  size_t i;
  if (pty_master < 0) return false;
  /* Like a UART: bytes arrive whether or not there is room; a full ring drops them. */
  while ((n = read(pty_master, buf, sizeof buf)) > 0) {
    moved = true;
    for (i = 0; i < (size_t)n; i++) {
      if (rx_head - rx_tail < RX_CAP) {
        rx_ring[rx_head++ % RX_CAP] = buf[i];
      } else {
        rx_dropped++;
      }
    }
  }
  while (tx_head != tx_tail) {
    const size_t off = tx_tail % TX_CAP;
    size_t len = tx_head - tx_tail;
    if (len > TX_CAP - off) len = TX_CAP - off;
    n = write(pty_master, tx_ring + off, len);
    if (n <= 0) break;
    tx_tail += (size_t)n;
    moved = true;
  }
  return moved;
}

size_t hal_uart_read(uint8_t *buf, size_t cap) {
  size_t n = 0;
  while (n < cap && rx_tail != rx_head) buf[n++] = rx_ring[rx_tail++ % RX_CAP];
  return n;
}

size_t hal_uart_write(const uint8_t *data, size_t len) {
  size_t n = 0;
  while (n < len && tx_head - tx_tail < TX_CAP) tx_ring[tx_head++ % TX_CAP] = data[n++];
  return n;
}

size_t hal_uart_tx_free(void) { return TX_CAP - (tx_head - tx_tail); }
size_t hal_uart_rx_capacity(void) { return RX_CAP; }
uint32_t hal_uart_rx_dropped(void) { return rx_dropped; }

/* ---- flash: a file mapped shared, so a killed process leaves exactly what was written ---- */

static uint8_t *flash;
static long cut_after = -1; /* bytes programmed before a simulated power cut, -1 = never */

int posix_flash_open(const char *path, long power_cut_after_bytes) {
  struct stat st;
  const size_t size = (size_t)SLOT_SIZE * HAL_FLASH_SLOTS;
  const int fd = open(path, O_RDWR | O_CREAT, 0644);
  cut_after = power_cut_after_bytes;
  if (fd < 0 || fstat(fd, &st) != 0) return -1;
  if ((size_t)st.st_size < size) { /* a new chip: erased */
    uint8_t ff[4096];
    size_t done = (size_t)st.st_size;
    memset(ff, 0xFF, sizeof ff);
    lseek(fd, st.st_size, SEEK_SET);
    while (done < size) {
      const size_t k = size - done < sizeof ff ? size - done : sizeof ff;
      if (write(fd, ff, k) != (ssize_t)k) return -1;
      done += k;
    }
  }
  flash = mmap(NULL, size, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  close(fd);
  return flash == MAP_FAILED ? -1 : 0;
}

uint32_t hal_flash_slot_size(void) { return SLOT_SIZE; }
const uint8_t *hal_flash_slot_ptr(uint8_t slot) { return flash + (size_t)slot * SLOT_SIZE; }

static void power_cut(void) {
  static const char msg[] = "sma_posix: simulated power cut\n";
  if (cut_after == 0) {
    if (write(2, msg, sizeof msg - 1)) {
    }
    _exit(75);
  }
  if (cut_after > 0) cut_after--;
}

bool hal_flash_erase(uint8_t slot) {
  uint8_t *p = flash + (size_t)slot * SLOT_SIZE;
  uint32_t i;
  if (slot >= HAL_FLASH_SLOTS) return false;
  for (i = 0; i < SLOT_SIZE; i++) {
    power_cut();
    p[i] = 0xFF;
  }
  return true;
}

bool hal_flash_write(uint8_t slot, uint32_t offset, const void *data, uint32_t len) {
  uint8_t *p = flash + (size_t)slot * SLOT_SIZE + offset;
  const uint8_t *d = data;
  uint32_t i;
  if (slot >= HAL_FLASH_SLOTS || (offset & 3u) || (len & 3u) || offset + len > SLOT_SIZE) {
    return false;
  }
  for (i = 0; i < len; i++) {
    power_cut();
    p[i] &= d[i]; /* flash programming only clears bits */
  }
  return memcmp(p, d, len) == 0;
}

/* ---- watchdog (real time, SIGALRM), reset reason, critical sections ---- */

static volatile sig_atomic_t wdt_kicked = 1;
static hal_reset_reason_t reset_reason = HAL_RESET_POWER_ON;

static void wdt_signal(int sig) {
  static const char msg[] = "sma_posix: watchdog reset: all channels off\n";
  (void)sig;
  /* Fires every timeout: expired if no kick since the previous signal (timeout..2x). */
  if (wdt_kicked) {
    wdt_kicked = 0;
    return;
  }
  hal_pwm_all_off();
  if (write(2, msg, sizeof msg - 1)) {
  }
  _exit(70);
}

void hal_wdt_start(uint32_t timeout_ms) {
  struct itimerval it;
  signal(SIGALRM, wdt_signal);
  memset(&it, 0, sizeof it);
  it.it_interval.tv_sec = timeout_ms / 1000u;
  it.it_interval.tv_usec = (timeout_ms % 1000u) * 1000u;
  it.it_value = it.it_interval;
  setitimer(ITIMER_REAL, &it, NULL);
}

void hal_wdt_kick(void) { wdt_kicked = 1; }

void posix_set_reset_reason(hal_reset_reason_t r) { reset_reason = r; }
hal_reset_reason_t hal_reset_reason(void) { return reset_reason; }

void hal_system_reset(void) {
  hal_pwm_all_off();
  fprintf(stderr, "sma_posix: software reset\n");
  exit(71);
}

/* One thread and no interrupts: the tick runs from the same loop, nothing to mask. */
uint32_t hal_critical_enter(void) { return 0; }
void hal_critical_exit(uint32_t state) { (void)state; }
