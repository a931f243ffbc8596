/* STM32F405/407 registers used by the port, written from RM0090 (reference manual, rev 19):
   RCC, PWR, FLASH, GPIO, general/advanced timers, USART, IWDG. No vendor headers. */
#ifndef SMA_STM32F4_REGS_H
#define SMA_STM32F4_REGS_H

#include <stdint.h>

#ifdef SMA_STM32_FAKE_PERIPH
/* Register-level unit tests (firmware/tests/target/test_stm32_regs.c) run this port on the mps2
   with the APB/AHB1 peripheral space 0x4000_0000-0x4002_3FFF redirected into a RAM array. */
extern uint8_t st_fake_periph[0x24000];
#define ST_REG(addr) (*(volatile uint32_t *)(void *)(st_fake_periph + ((addr)-0x40000000u)))
#else
#define ST_REG(addr) (*(volatile uint32_t *)(addr))
#endif

/* ---- RCC (RM0090 6.3), base 0x4002 3800 */
#define RCC_BASE 0x40023800u
#define RCC_CR ST_REG(RCC_BASE + 0x00u)
#define RCC_PLLCFGR ST_REG(RCC_BASE + 0x04u)
#define RCC_CFGR ST_REG(RCC_BASE + 0x08u)
#define RCC_AHB1ENR ST_REG(RCC_BASE + 0x30u)
#define RCC_APB1ENR ST_REG(RCC_BASE + 0x40u)
#define RCC_APB2ENR ST_REG(RCC_BASE + 0x44u)
#define RCC_CSR ST_REG(RCC_BASE + 0x74u)
#define RCC_CR_HSION (1u << 0)
#define RCC_CR_HSIRDY (1u << 1)
#define RCC_CR_HSEON (1u << 16)
#define RCC_CR_HSERDY (1u << 17)
#define RCC_CR_PLLON (1u << 24)
#define RCC_CR_PLLRDY (1u << 25)
#define RCC_PLLCFGR_M(m) ((uint32_t)(m) << 0) /* 2..63: VCO input = src / M */
#define RCC_PLLCFGR_N(n) ((uint32_t)(n) << 6) /* 50..432: VCO = input * N */
#define RCC_PLLCFGR_P_DIV2 (0u << 16)         /* SYSCLK = VCO / 2 */
#define RCC_PLLCFGR_SRC_HSE (1u << 22)
#define RCC_PLLCFGR_Q(q) ((uint32_t)(q) << 24) /* 48 MHz domain = VCO / Q */
#define RCC_PLLCFGR_FIELDS 0x0F437FFFu         /* M, N, P, SRC, Q */
#define RCC_CFGR_SW_PLL (2u << 0)
#define RCC_CFGR_SWS_MASK (3u << 2)
#define RCC_CFGR_SWS_PLL (2u << 2)
#define RCC_CFGR_HPRE_DIV1 (0u << 4)
#define RCC_CFGR_PPRE1_DIV4 (5u << 10) /* APB1 = 42 MHz (max 42) */
#define RCC_CFGR_PPRE2_DIV2 (4u << 13) /* APB2 = 84 MHz (max 84) */
#define RCC_AHB1ENR_GPIOA_E (0x1Fu << 0)
#define RCC_APB1ENR_TIM2 (1u << 0)
#define RCC_APB1ENR_TIM3 (1u << 1)
#define RCC_APB1ENR_TIM4 (1u << 2)
#define RCC_APB1ENR_TIM5 (1u << 3)
#define RCC_APB1ENR_TIM12 (1u << 6)
#define RCC_APB1ENR_PWR (1u << 28)
#define RCC_APB2ENR_TIM1 (1u << 0)
#define RCC_APB2ENR_TIM8 (1u << 1)
#define RCC_APB2ENR_USART1 (1u << 4)
#define RCC_CSR_RMVF (1u << 24)
#define RCC_CSR_BORRSTF (1u << 25)
#define RCC_CSR_PINRSTF (1u << 26)
#define RCC_CSR_PORRSTF (1u << 27)
#define RCC_CSR_SFTRSTF (1u << 28)
#define RCC_CSR_IWDGRSTF (1u << 29)
#define RCC_CSR_WWDGRSTF (1u << 30)

