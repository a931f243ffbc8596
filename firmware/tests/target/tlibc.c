/* The C library the host test files expect (stdio, stdlib, string, dirent, stat), written for
   the target test image over semihosting: no newlib code is linked, only its headers. */
#include <ctype.h>
#include <dirent.h>
#include <limits.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/reent.h>
#include <sys/stat.h>

#include "semihost.h"
#include "target_dirs.h"

/* ---------------------------------------------------------------- files */

typedef struct {
  int used;
  int console; /* stdout/stderr: buffered to the semihosting console */
  int fd;
  long pos;
  int eof;
  int err;
} tfile;

#define TL_FILES 8
static tfile tl_files[TL_FILES] = {{1, 1, -1, 0, 0, 0}, {1, 1, -1, 0, 0, 0}, {1, 1, -1, 0, 0, 0}};

/* newlib's stdout/stderr macros read these through _impure_ptr. */
static struct _reent tl_reent = {
    ._stdin = (__FILE *)&tl_files[0],
    ._stdout = (__FILE *)&tl_files[1],
    ._stderr = (__FILE *)&tl_files[2],
};
struct _reent *_impure_ptr = &tl_reent;
struct _reent *const _global_impure_ptr = &tl_reent;

static char tl_con[257];
static size_t tl_con_len;

static void con_flush(void) {
  if (tl_con_len == 0) return;
  tl_con[tl_con_len] = '\0';
  sh_write0(tl_con);
  tl_con_len = 0;
}

static void con_put(char c) {
  if (c == '\0') return;
  tl_con[tl_con_len++] = c;
  if (c == '\n' || tl_con_len == sizeof tl_con - 1u) con_flush();
}

FILE *fopen(const char *path, const char *mode) {
  int m, i, fd;
  int plus = strchr(mode, '+') != NULL;
  switch (mode[0]) {
    case 'r':
      m = plus ? 3 : 1;
      break;
    case 'w':
      m = plus ? 7 : 5;
      break;
    case 'a':
      m = plus ? 11 : 9;
      break;
    default:
      return NULL;
  }
  for (i = 3; i < TL_FILES && tl_files[i].used; i++) {
  }
  if (i == TL_FILES) return NULL;
  fd = sh_open(path, m);
  if (fd < 0) return NULL;
  tl_files[i] = (tfile){1, 0, fd, 0, 0, 0};
  if (mode[0] == 'a') {
    int n = sh_flen(fd);
    tl_files[i].pos = n > 0 ? n : 0;
  }
  return (FILE *)&tl_files[i];
}

int fclose(FILE *f) {
  tfile *t = (tfile *)f;
  if (t->console) {
    con_flush();
    return 0;
  }
  t->used = 0;
  return sh_close(t->fd) == 0 ? 0 : EOF;
}

size_t fread(void *buf, size_t size, size_t n, FILE *f) {
  tfile *t = (tfile *)f;
  size_t want = size * n, got;
  int left;
  if (t->console || want == 0) return 0;
  if (sh_seek(t->fd, (uint32_t)t->pos) != 0) {
    t->err = 1;
    return 0;
  }
  left = sh_read(t->fd, buf, want);
  if (left < 0) {
    t->err = 1;
    return 0;
  }
  got = want - (size_t)left;
  if (got < want) t->eof = 1;
  t->pos += (long)got;
  return size ? got / size : 0;
}

size_t fwrite(const void *buf, size_t size, size_t n, FILE *f) {
  tfile *t = (tfile *)f;
  size_t want = size * n, i;
  int left;
  if (t->console) {
    for (i = 0; i < want; i++) con_put(((const char *)buf)[i]);
    return n;
  }
  if (want == 0) return 0;
  if (sh_seek(t->fd, (uint32_t)t->pos) != 0) {
    t->err = 1;
    return 0;
  }
  left = sh_write(t->fd, buf, want);
  if (left < 0) left = (int)want;
  t->pos += (long)(want - (size_t)left);
  return size ? (want - (size_t)left) / size : 0;
}

