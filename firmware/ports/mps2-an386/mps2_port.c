/* mps2-an386 port: vector table, 100 us tick from CMSDK timer 0, tick-driven PWM on GPIO,
   watchdog, reset reason, and the boot sequence of hal_system.h. */
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "cm_startup.h"
#include "cortexm.h"
#include "hal_clock.h"
#include "hal_flash.h"
#include "hal_pwm.h"
#include "hal_system.h"
#include "hal_uart.h"
#include "mps2_port.h"
#include "mps2_regs.h"
#include "semihost.h"
#include "sma/board.h"
#include "sma/firmware.h"

#define MPS2_UART_BAUD 115200u
#define MPS2_IRQ_COUNT 32u

/* ---------------------------------------------------------------- vectors */

/* Every IRQ defaults to the fault path; the three the port uses are then named (GNU range
   initialiser followed by overrides, which is what -Woverride-init would flag). */
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Woverride-init"
__attribute__((section(".isr_vector.irq"), used))
const cm_vector mps2_irq_vectors[MPS2_IRQ_COUNT] = {
    [0 ... MPS2_IRQ_COUNT - 1u] = cm_default_handler,
    [MPS2_UART0_RX_IRQ] = UART0RX_Handler,
    [MPS2_UART0_TX_IRQ] = UART0TX_Handler,
    [MPS2_TIMER0_IRQ] = TIMER0_Handler,
};
#pragma GCC diagnostic pop

/* ---------------------------------------------------------------- tick */

static sma_fw fw;
static volatile bool core_ticking;
static volatile uint32_t tick_now;

uint32_t hal_ticks(void) { return tick_now; }

void TIMER0_Handler(void) {
  TIMER_INT(MPS2_TIMER0) = 1u;
  const uint32_t n = tick_now + 1u;
  tick_now = n;
  mps2_pwm_tick_begin(n);
  if (core_ticking) sma_fw_tick(&fw, n);
  mps2_pwm_tick_end(n);
}

static void tick_init(uint16_t tick_us) {
  const uint32_t cycles = (MPS2_SYSCLK_HZ / 1000000u) * tick_us;
  TIMER_CTRL(MPS2_TIMER0) = 0u;
  TIMER_RELOAD(MPS2_TIMER0) = cycles - 1u;
  TIMER_VALUE(MPS2_TIMER0) = cycles - 1u;
  TIMER_INT(MPS2_TIMER0) = 1u;
  cm_nvic_priority(MPS2_TIMER0_IRQ, 0x80u);
  cm_nvic_clear_pending(MPS2_TIMER0_IRQ);
  TIMER_CTRL(MPS2_TIMER0) = TIMER_CTRL_EN | TIMER_CTRL_IRQEN;
  cm_nvic_enable(MPS2_TIMER0_IRQ);
}

/* A fault: coils are off already; the reset that follows reports as a watchdog-class reset so
   that the core latches a fault rather than booting as if nothing happened. */
void cm_port_fatal(uint32_t exception) {
  (void)exception;
  mps2_note_reset(HAL_RESET_WATCHDOG);
}

/* ---------------------------------------------------------------- boot */

/* Options from QEMU's semihosting command line: board=NAME flash=PATH. */
static char cmdline[256];
static const char *opt_board = "smadrive-22";
static const char *opt_flash = "smadrive-mps2-flash.bin";

static void parse_cmdline(void) {
  if (sh_get_cmdline(cmdline, sizeof cmdline) < 0) return;
  char *p = cmdline;
  while (*p) {
    while (*p == ' ') *p++ = '\0';
    char *word = p;
    while (*p && *p != ' ') p++;
    if (*p) *p++ = '\0';
    if (strncmp(word, "board=", 6) == 0) opt_board = word + 6;
    if (strncmp(word, "flash=", 6) == 0) opt_flash = word + 6;
  }
}

int main(void) {
  /* 1. coils off (already done first thing in Reset_Handler; again for the record). */
  hal_pwm_all_off();
  mps2_system_boot();

  parse_cmdline();
  const sma_board *board = sma_board_by_name(opt_board);
  if (board == NULL) board = sma_board_by_channels(22u);

  /* 2. tick timer (not yet calling the core), UART, flash. */
  tick_init(board->tick_us);
  mps2_uart_init(MPS2_UART_BAUD);
  (void)mps2_flash_init(opt_flash);

  /* 3. outputs and watchdog. */
  hal_pwm_init(board->channel_count);
  hal_wdt_start(SMA_WDT_TIMEOUT_MS);

  /* 4. the core, then its tick. */
  sma_fw_init(&fw, board, (uint8_t)hal_reset_reason());
  core_ticking = true;

  /* 5. main loop (busy: under -icount an idle WFI would race virtual time ahead). */
  for (;;) sma_fw_poll(&fw);
}