/* ---- PWR (5.4): voltage scale 1 is required for 168 MHz. */
#define PWR_CR ST_REG(0x40007000u)
#define PWR_CR_VOS (1u << 14)

/* ---- FLASH interface (3.9), base 0x4002 3C00 */
#define FLASH_ACR ST_REG(0x40023C00u)
#define FLASH_KEYR ST_REG(0x40023C04u)
#define FLASH_SR ST_REG(0x40023C0Cu)
#define FLASH_CR ST_REG(0x40023C10u)
#define FLASH_ACR_LATENCY_5WS (5u << 0) /* 150-168 MHz at 2.7-3.6 V */
#define FLASH_ACR_PRFTEN (1u << 8)
#define FLASH_ACR_ICEN (1u << 9)
#define FLASH_ACR_DCEN (1u << 10)
#define FLASH_ACR_ICRST (1u << 11)
#define FLASH_ACR_DCRST (1u << 12)
#define FLASH_KEY1 0x45670123u
#define FLASH_KEY2 0xCDEF89ABu
#define FLASH_SR_EOP (1u << 0)
#define FLASH_SR_OPERR (1u << 1)
#define FLASH_SR_WRPERR (1u << 4)
#define FLASH_SR_PGAERR (1u << 5)
#define FLASH_SR_PGPERR (1u << 6)
#define FLASH_SR_PGSERR (1u << 7)
#define FLASH_SR_BSY (1u << 16)
#define FLASH_SR_ERRORS \
  (FLASH_SR_OPERR | FLASH_SR_WRPERR | FLASH_SR_PGAERR | FLASH_SR_PGPERR | FLASH_SR_PGSERR)
#define FLASH_CR_PG (1u << 0)
#define FLASH_CR_SER (1u << 1)
#define FLASH_CR_SNB(n) ((uint32_t)(n) << 3)
#define FLASH_CR_PSIZE_X32 (2u << 8) /* 32-bit parallelism: VDD 2.7-3.6 V */
#define FLASH_CR_STRT (1u << 16)
#define FLASH_CR_LOCK (1u << 31)

/* ---- GPIO (8.4): ports A..E, 0x400 apart from 0x4002 0000 */
#define GPIOA_BASE 0x40020000u
#define GPIOB_BASE 0x40020400u
#define GPIOC_BASE 0x40020800u
#define GPIOD_BASE 0x40020C00u
#define GPIOE_BASE 0x40021000u
#define GPIO_MODER(b) ST_REG((b) + 0x00u)
#define GPIO_OTYPER(b) ST_REG((b) + 0x04u)
#define GPIO_OSPEEDR(b) ST_REG((b) + 0x08u)
#define GPIO_PUPDR(b) ST_REG((b) + 0x0Cu)
#define GPIO_IDR(b) ST_REG((b) + 0x10u)
#define GPIO_ODR(b) ST_REG((b) + 0x14u)
#define GPIO_BSRR(b) ST_REG((b) + 0x18u)
#define GPIO_AFR(b, i) ST_REG((b) + 0x20u + 4u * (i)) /* i = 0: pins 0-7, 1: pins 8-15 */
#define GPIO_MODE_OUT 1u
#define GPIO_MODE_AF 2u
#define GPIO_PULL_UP 1u
#define GPIO_PULL_DOWN 2u
#define GPIO_SPEED_MEDIUM 1u

