/* The one fault path: every channel off, a latched reason, reported; left only by clear/reset. */
#ifndef SMA_FAULT_H
#define SMA_FAULT_H

#include <stdbool.h>
#include <stdint.h>

/*
 * Fault reasons (u8 on the wire, docs/spec/protocol.md). The guard's faults use the table
 * error codes of spec section 5; the others are the board's own, from 96 up.
 */
typedef enum {
  SMA_FAULT_NONE = 0,
  SMA_FAULT_DUTY = 19,        /* = SMA_E_DUTY */
  SMA_FAULT_CHANNELS_ON = 21, /* = SMA_E_CHANNELS_ON */
  SMA_FAULT_ON_TIME = 23,     /* = SMA_E_ON_TIME */
  SMA_FAULT_ESTOP = 96,       /* emergency stop command */
  SMA_FAULT_HEARTBEAT = 97,   /* heartbeat enabled and not received in time while running */
  SMA_FAULT_TIMING = 98,      /* a board tick was skipped or repeated while running */
  SMA_FAULT_LOOP_STALL = 99,  /* the main loop did not run for SMA_LOOP_STALL_TICKS */
  SMA_FAULT_WATCHDOG = 100    /* latched at boot after a watchdog reset */
} sma_fault_reason;

typedef struct {
  uint8_t reason;   /* sma_fault_reason of the FIRST fault since the last clear */
  int8_t channel;   /* its channel, -1 if none */
  uint32_t tick;    /* board tick it was raised at */
  uint16_t count;   /* faults raised since the last clear (saturating), later ones not latched */
  uint8_t reported; /* telemetry event emitted (set by the telemetry side) */
} sma_fault;

void sma_fault_init(sma_fault *f);

/*
 * Raise a fault: drives every channel off through hal_pwm_all_off() first, then latches
 * `reason` unless a fault is already latched (the first reason is the one that explains the
 * state). Returns true if this call latched it. Callable from tick and main-loop context (the
 * main loop calls it inside a critical section).
 */
bool sma_fault_raise(sma_fault *f, sma_fault_reason reason, int32_t channel, uint32_t tick);

/* Leave the fault state. Returns false (and changes nothing) if no fault was latched. */
bool sma_fault_clear(sma_fault *f);

static inline bool sma_fault_active(const sma_fault *f) { return f->reason != SMA_FAULT_NONE; }

/* Stable name of a reason ("ESTOP", "E_DUTY", ...). */
const char *sma_fault_name(uint8_t reason);

#endif
