/* Internals shared by the mps2-an386 port's files. */
#ifndef SMA_MPS2_PORT_H
#define SMA_MPS2_PORT_H

#include <stdbool.h>
#include <stdint.h>

#include "hal_system.h"

void mps2_uart_init(uint32_t baud);
void UART0RX_Handler(void);
void UART0TX_Handler(void);
void TIMER0_Handler(void);

/* Tick-driven PWM (mps2_pwm.c): around the core's tick n, in the tick interrupt. */
void mps2_pwm_tick_begin(uint32_t n);
void mps2_pwm_tick_end(uint32_t n);

/* System (mps2_system.c): read the reset note once at boot; leave one before resetting. */
void mps2_system_boot(void);
void mps2_note_reset(hal_reset_reason_t r);

/* Open (or create, erased) the host file behind the flash slots; false: RAM only. */
bool mps2_flash_init(const char *path);

#endif