/* ---- Timers (14.4 general purpose, 17.4 advanced): common register offsets */
#define TIM1_BASE 0x40010000u
#define TIM2_BASE 0x40000000u
#define TIM3_BASE 0x40000400u
#define TIM4_BASE 0x40000800u
#define TIM5_BASE 0x40000C00u
#define TIM8_BASE 0x40010400u
#define TIM12_BASE 0x40001800u
#define TIM_CR1(b) ST_REG((b) + 0x00u)
#define TIM_DIER(b) ST_REG((b) + 0x0Cu)
#define TIM_SR(b) ST_REG((b) + 0x10u)
#define TIM_EGR(b) ST_REG((b) + 0x14u)
#define TIM_CCMR1(b) ST_REG((b) + 0x18u)
#define TIM_CCMR2(b) ST_REG((b) + 0x1Cu)
#define TIM_CCER(b) ST_REG((b) + 0x20u)
#define TIM_CNT(b) ST_REG((b) + 0x24u)
#define TIM_PSC(b) ST_REG((b) + 0x28u)
#define TIM_ARR(b) ST_REG((b) + 0x2Cu)
#define TIM_CCR(b, ch) ST_REG((b) + 0x34u + 4u * ((ch)-1u)) /* ch = 1..4 */
#define TIM_BDTR(b) ST_REG((b) + 0x44u)
#define TIM_CR1_CEN (1u << 0)
#define TIM_CR1_ARPE (1u << 7)
#define TIM_DIER_CC1IE (1u << 1)
#define TIM_SR_CC1IF (1u << 1)
#define TIM_EGR_UG (1u << 0)
/* CCMR output-compare field of one channel (8 bits per channel, two channels per register). */
#define TIM_OCM_FORCE_LOW (4u << 4)
#define TIM_OCM_PWM1 (6u << 4) /* high while CNT < CCR */
#define TIM_OC_PE (1u << 3)    /* CCR preload: new value taken at the update event */
#define TIM_CCER_CCE(ch) (1u << (4u * ((ch)-1u)))
#define TIM_BDTR_MOE (1u << 15) /* TIM1/TIM8 only: main output enable */

/* ---- USART1 (30.6), on APB2 */
#define USART1_BASE 0x40011000u
#define USART_SR(b) ST_REG((b) + 0x00u)
#define USART_DR(b) ST_REG((b) + 0x04u)
#define USART_BRR(b) ST_REG((b) + 0x08u)
#define USART_CR1(b) ST_REG((b) + 0x0Cu)
#define USART_CR2(b) ST_REG((b) + 0x10u)
#define USART_CR3(b) ST_REG((b) + 0x14u)
#define USART_SR_ORE (1u << 3)
#define USART_SR_NF (1u << 2)
#define USART_SR_FE (1u << 1)
#define USART_SR_RXNE (1u << 5)
#define USART_SR_TXE (1u << 7)
#define USART_CR1_RE (1u << 2)
#define USART_CR1_TE (1u << 3)
#define USART_CR1_RXNEIE (1u << 5)
#define USART_CR1_TXEIE (1u << 7)
#define USART_CR1_UE (1u << 13)

/* ---- IWDG (21.4), clocked by the ~32 kHz LSI */
#define IWDG_KR ST_REG(0x40003000u)
#define IWDG_PR ST_REG(0x40003004u)
#define IWDG_RLR ST_REG(0x40003008u)
#define IWDG_SR ST_REG(0x4000300Cu)
#define IWDG_KEY_UNLOCK 0x5555u
#define IWDG_KEY_RELOAD 0xAAAAu
#define IWDG_KEY_START 0xCCCCu

/* ---- Interrupt numbers (RM0090 table 61) */
#define IRQ_TIM2 28u
#define IRQ_USART1 37u
#define STM32F4_IRQ_COUNT 82u

/* ---- Clock tree of the port: HSE 8 MHz -> PLL -> 168 MHz */
#define ST_HSE_HZ 8000000u
#define ST_SYSCLK_HZ 168000000u
#define ST_APB1_TIMER_HZ 84000000u /* APB1 42 MHz, timers x2 */
#define ST_APB2_HZ 84000000u
#define ST_APB2_TIMER_HZ 168000000u

/* ---- Flash layout: sectors 1 and 2 (16 KiB each) hold table slots 0 and 1. */
#define ST_SLOT0_ADDR 0x08004000u
#define ST_SLOT1_ADDR 0x08008000u
#define ST_SLOT_SECTOR0 1u
#define ST_SLOT_SIZE 16384u

#endif
