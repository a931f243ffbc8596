/* Shared by the C fuzz targets: a check that aborts with a message, and error-code rules. */
#ifndef SMA_FUZZ_COMMON_H
#define SMA_FUZZ_COMMON_H

#include <setjmp.h>
#include <stdio.h>
#include <stdlib.h>

#include "sma/table.h"

/* Not assert(): it must also fire in release builds, and say which property broke. */
#define FUZZ_CHECK(cond, ...)                                                             \
  do {                                                                                    \
    if (!(cond)) {                                                                        \
      fprintf(stderr, "fuzz: property failed at %s:%d: %s: ", __FILE__, __LINE__, #cond); \
      fprintf(stderr, __VA_ARGS__);                                                       \
      fprintf(stderr, "\n");                                                              \
      abort();                                                                            \
    }                                                                                     \
  } while (0)

/* Codes the run check reports (pattern-table.md 4.2, 4.3): they carry no byte offset. */
static inline int fuzz_is_run_check_code(sma_err e) {
  return e == SMA_E_COOLDOWN || e == SMA_E_ON_TIME || e == SMA_E_BUDGET || e == SMA_E_THERMAL ||
         e == SMA_E_NOT_STEADY;
}

/*
 * Bounded time per input. A table whose run check needs millions of periods to settle is
 * legal (pattern-table.md 4.3, E_NOT_STEADY at 2^22) but takes seconds under the sanitizers;
 * a fuzzer that keeps finding such tables does little else. Validation calls its poll hook
 * (the board's watchdog kick) every SMA_VALIDATE_POLL_PERIODS periods: after FUZZ_MAX_POLLS
 * of them (FUZZ_MAX_PERIODS periods) the input is abandoned (longjmp back to the target,
 * nothing checked, nothing kept). The 2^22 bound itself is covered by the golden vectors
 * not_steady and not_steady_by_one.
 */
#define FUZZ_MAX_PERIODS 49152u /* about 50 000 periods of run check per input */
#define FUZZ_MAX_POLLS (FUZZ_MAX_PERIODS / SMA_VALIDATE_POLL_PERIODS)
static jmp_buf fuzz_escape;
static unsigned fuzz_polls;
static int fuzz_bounded;
static inline void fuzz_poll_hook(void) {
  if (fuzz_bounded && ++fuzz_polls > FUZZ_MAX_POLLS) longjmp(fuzz_escape, 1);
}

/* A reply status the protocol documents (protocol.md section 8). */
static inline int fuzz_is_documented_status(unsigned s) {
  return s == 0u || (s >= 1u && s < (unsigned)SMA_E__COUNT) || (s >= 64u && s <= 79u);
}

#endif
