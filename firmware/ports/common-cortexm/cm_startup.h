/* Hooks between the shared Cortex-M startup code and a port. */
#ifndef SMA_CM_STARTUP_H
#define SMA_CM_STARTUP_H

#include <stdint.h>

typedef void (*cm_vector)(void);

/* Word the reset handler fills the unused stack with (stack high-water measurement). */
#define CM_STACK_PAINT 0x57AC57ACu

/* Port: drive every channel pin low. Called first thing at reset and from fault handlers, so it
   must use peripheral registers and constants only (no .data/.bss, which may not be set up). */
void cm_port_pins_off_at_reset(void);

/* Port (weak, optional): an unclaimed exception `exception` (IPSR number) happened; the pins
   are already off. Returning resets the system. */
void cm_port_fatal(uint32_t exception);

/* Weak: called with main's return value before the reset that follows it. */
void cm_main_returned(int rc);

void Reset_Handler(void);
void cm_default_handler(void);

#endif