int fseek(FILE *f, long off, int whence) {
  tfile *t = (tfile *)f;
  long base = 0;
  if (t->console) return -1;
  if (whence == SEEK_CUR) base = t->pos;
  if (whence == SEEK_END) {
    int n = sh_flen(t->fd);
    if (n < 0) return -1;
    base = n;
  }
  if (base + off < 0) return -1;
  t->pos = base + off;
  t->eof = 0;
  return 0;
}

long ftell(FILE *f) { return ((tfile *)f)->console ? -1L : ((tfile *)f)->pos; }
void rewind(FILE *f) { (void)fseek(f, 0, SEEK_SET); }
int(feof)(FILE *f) { return ((tfile *)f)->eof; }
int(ferror)(FILE *f) { return ((tfile *)f)->err; }
int fflush(FILE *f) {
  (void)f;
  con_flush();
  return 0;
}

int fgetc(FILE *f) {
  unsigned char c;
  return fread(&c, 1, 1, f) == 1 ? (int)c : EOF;
}
int(getc)(FILE *f) { return fgetc(f); }

char *fgets(char *s, int size, FILE *f) {
  int i = 0;
  while (i < size - 1) {
    int c = fgetc(f);
    if (c == EOF) break;
    s[i++] = (char)c;
    if (c == '\n') break;
  }
  if (i == 0) return NULL;
  s[i] = '\0';
  return s;
}

int fputc(int c, FILE *f) {
  unsigned char b = (unsigned char)c;
  return fwrite(&b, 1, 1, f) == 1 ? c : EOF;
}
int(putc)(int c, FILE *f) { return fputc(c, f); }
int(putchar)(int c) { return fputc(c, stdout); }
int fputs(const char *s, FILE *f) { return fwrite(s, 1, strlen(s), f) == strlen(s) ? 0 : EOF; }
int puts(const char *s) {
  fputs(s, stdout);
  return putchar('\n');
}

int remove(const char *path) {
  (void)path;
  return -1; /* SYS_REMOVE is not needed by the tests */
}

/* ---------------------------------------------------------------- formatting */

typedef struct {
  char *buf;
  size_t cap;
  size_t len;
  FILE *f;
} tsink;

static void sink_put(tsink *s, char c) {
  if (s->f != NULL) {
    fputc(c, s->f);
  } else if (s->len + 1u < s->cap) {
    s->buf[s->len] = c;
  }
  s->len++;
}

static void sink_pad(tsink *s, char c, int n) {
  while (n-- > 0) sink_put(s, c);
}

