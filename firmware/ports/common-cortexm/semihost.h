/* ARM semihosting calls (console, exit code, host files), for QEMU and debug probes only. */
#ifndef SMA_SEMIHOST_H
#define SMA_SEMIHOST_H

#include <stddef.h>
#include <stdint.h>

/* SYS_OPEN modes (semihosting spec: index into the fopen mode list). */
#define SH_MODE_RB 1
#define SH_MODE_RPB 3 /* "r+b": read/write, must exist */
#define SH_MODE_WB 5
#define SH_MODE_WPB 7 /* "w+b": read/write, truncate or create */

void sh_write0(const char *s);
void sh_writec(char c);
/* Exit the emulator with `code` as its process exit status. */
void sh_exit(int code) __attribute__((noreturn));

/* Host file I/O. Return -1 on failure (open/seek/flen/close) or bytes NOT transferred (read,
   write), as the semihosting calls do. */
int sh_open(const char *path, int mode);
int sh_close(int fd);
int sh_write(int fd, const void *buf, size_t len);
int sh_read(int fd, void *buf, size_t len);
int sh_seek(int fd, uint32_t pos);
int sh_flen(int fd);

/* The command line QEMU passes (-semihosting-config arg=...), NUL-terminated in buf; returns
   its length or -1. */
int sh_get_cmdline(char *buf, size_t cap);

/* Small formatted output helpers for the console (no printf on the target). */
void sh_write_u32(uint32_t v);
void sh_write_hex32(uint32_t v);

#endif
