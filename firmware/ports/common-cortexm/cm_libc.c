/* memcpy/memset/memmove/memcmp/strlen for -nostdlib images: the compiler emits calls to them. */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "cm_libc.h"

/* Without this, GCC would recognise these loops as memcpy/memset and call itself. */
#pragma GCC optimize("no-tree-loop-distribute-patterns")

void *memcpy(void *restrict dst, const void *restrict src, size_t n) {
  uint8_t *d = dst;
  const uint8_t *s = src;
  /* Word copy when both are aligned: tables and frames are copied in kilobytes. */
  if ((((uintptr_t)d | (uintptr_t)s) & 3u) == 0u) {
    for (; n >= 4u; n -= 4u, d += 4, s += 4)
      *(uint32_t *)(void *)d = *(const uint32_t *)(const void *)s;
  }
  while (n--) *d++ = *s++;
  return dst;
}

void *memmove(void *dst, const void *src, size_t n) {
  uint8_t *d = dst;
  const uint8_t *s = src;
  if (d == s || n == 0u) return dst;
  if (d < s || d >= s + n) {
    while (n--) *d++ = *s++;
  } else {
    d += n;
    s += n;
    while (n--) *--d = *--s;
  }
  return dst;
}

void *memset(void *dst, int c, size_t n) {
  uint8_t *d = dst;
  while (n--) *d++ = (uint8_t)c;
  return dst;
}

int memcmp(const void *a, const void *b, size_t n) {
  const uint8_t *x = a;
  const uint8_t *y = b;
  for (; n; n--, x++, y++) {
    if (*x != *y) return (int)*x - (int)*y;
  }
  return 0;
}

size_t strlen(const char *s) {
  const char *p = s;
  while (*p) p++;
  return (size_t)(p - s);
}

int strcmp(const char *a, const char *b) {
  while (*a && *a == *b) {
    a++;
    b++;
  }
  return (int)(unsigned char)*a - (int)(unsigned char)*b;
}

int strncmp(const char *a, const char *b, size_t n) {
  for (; n; n--, a++, b++) {
    if (*a != *b || *a == '\0') return (int)(unsigned char)*a - (int)(unsigned char)*b;
  }
  return 0;
}

size_t cm_strlen(const char *s) { return strlen(s); }
