/* The one fault path: all channels off first, then latch the first reason until cleared. */
#include "sma/fault.h"

#include "hal_pwm.h"

void sma_fault_init(sma_fault *f) {
  f->reason = SMA_FAULT_NONE;
  f->channel = -1;
  f->tick = 0;
  f->count = 0;
  f->reported = 0;
}

bool sma_fault_raise(sma_fault *f, sma_fault_reason reason, int32_t channel, uint32_t tick) {
  /* Outputs first: whatever else fails below, the coils are already off. */
  hal_pwm_all_off();
  if (f->count != 0xFFFFu) f->count++;
  if (f->reason != SMA_FAULT_NONE || reason == SMA_FAULT_NONE) return false;
  f->reason = (uint8_t)reason;
  f->channel = (int8_t)(channel < 0 || channel > 127 ? -1 : channel);
  f->tick = tick;
  f->reported = 0;
  return true;
}

bool sma_fault_clear(sma_fault *f) {
  if (f->reason == SMA_FAULT_NONE) return false;
  sma_fault_init(f);
  return true;
}

const char *sma_fault_name(uint8_t reason) {
  switch (reason) {
    case SMA_FAULT_NONE:
      return "NONE";
    case SMA_FAULT_DUTY:
      return "E_DUTY";
    case SMA_FAULT_CHANNELS_ON:
      return "E_CHANNELS_ON";
    case SMA_FAULT_ON_TIME:
      return "E_ON_TIME";
    case SMA_FAULT_ESTOP:
      return "ESTOP";
    case SMA_FAULT_HEARTBEAT:
      return "HEARTBEAT_LOST";
    case SMA_FAULT_TIMING:
      return "TIMING";
    case SMA_FAULT_LOOP_STALL:
      return "LOOP_STALL";
    case SMA_FAULT_WATCHDOG:
      return "WATCHDOG";
    default:
      return "UNKNOWN";
  }
}
