/* MPS2 AN386 peripheral registers used by the port (CMSDK APB UART/timer/watchdog, AHB GPIO),
   from the AN386 memory map and the CMSDK technical reference; addresses as QEMU 7.2 maps them. */
#ifndef SMA_MPS2_REGS_H
#define SMA_MPS2_REGS_H

#include <stdint.h>

#define MPS2_REG(addr) (*(volatile uint32_t *)(addr))

/* Every APB peripheral of the FPGA image runs on the 25 MHz SYSCLK. */
#define MPS2_SYSCLK_HZ 25000000u

/* CMSDK APB timer 0 (IRQ 8): counts VALUE down at SYSCLK, interrupts at 0, reloads RELOAD, so
   the period is RELOAD + 1 cycles. */
#define MPS2_TIMER0 0x40000000u
#define MPS2_TIMER0_IRQ 8u
#define TIMER_CTRL(b) MPS2_REG((b) + 0x000u)
#define TIMER_VALUE(b) MPS2_REG((b) + 0x004u)
#define TIMER_RELOAD(b) MPS2_REG((b) + 0x008u)
#define TIMER_INT(b) MPS2_REG((b) + 0x00Cu) /* read: status, write 1: clear */
#define TIMER_CTRL_EN (1u << 0)
#define TIMER_CTRL_IRQEN (1u << 3)

/* CMSDK APB UART 0: RX interrupt IRQ 0, TX interrupt IRQ 1, 1-byte buffers each way. */
#define MPS2_UART0 0x40004000u
#define MPS2_UART0_RX_IRQ 0u
#define MPS2_UART0_TX_IRQ 1u
#define UART_DATA(b) MPS2_REG((b) + 0x000u)
#define UART_STATE(b) MPS2_REG((b) + 0x004u)
#define UART_CTRL(b) MPS2_REG((b) + 0x008u)
#define UART_INT(b) MPS2_REG((b) + 0x00Cu) /* read: status, write 1: clear */
#define UART_BAUDDIV(b) MPS2_REG((b) + 0x010u)
#define UART_STATE_TXFULL (1u << 0)
#define UART_STATE_RXFULL (1u << 1)
#define UART_STATE_TXOVR (1u << 2)
#define UART_STATE_RXOVR (1u << 3)
#define UART_CTRL_TXEN (1u << 0)
#define UART_CTRL_RXEN (1u << 1)
#define UART_CTRL_TXIRQEN (1u << 2)
#define UART_CTRL_RXIRQEN (1u << 3)
#define UART_INT_TX (1u << 0)
#define UART_INT_RX (1u << 1)

/* CMSDK APB watchdog (first expiry: NMI if INTEN; second: reset if RESEN). Writes need the
   lock register unlocked. Writing INTCLR clears the interrupt and reloads the counter. */
#define MPS2_WDOG 0x40008000u
#define WDOG_LOAD MPS2_REG(MPS2_WDOG + 0x000u)
#define WDOG_VALUE MPS2_REG(MPS2_WDOG + 0x004u)
#define WDOG_CTRL MPS2_REG(MPS2_WDOG + 0x008u)
#define WDOG_INTCLR MPS2_REG(MPS2_WDOG + 0x00Cu)
#define WDOG_LOCK MPS2_REG(MPS2_WDOG + 0xC00u)
#define WDOG_CTRL_INTEN (1u << 0)
#define WDOG_CTRL_RESEN (1u << 1)
#define WDOG_UNLOCK_KEY 0x1ACCE551u

/* CMSDK AHB GPIO 0 and 1 (16 pins each): the coil outputs, channels 0-15 on GPIO0 and 16-21
   on GPIO1. QEMU 7.2 leaves these unimplemented (writes ignored), so the port also keeps the
   levels itself; on an FPGA board they are the expansion header pins. */
#define MPS2_GPIO0 0x40010000u
#define MPS2_GPIO1 0x40011000u
#define GPIO_DATAOUT(b) MPS2_REG((b) + 0x004u)
#define GPIO_OUTENSET(b) MPS2_REG((b) + 0x010u)
#define GPIO_ALTFUNCCLR(b) MPS2_REG((b) + 0x01Cu)

#endif