static int tvformat(tsink *s, const char *fmt, va_list ap) {
  for (; *fmt; fmt++) {
    int left = 0, zero = 0, plus = 0, space = 0, alt = 0, width = 0, prec = -1, lng = 0;
    char tmp[24];
    int n = 0, neg = 0;
    unsigned long long u = 0;
    const char *str;
    if (*fmt != '%') {
      sink_put(s, *fmt);
      continue;
    }
    for (fmt++;; fmt++) {
      if (*fmt == '-')
        left = 1;
      else if (*fmt == '0')
        zero = 1;
      else if (*fmt == '+')
        plus = 1;
      else if (*fmt == ' ')
        space = 1;
      else if (*fmt == '#')
        alt = 1;
      else
        break;
    }
    if (*fmt == '*') {
      width = va_arg(ap, int);
      if (width < 0) {
        left = 1;
        width = -width;
      }
      fmt++;
    } else {
      while (*fmt >= '0' && *fmt <= '9') width = width * 10 + (*fmt++ - '0');
    }
    if (*fmt == '.') {
      fmt++;
      prec = 0;
      if (*fmt == '*') {
        prec = va_arg(ap, int);
        fmt++;
      } else {
        while (*fmt >= '0' && *fmt <= '9') prec = prec * 10 + (*fmt++ - '0');
      }
    }
    for (;; fmt++) {
      if (*fmt == 'l')
        lng++;
      else if (*fmt == 'z' || *fmt == 't')
        lng = (sizeof(size_t) == 8) ? 2 : 1;
      else if (*fmt == 'j')
        lng = 2;
      else if (*fmt == 'h') {
      } else
        break;
    }
    switch (*fmt) {
      case 'd':
      case 'i': {
        long long v = lng >= 2   ? va_arg(ap, long long)
                      : lng == 1 ? va_arg(ap, long)
                                 : va_arg(ap, int);
        neg = v < 0;
        u = neg ? 0ull - (unsigned long long)v : (unsigned long long)v;
        goto number10;
      }
      case 'u':
        u = lng >= 2   ? va_arg(ap, unsigned long long)
            : lng == 1 ? va_arg(ap, unsigned long)
                       : va_arg(ap, unsigned);
      number10:
        do {
          tmp[n++] = (char)('0' + u % 10u);
          u /= 10u;
        } while (u);
        goto emit;
      case 'x':
      case 'X':
      case 'o':
      case 'p': {
        const char *dig = *fmt == 'X' ? "0123456789ABCDEF" : "0123456789abcdef";
        unsigned base = *fmt == 'o' ? 8u : 16u;
        if (*fmt == 'p') {
          u = (uintptr_t)va_arg(ap, void *);
          alt = 1;
        } else {
          u = lng >= 2   ? va_arg(ap, unsigned long long)
              : lng == 1 ? va_arg(ap, unsigned long)
                         : va_arg(ap, unsigned);
        }
        do {
          tmp[n++] = dig[u % base];
          u /= base;
        } while (u);
        if (alt && base == 16u) {
          tmp[n++] = *fmt == 'X' ? 'X' : 'x';
          tmp[n++] = '0';
        }
      }
      emit : {
        int digits = n, sign = neg || plus || space;
        int zeros = prec > digits ? prec - digits : 0;
        int pad = width - digits - zeros - sign;
        if (zero && !left && prec < 0) {
          zeros += pad > 0 ? pad : 0;
          pad = 0;
        }
        if (!left) sink_pad(s, ' ', pad);
        if (sign) sink_put(s, neg ? '-' : plus ? '+' : ' ');
        sink_pad(s, '0', zeros);
        while (n) sink_put(s, tmp[--n]);
        if (left) sink_pad(s, ' ', pad);
        break;
      }
      case 'c':
        if (!left) sink_pad(s, ' ', width - 1);
        sink_put(s, (char)va_arg(ap, int));
        if (left) sink_pad(s, ' ', width - 1);
        break;
      case 's': {
        int len = 0;
        str = va_arg(ap, const char *);
        if (str == NULL) str = "(null)";
        while (str[len] && (prec < 0 || len < prec)) len++;
        if (!left) sink_pad(s, ' ', width - len);
        for (n = 0; n < len; n++) sink_put(s, str[n]);
        if (left) sink_pad(s, ' ', width - len);
        break;
      }
      case 'f':
      case 'g':
      case 'e':
        (void)va_arg(ap, double); /* the core is integer-only; no float formatting here */
        sink_put(s, '?');
        break;
      case '%':
        sink_put(s, '%');
        break;
      default:
        sink_put(s, '%');
        if (*fmt)
          sink_put(s, *fmt);
        else
          fmt--;
        break;
    }
  }
  return (int)s->len;
}

int vsnprintf(char *buf, size_t cap, const char *fmt, va_list ap) {
  tsink s = {buf, cap, 0, NULL};
  int n = tvformat(&s, fmt, ap);
  if (cap) buf[s.len < cap ? s.len : cap - 1u] = '\0';
  return n;
}

int snprintf(char *buf, size_t cap, const char *fmt, ...) {
  va_list ap;
  int n;
  va_start(ap, fmt);
  n = vsnprintf(buf, cap, fmt, ap);
  va_end(ap);
  return n;
}

int sprintf(char *buf, const char *fmt, ...) {
  va_list ap;
  int n;
  va_start(ap, fmt);
  n = vsnprintf(buf, (size_t)INT_MAX, fmt, ap);
  va_end(ap);
  return n;
}

int vfprintf(FILE *f, const char *fmt, va_list ap) {
  tsink s = {NULL, 0, 0, f};
  return tvformat(&s, fmt, ap);
}

