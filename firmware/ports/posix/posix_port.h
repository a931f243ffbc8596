/* posix port internals shared by main.c and hal_posix.c (not part of the hal). */
#ifndef SMA_POSIX_PORT_H
#define SMA_POSIX_PORT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hal_system.h"

/* Current board tick as the port sees it (set before each sma_fw_tick call). */
extern uint32_t posix_tick;

int posix_flash_open(const char *path, long power_cut_after_bytes);
int posix_pty_open(const char *link_path);
int posix_trace_open(const char *path);
void posix_trace_flush(void);
void posix_trace_close(void);
void posix_set_reset_reason(hal_reset_reason_t r);

/* Move bytes between the pty and the rx/tx rings; returns true if anything moved. */
bool posix_io_pump(void);
int posix_pty_fd(void);
size_t posix_rx_used(void);
size_t posix_tx_used(void);

/* After sma_fw_tick(n): on-times that ended at tick n go low; an unrenewed period ends. */
void posix_pwm_after_tick(uint32_t tick);

#endif
