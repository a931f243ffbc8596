/* The few C library functions the firmware needs, written here (no newlib on the target). */
#ifndef SMA_CM_LIBC_H
#define SMA_CM_LIBC_H

#include <stddef.h>

/* The standard names (memcpy, memset, memmove, memcmp, strlen) are defined in cm_libc.c for
   the compiler's own calls; this is the port's spelling. */
size_t cm_strlen(const char *s);

#endif