int fprintf(FILE *f, const char *fmt, ...) {
  va_list ap;
  int n;
  va_start(ap, fmt);
  n = vfprintf(f, fmt, ap);
  va_end(ap);
  return n;
}

int vprintf(const char *fmt, va_list ap) { return vfprintf(stdout, fmt, ap); }

int printf(const char *fmt, ...) {
  va_list ap;
  int n;
  va_start(ap, fmt);
  n = vfprintf(stdout, fmt, ap);
  va_end(ap);
  return n;
}

/* ---------------------------------------------------------------- heap */

/* First-fit free list with coalescing over the linker's heap region. */
typedef struct tblock {
  size_t size; /* bytes after this header */
  struct tblock *next;
} tblock;

extern uint8_t _heap_start[], _heap_end[];
static tblock *tl_free;
static int tl_heap_ready;

static void heap_init(void) {
  uintptr_t a = ((uintptr_t)_heap_start + 7u) & ~(uintptr_t)7u;
  tl_free = (tblock *)a;
  tl_free->size = (size_t)((uintptr_t)_heap_end - a) - sizeof(tblock);
  tl_free->next = NULL;
  tl_heap_ready = 1;
}

void *malloc(size_t n) {
  tblock **pp, *b;
  if (!tl_heap_ready) heap_init();
  n = (n + 7u) & ~(size_t)7u;
  if (n == 0) n = 8;
  for (pp = &tl_free; (b = *pp) != NULL; pp = &b->next) {
    if (b->size < n) continue;
    if (b->size >= n + sizeof(tblock) + 8u) {
      tblock *rest = (tblock *)((uint8_t *)(b + 1) + n);
      rest->size = b->size - n - sizeof(tblock);
      rest->next = b->next;
      b->size = n;
      *pp = rest;
    } else {
      *pp = b->next;
    }
    return b + 1;
  }
  return NULL;
}

void free(void *p) {
  tblock *b, *prev = NULL, *cur;
  if (p == NULL) return;
  b = (tblock *)p - 1;
  for (cur = tl_free; cur != NULL && cur < b; prev = cur, cur = cur->next) {
  }
  b->next = cur;
  if (prev)
    prev->next = b;
  else
    tl_free = b;
  if (cur && (uint8_t *)(b + 1) + b->size == (uint8_t *)cur) {
    b->size += sizeof(tblock) + cur->size;
    b->next = cur->next;
  }
  if (prev && (uint8_t *)(prev + 1) + prev->size == (uint8_t *)b) {
    prev->size += sizeof(tblock) + b->size;
    prev->next = b->next;
  }
}

void *calloc(size_t n, size_t size) {
  void *p;
  if (size && n > SIZE_MAX / size) return NULL;
  p = malloc(n * size);
  if (p) memset(p, 0, n * size);
  return p;
}

void *realloc(void *p, size_t n) {
  void *q;
  size_t old;
  if (p == NULL) return malloc(n);
  old = ((tblock *)p - 1)->size;
  if (n <= old) return p;
  q = malloc(n);
  if (q == NULL) return NULL;
  memcpy(q, p, old);
  free(p);
  return q;
}

/* ---------------------------------------------------------------- stdlib */

void exit(int code) {
  con_flush();
  sh_exit(code);
}

void abort(void) {
  con_flush();
  sh_write0("abort()\n");
  sh_exit(134);
}

void __assert_func(const char *file, int line, const char *fn, const char *expr) {
  printf("assertion \"%s\" failed: %s:%d (%s)\n", expr, file, line, fn ? fn : "");
  abort();
}

static void swap_bytes(uint8_t *a, uint8_t *b, size_t n) {
  while (n--) {
    uint8_t t = *a;
    *a++ = *b;
    *b++ = t;
  }
}

void qsort(void *base, size_t n, size_t size, int (*cmp)(const void *, const void *)) {
  /* Insertion sort: stable and small; the tests sort tens of names. */
  uint8_t *b = base;
  size_t i, j;
  for (i = 1; i < n; i++) {
    for (j = i; j > 0 && cmp(b + (j - 1u) * size, b + j * size) > 0; j--) {
      swap_bytes(b + (j - 1u) * size, b + j * size, size);
    }
  }
}

