/* ARM semihosting via BKPT 0xAB: what QEMU's -semihosting-config implements for M-profile. */
#include "semihost.h"

#include "cm_libc.h"
#include "cm_startup.h"

enum {
  SYS_OPEN = 0x01,
  SYS_CLOSE = 0x02,
  SYS_WRITEC = 0x03,
  SYS_WRITE0 = 0x04,
  SYS_WRITE = 0x05,
  SYS_READ = 0x06,
  SYS_SEEK = 0x0A,
  SYS_FLEN = 0x0C,
  SYS_GET_CMDLINE = 0x15,
  SYS_EXIT = 0x18,
  SYS_EXIT_EXTENDED = 0x20,
};

#define ADP_STOPPED_APPLICATION_EXIT 0x20026u
#define ADP_STOPPED_RUN_TIME_ERROR 0x20023u

static int sh_call(uint32_t op, const void *arg) {
  register uint32_t r0 __asm("r0") = op;
  register const void *r1 __asm("r1") = arg;
  __asm volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return (int)r0;
}

void sh_write0(const char *s) { (void)sh_call(SYS_WRITE0, s); }

void sh_writec(char c) { (void)sh_call(SYS_WRITEC, &c); }

void sh_exit(int code) {
  const uint32_t block[2] = {ADP_STOPPED_APPLICATION_EXIT, (uint32_t)code};
  (void)sh_call(SYS_EXIT_EXTENDED, block);
  /* A host without the extended call: plain SYS_EXIT still tells success from failure. */
  (void)sh_call(SYS_EXIT, (const void *)(uintptr_t)(code == 0 ? ADP_STOPPED_APPLICATION_EXIT
                                                              : ADP_STOPPED_RUN_TIME_ERROR));
  for (;;) {
  }
}

int sh_open(const char *path, int mode) {
  const uint32_t block[3] = {(uint32_t)(uintptr_t)path, (uint32_t)mode, (uint32_t)cm_strlen(path)};
  return sh_call(SYS_OPEN, block);
}

int sh_close(int fd) {
  const uint32_t block[1] = {(uint32_t)fd};
  return sh_call(SYS_CLOSE, block);
}

int sh_write(int fd, const void *buf, size_t len) {
  const uint32_t block[3] = {(uint32_t)fd, (uint32_t)(uintptr_t)buf, (uint32_t)len};
  return sh_call(SYS_WRITE, block);
}

int sh_read(int fd, void *buf, size_t len) {
  const uint32_t block[3] = {(uint32_t)fd, (uint32_t)(uintptr_t)buf, (uint32_t)len};
  return sh_call(SYS_READ, block);
}

int sh_seek(int fd, uint32_t pos) {
  const uint32_t block[2] = {(uint32_t)fd, pos};
  return sh_call(SYS_SEEK, block);
}

int sh_flen(int fd) {
  const uint32_t block[1] = {(uint32_t)fd};
  return sh_call(SYS_FLEN, block);
}

int sh_get_cmdline(char *buf, size_t cap) {
  uint32_t block[2] = {(uint32_t)(uintptr_t)buf, (uint32_t)cap};
  if (cap == 0u) return -1;
  buf[0] = '\0';
  if (sh_call(SYS_GET_CMDLINE, block) != 0) return -1;
  if (block[1] < cap) buf[block[1]] = '\0';
  buf[cap - 1u] = '\0';
  return (int)block[1];
}

void sh_write_u32(uint32_t v) {
  char buf[11];
  int i = 10;
  buf[i] = '\0';
  do {
    buf[--i] = (char)('0' + v % 10u);
    v /= 10u;
  } while (v != 0u);
  sh_write0(&buf[i]);
}

void sh_write_hex32(uint32_t v) {
  static const char digits[] = "0123456789ABCDEF";
  char buf[11] = "0x";
  for (int i = 0; i < 8; i++) buf[2 + i] = digits[(v >> (28 - 4 * i)) & 0xFu];
  buf[10] = '\0';
  sh_write0(buf);
}

/*
 * Semihosting without a host: a BKPT 0xAB with no debugger (QEMU run without
 * -semihosting-config, a board without a probe) escalates to HardFault. This
 * handler, linked only into images that use semihosting, makes such a call return -1 instead,
 * so the firmware runs on (the mps2 flash then lives in RAM only). Any other fault goes on to
 * the default fault path.
 */
void HardFault_Handler(void) __attribute__((naked));
void sh_hardfault(uint32_t *frame) __attribute__((used));

void HardFault_Handler(void) {
  __asm volatile(
      "tst lr, #4\n"
      "ite eq\n"
      "mrseq r0, msp\n"
      "mrsne r0, psp\n"
      "b sh_hardfault\n");
}

#define SCB_HFSR (*(volatile uint32_t *)0xE000ED2Cu)
#define HFSR_DEBUGEVT (1u << 31)

void sh_hardfault(uint32_t *frame) {
  const uint32_t pc = frame[6];
  /* The stacked PC at a semihosting BKPT identifies the case (QEMU does not set DEBUGEVT). */
  if (*(const volatile uint16_t *)(uintptr_t)pc == 0xBEABu) {
    SCB_HFSR = HFSR_DEBUGEVT; /* write 1 to clear, if set */
    frame[6] = pc + 2u;       /* resume after the BKPT */
    frame[0] = 0xFFFFFFFFu;   /* r0: the call failed */
    return;
  }
  cm_default_handler();
}