void *bsearch(const void *key, const void *base, size_t n, size_t size,
              int (*cmp)(const void *, const void *)) {
  size_t lo = 0, hi = n;
  while (lo < hi) {
    size_t mid = lo + (hi - lo) / 2u;
    const void *p = (const uint8_t *)base + mid * size;
    int c = cmp(key, p);
    if (c == 0) return (void *)(uintptr_t)p;
    if (c < 0)
      hi = mid;
    else
      lo = mid + 1u;
  }
  return NULL;
}

static int digit_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'z') return c - 'a' + 10;
  if (c >= 'A' && c <= 'Z') return c - 'A' + 10;
  return 99;
}

unsigned long long strtoull(const char *s, char **end, int base) {
  const char *p = s;
  unsigned long long v = 0;
  int neg = 0, any = 0;
  while (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r') p++;
  if (*p == '+' || *p == '-') neg = *p++ == '-';
  if ((base == 0 || base == 16) && p[0] == '0' && (p[1] == 'x' || p[1] == 'X')) {
    p += 2;
    base = 16;
  } else if (base == 0) {
    base = p[0] == '0' ? 8 : 10;
  }
  while (digit_value(*p) < base) {
    v = v * (unsigned)base + (unsigned)digit_value(*p++);
    any = 1;
  }
  if (end) *end = (char *)(uintptr_t)(any ? p : s);
  return neg ? 0ull - v : v;
}

long long strtoll(const char *s, char **end, int base) { return (long long)strtoull(s, end, base); }
unsigned long strtoul(const char *s, char **end, int base) {
  return (unsigned long)strtoull(s, end, base);
}
long strtol(const char *s, char **end, int base) { return (long)strtoull(s, end, base); }
int atoi(const char *s) { return (int)strtol(s, NULL, 10); }
long atol(const char *s) { return strtol(s, NULL, 10); }
int abs(int v) { return v < 0 ? -v : v; }
long labs(long v) { return v < 0 ? -v : v; }
long long llabs(long long v) { return v < 0 ? -v : v; }

static unsigned long tl_rand_state = 1;
int rand(void) {
  tl_rand_state = tl_rand_state * 1103515245ul + 12345ul;
  return (int)((tl_rand_state >> 16) & 0x7FFF);
}
void srand(unsigned seed) { tl_rand_state = seed; }

/* ---------------------------------------------------------------- string */

char *strchr(const char *s, int c) {
  for (;; s++) {
    if (*s == (char)c) return (char *)(uintptr_t)s;
    if (*s == '\0') return NULL;
  }
}

char *strrchr(const char *s, int c) {
  const char *r = NULL;
  for (;; s++) {
    if (*s == (char)c) r = s;
    if (*s == '\0') return (char *)(uintptr_t)r;
  }
}

char *strstr(const char *h, const char *n) {
  size_t nl = strlen(n);
  for (; *h; h++) {
    if (strncmp(h, n, nl) == 0) return (char *)(uintptr_t)h;
  }
  return nl == 0 ? (char *)(uintptr_t)h : NULL;
}

void *memchr(const void *s, int c, size_t n) {
  const uint8_t *p = s;
  for (; n; n--, p++) {
    if (*p == (uint8_t)c) return (void *)(uintptr_t)p;
  }
  return NULL;
}

char *strcpy(char *d, const char *s) {
  char *r = d;
  while ((*d++ = *s++) != '\0') {
  }
  return r;
}

char *strncpy(char *d, const char *s, size_t n) {
  size_t i = 0;
  for (; i < n && s[i]; i++) d[i] = s[i];
  for (; i < n; i++) d[i] = '\0';
  return d;
}

char *strcat(char *d, const char *s) {
  strcpy(d + strlen(d), s);
  return d;
}

char *strncat(char *d, const char *s, size_t n) {
  char *e = d + strlen(d);
  while (n-- && *s) *e++ = *s++;
  *e = '\0';
  return d;
}

size_t strnlen(const char *s, size_t n) {
  size_t i = 0;
  while (i < n && s[i]) i++;
  return i;
}

size_t strspn(const char *s, const char *accept) {
  size_t i = 0;
  while (s[i] && strchr(accept, s[i])) i++;
  return i;
}

size_t strcspn(const char *s, const char *reject) {
  size_t i = 0;
  while (s[i] && !strchr(reject, s[i])) i++;
  return i;
}

char *strdup(const char *s) {
  size_t n = strlen(s) + 1u;
  char *d = malloc(n);
  if (d) memcpy(d, s, n);
  return d;
}

/* newlib's <ctype.h> macros index this table (offset by one so that EOF maps to entry 0). */
#define TL_R(a, b) [1 + (a)... 1 + (b)]
const char _ctype_[1 + 256] = {
    TL_R(0, 8) = 040,           TL_R('\t', '\r') = 040 | 010,
    TL_R(14, 31) = 040,         [1 + ' '] = 010 | 0200,
    TL_R('!', '/') = 020,       TL_R('0', '9') = 04,
    TL_R(':', '@') = 020,       TL_R('A', 'F') = 01 | 0100,
    TL_R('G', 'Z') = 01,        TL_R('[', '`') = 020,
    TL_R('a', 'f') = 02 | 0100, TL_R('g', 'z') = 02,
    TL_R('{', '~') = 020,       [1 + 127] = 040,
};

/* ---------------------------------------------------------------- directories and stat */

struct tdir {
  int used;
  size_t next;
  size_t plen;
  char path[512];
  struct dirent ent;
};

/* A few at once: listings nest (a listing opens each entry to see whether it is a directory). */
#define TL_DIRS 4
static struct tdir tl_dir_pool[TL_DIRS];

static size_t trimmed_len(const char *p) {
  size_t n = strlen(p);
  while (n > 1u && p[n - 1u] == '/') n--;
  return n;
}

/* Is `path` one of the directories the build recorded? */
static int known_dir(const char *path) {
  size_t i, n = trimmed_len(path);
  for (i = 0; i < tl_dir_count; i++) {
    if (strlen(tl_dirs[i]) == n && strncmp(tl_dirs[i], path, n) == 0) return 1;
  }
  return 0;
}

DIR *opendir(const char *path) {
  size_t n = trimmed_len(path), i;
  struct tdir *d = NULL;
  for (i = 0; i < TL_DIRS && d == NULL; i++) {
    if (!tl_dir_pool[i].used) d = &tl_dir_pool[i];
  }
  if (d == NULL || n >= sizeof d->path || !known_dir(path)) return NULL;
  memcpy(d->path, path, n);
  d->path[n] = '\0';
  d->plen = n;
  d->next = 0;
  d->used = 1;
  return d;
}

/* Children of the directory: recorded directories one level below it. Files are not listed
   (the tests list vector directories and open files by name). */
struct dirent *readdir(DIR *d) {
  for (; d->next < tl_dir_count; d->next++) {
    const char *p = tl_dirs[d->next];
    if (strncmp(p, d->path, d->plen) == 0 && p[d->plen] == '/' &&
        strchr(p + d->plen + 1u, '/') == NULL && strlen(p + d->plen + 1u) < sizeof d->ent.d_name) {
      strcpy(d->ent.d_name, p + d->plen + 1u);
      d->next++;
      return &d->ent;
    }
  }
  return NULL;
}

int closedir(DIR *d) {
  d->used = 0;
  return 0;
}

int stat(const char *path, struct stat *st) {
  int fd;
  memset(st, 0, sizeof *st);
  if (known_dir(path)) {
    st->st_mode = S_IFDIR | 0755;
    return 0;
  }
  fd = sh_open(path, SH_MODE_RB);
  if (fd < 0) return -1;
  st->st_mode = S_IFREG | 0644;
  st->st_size = sh_flen(fd);
  (void)sh_close(fd);
  return 0;
}
