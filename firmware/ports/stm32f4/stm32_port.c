/* stm32f4 port (STM32F405/407, 100-pin): clocks, TIM2 tick, hardware PWM on 22 timer channels,
   USART1 rings, IWDG, flash sectors 1-2 as table slots, and the boot order of hal_system.h. */
#include <stdbool.h>
#include <stdint.h>

#include "cm_startup.h"
#include "cm_uart_ring.h"
#include "cortexm.h"
#include "hal_clock.h"
#include "hal_flash.h"
#include "hal_pwm.h"
#include "hal_system.h"
#include "hal_uart.h"
#include "sma/board.h"
#include "sma/firmware.h"
#include "stm32f4_regs.h"

#ifndef SMA_STM32_BOARD
#define SMA_STM32_BOARD "smadrive-22"
#endif
#ifndef SMA_STM32_BAUD
#define SMA_STM32_BAUD 115200u /* hal_uart.h: 115200 8N1 on real ports */
#endif
#define ST_UART_BAUD SMA_STM32_BAUD

void TIM2_IRQHandler(void);
void USART1_IRQHandler(void);

/* ---------------------------------------------------------------- vectors */

#ifndef SMA_STM32_FAKE_PERIPH /* the register tests link the port into an mps2 image */
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Woverride-init"
__attribute__((section(".isr_vector.irq"), used))
const cm_vector st_irq_vectors[STM32F4_IRQ_COUNT] = {
    [0 ... STM32F4_IRQ_COUNT - 1u] = cm_default_handler,
    [IRQ_TIM2] = TIM2_IRQHandler,
    [IRQ_USART1] = USART1_IRQHandler,
};
#pragma GCC diagnostic pop
#endif

/* ---------------------------------------------------------------- channel map */

/* Channel c is timer `tim` output `ch` on pin `pin` of GPIO `port`, alternate function `af`
   (RM0090 / datasheet AF table). Order and pins: docs/ports.md. */
typedef struct {
  uint32_t tim;
  uint32_t port;
  uint8_t ch;
  uint8_t pin;
  uint8_t af;
} st_channel;

static const st_channel st_channels[SMA_MAX_CHANNELS] = {
    {TIM1_BASE, GPIOE_BASE, 1, 9, 1},   {TIM1_BASE, GPIOE_BASE, 2, 11, 1},
    {TIM1_BASE, GPIOE_BASE, 3, 13, 1},  {TIM1_BASE, GPIOE_BASE, 4, 14, 1},
    {TIM3_BASE, GPIOA_BASE, 1, 6, 2},   {TIM3_BASE, GPIOA_BASE, 2, 7, 2},
    {TIM3_BASE, GPIOB_BASE, 3, 0, 2},   {TIM3_BASE, GPIOB_BASE, 4, 1, 2},
    {TIM4_BASE, GPIOD_BASE, 1, 12, 2},  {TIM4_BASE, GPIOD_BASE, 2, 13, 2},
    {TIM4_BASE, GPIOD_BASE, 3, 14, 2},  {TIM4_BASE, GPIOD_BASE, 4, 15, 2},
    {TIM5_BASE, GPIOA_BASE, 1, 0, 2},   {TIM5_BASE, GPIOA_BASE, 2, 1, 2},
    {TIM5_BASE, GPIOA_BASE, 3, 2, 2},   {TIM5_BASE, GPIOA_BASE, 4, 3, 2},
    {TIM8_BASE, GPIOC_BASE, 1, 6, 3},   {TIM8_BASE, GPIOC_BASE, 2, 7, 3},
    {TIM8_BASE, GPIOC_BASE, 3, 8, 3},   {TIM8_BASE, GPIOC_BASE, 4, 9, 3},
    {TIM12_BASE, GPIOB_BASE, 1, 14, 9}, {TIM12_BASE, GPIOB_BASE, 2, 15, 9},
};

/* The PWM timers in the order their update events are generated each period. */
static const uint32_t st_pwm_timers[] = {TIM1_BASE, TIM3_BASE, TIM4_BASE,
                                         TIM5_BASE, TIM8_BASE, TIM12_BASE};
#define ST_PWM_TIMERS (sizeof st_pwm_timers / sizeof st_pwm_timers[0])

static void gpio_mode(uint32_t port, uint8_t pin, uint32_t mode) {
  GPIO_MODER(port) = (GPIO_MODER(port) & ~(3u << (2u * pin))) | (mode << (2u * pin));
}

/* Every channel pin to output-low, whatever state the timers are in. Registers and .rodata
   only: this runs before .data/.bss exist and from fault handlers. */
void cm_port_pins_off_at_reset(void) {
  RCC_AHB1ENR |= RCC_AHB1ENR_GPIOA_E;
  (void)RCC_AHB1ENR; /* the clock must run before the first GPIO write (RM0090 6.3.10) */
  for (uint32_t c = 0; c < SMA_MAX_CHANNELS; c++) {
    const st_channel *p = &st_channels[c];
    GPIO_BSRR(p->port) = 1u << (16u + p->pin); /* output latch low first, then output mode */
    GPIO_PUPDR(p->port) =
        (GPIO_PUPDR(p->port) & ~(3u << (2u * p->pin))) | (GPIO_PULL_DOWN << (2u * p->pin));
    gpio_mode(p->port, p->pin, GPIO_MODE_OUT);
  }
}

/* ---------------------------------------------------------------- clocks */

static bool st_on_hse;

static void clock_init(void) {
  /* HSE 8 MHz crystal; if it does not start, the PLL runs from the 16 MHz HSI instead. */
  RCC_CR |= RCC_CR_HSEON;
  for (uint32_t i = 0; i < 500000u && !(RCC_CR & RCC_CR_HSERDY); i++) {
  }
  st_on_hse = (RCC_CR & RCC_CR_HSERDY) != 0u;

  RCC_APB1ENR |= RCC_APB1ENR_PWR;
  (void)RCC_APB1ENR;
  PWR_CR |= PWR_CR_VOS;
  FLASH_ACR = FLASH_ACR_LATENCY_5WS | FLASH_ACR_PRFTEN | FLASH_ACR_ICEN | FLASH_ACR_DCEN;
  RCC_CFGR = RCC_CFGR_HPRE_DIV1 | RCC_CFGR_PPRE1_DIV4 | RCC_CFGR_PPRE2_DIV2;
  /* VCO input 2 MHz (HSE/4 or HSI/8), VCO 336 MHz, SYSCLK 336/2 = 168 MHz, USB 336/7 = 48. */
  /* Reserved bits keep their reset values (RM0090 6.3.2). */
  RCC_PLLCFGR = (RCC_PLLCFGR & ~RCC_PLLCFGR_FIELDS) |
                (st_on_hse ? (RCC_PLLCFGR_M(4) | RCC_PLLCFGR_SRC_HSE) : RCC_PLLCFGR_M(8)) |
                RCC_PLLCFGR_N(168) | RCC_PLLCFGR_P_DIV2 | RCC_PLLCFGR_Q(7);
  RCC_CR |= RCC_CR_PLLON;
  while (!(RCC_CR & RCC_CR_PLLRDY)) {
  }
  RCC_CFGR = (RCC_CFGR & ~3u) | RCC_CFGR_SW_PLL;
  while ((RCC_CFGR & RCC_CFGR_SWS_MASK) != RCC_CFGR_SWS_PLL) {
  }
}

/* ---------------------------------------------------------------- reset reason */

#define RESET_MAGIC 0x5AFE0000u
/* SRAM keeps its content through a system reset: the port's note of why it reset itself. */
static volatile uint32_t reset_note __attribute__((section(".noinit")));
static hal_reset_reason_t reset_reason;

static hal_reset_reason_t read_reset_reason(void) {
  const uint32_t csr = RCC_CSR;
  const uint32_t note = reset_note;
  hal_reset_reason_t r;
  reset_note = 0u;
  RCC_CSR |= RCC_CSR_RMVF;
  if (csr & (RCC_CSR_IWDGRSTF | RCC_CSR_WWDGRSTF)) {
    r = HAL_RESET_WATCHDOG;
  } else if (csr & RCC_CSR_PORRSTF) {
    r = HAL_RESET_POWER_ON; /* BORRSTF is set with it at power-on */
  } else if (csr & RCC_CSR_SFTRSTF) {
    r = (note & 0xFFFF0000u) == RESET_MAGIC ? (hal_reset_reason_t)(note & 0xFFu)
                                            : HAL_RESET_SOFTWARE;
  } else if (csr & RCC_CSR_BORRSTF) {
    r = HAL_RESET_BROWNOUT;
  } else if (csr & RCC_CSR_PINRSTF) {
    r = HAL_RESET_PIN;
  } else {
    r = HAL_RESET_POWER_ON;
  }
  return r;
}

hal_reset_reason_t hal_reset_reason(void) { return reset_reason; }

/* ---------------------------------------------------------------- PWM */

static uint8_t pwm_count;

/* TIM12 has two channels (no CCMR2, CCR3, CCR4); the others four. */
static uint32_t tim_channels(uint32_t tim) { return tim == TIM12_BASE ? 2u : 4u; }

/* Write the output-compare mode `m` (with CCR preload) of every channel of a timer. */
static void tim_mode(uint32_t tim, uint32_t m) {
  const uint32_t f = m | TIM_OC_PE;
  TIM_CCMR1(tim) = f | (f << 8);
  if (tim_channels(tim) == 4u) TIM_CCMR2(tim) = f | (f << 8);
}

void hal_pwm_all_off(void) {
  /* Forced inactive takes effect at once, without an update event. */
  for (uint32_t i = 0; i < ST_PWM_TIMERS; i++) {
    const uint32_t tim = st_pwm_timers[i];
    tim_mode(tim, TIM_OCM_FORCE_LOW);
    for (uint32_t ch = 1; ch <= tim_channels(tim); ch++) TIM_CCR(tim, ch) = 0u;
  }
}

void hal_pwm_init(uint8_t channel_count) {
  if (channel_count > SMA_MAX_CHANNELS) channel_count = SMA_MAX_CHANNELS;
  pwm_count = channel_count;
  RCC_APB1ENR |= RCC_APB1ENR_TIM3 | RCC_APB1ENR_TIM4 | RCC_APB1ENR_TIM5 | RCC_APB1ENR_TIM12;
  RCC_APB2ENR |= RCC_APB2ENR_TIM1 | RCC_APB2ENR_TIM8;
  (void)RCC_APB2ENR;
  for (uint32_t i = 0; i < ST_PWM_TIMERS; i++) {
    const uint32_t tim = st_pwm_timers[i];
    const bool apb2 = tim == TIM1_BASE || tim == TIM8_BASE;
    const uint32_t clk = apb2 ? ST_APB2_TIMER_HZ : ST_APB1_TIMER_HZ;
    TIM_CR1(tim) = 0u;
    TIM_PSC(tim) = clk / 10000u - 1u; /* one count per 100 us tick */
    TIM_ARR(tim) = 0xFFFFu;
    tim_mode(tim, TIM_OCM_FORCE_LOW);
    TIM_CCER(tim) = 0u;
    if (apb2) TIM_BDTR(tim) = TIM_BDTR_MOE;
    TIM_EGR(tim) = TIM_EGR_UG;
    TIM_CR1(tim) = TIM_CR1_CEN;
  }
  /* Outputs enabled while forced low, then the pins handed from GPIO to the timers. */
  for (uint8_t c = 0; c < channel_count; c++) {
    const st_channel *p = &st_channels[c];
    TIM_CCER(p->tim) |= TIM_CCER_CCE(p->ch);
    GPIO_AFR(p->port, p->pin >> 3) =
        (GPIO_AFR(p->port, p->pin >> 3) & ~(0xFu << (4u * (p->pin & 7u)))) |
        ((uint32_t)p->af << (4u * (p->pin & 7u)));
    GPIO_OSPEEDR(p->port) =
        (GPIO_OSPEEDR(p->port) & ~(3u << (2u * p->pin))) | (GPIO_SPEED_MEDIUM << (2u * p->pin));
    gpio_mode(p->port, p->pin, GPIO_MODE_AF);
  }
}

/*
 * One period, from the tick interrupt at its boundary. Each timer counts ticks; CCR is
 * preloaded with hi and an update event (UG) restarts counter and prescaler, so every channel
 * rises now and falls exactly hi ticks later in hardware. The preload is then set back to 0 and
 * ARR to P + 1: if no call renews the period, the timer's own update 2 ticks after the boundary
 * loads 0 and the outputs go low without the CPU (a hung tick), see docs/ports.md.
 */
void hal_pwm_period(const uint16_t *hi_ticks, uint8_t channel_count, uint16_t period_ticks) {
  const uint32_t arr = period_ticks < 0xFFFEu ? (uint32_t)period_ticks + 1u : 0xFFFFu;
  if (channel_count > pwm_count) channel_count = pwm_count;
  for (uint8_t c = 0; c < channel_count; c++) {
    const st_channel *p = &st_channels[c];
    TIM_CCR(p->tim, p->ch) = hi_ticks[c] >= period_ticks ? 0xFFFFu : hi_ticks[c];
  }
  for (uint32_t i = 0; i < ST_PWM_TIMERS; i++) {
    TIM_ARR(st_pwm_timers[i]) = arr;
    TIM_EGR(st_pwm_timers[i]) = TIM_EGR_UG;
  }
  for (uint32_t i = 0; i < ST_PWM_TIMERS; i++) tim_mode(st_pwm_timers[i], TIM_OCM_PWM1);
  for (uint8_t c = 0; c < channel_count; c++) {
    TIM_CCR(st_channels[c].tim, st_channels[c].ch) = 0u;
  }
}

uint32_t hal_pwm_levels(void) {
  uint32_t levels = 0u;
  for (uint8_t c = 0; c < pwm_count; c++) {
    if (GPIO_IDR(st_channels[c].port) & (1u << st_channels[c].pin)) levels |= 1u << c;
  }
  return levels;
}

/* ---------------------------------------------------------------- tick (TIM2) */

static sma_fw fw;
static volatile bool core_ticking;
static volatile uint32_t tick_now;

uint32_t hal_ticks(void) { return tick_now; }

/* TIM2 counts ticks (32 bits, free running); its compare interrupt fires at the next one.
   Ticks the CPU missed (stalled on a flash erase) are delivered in order on the way out. */
void TIM2_IRQHandler(void) {
  TIM_SR(TIM2_BASE) = ~TIM_SR_CC1IF;
  for (;;) {
    const uint32_t cnt = TIM_CNT(TIM2_BASE);
    while (tick_now != cnt) {
      const uint32_t n = tick_now + 1u;
      tick_now = n;
      if (core_ticking) sma_fw_tick(&fw, n);
    }
    TIM_CCR(TIM2_BASE, 1u) = cnt + 1u;
    if (TIM_CNT(TIM2_BASE) == cnt) break; /* the next compare is still ahead */
  }
}

static void tick_init(uint16_t tick_us) {
  RCC_APB1ENR |= RCC_APB1ENR_TIM2;
  (void)RCC_APB1ENR;
  TIM_CR1(TIM2_BASE) = 0u;
  TIM_PSC(TIM2_BASE) = (ST_APB1_TIMER_HZ / 1000000u) * tick_us - 1u;
  TIM_ARR(TIM2_BASE) = 0xFFFFFFFFu;
  TIM_CNT(TIM2_BASE) = 0u;
  TIM_EGR(TIM2_BASE) = TIM_EGR_UG; /* load the prescaler */
  TIM_CCR(TIM2_BASE, 1u) = 1u;
  TIM_SR(TIM2_BASE) = 0u;
  TIM_DIER(TIM2_BASE) = TIM_DIER_CC1IE;
  cm_nvic_priority(IRQ_TIM2, 0x80u);
  cm_nvic_clear_pending(IRQ_TIM2);
  TIM_CR1(TIM2_BASE) = TIM_CR1_CEN;
  cm_nvic_enable(IRQ_TIM2);
}

/* ---------------------------------------------------------------- USART1 */

static cm_uart_rings ring;

void USART1_IRQHandler(void) {
  const uint32_t sr = USART_SR(USART1_BASE);
  if (sr & (USART_SR_RXNE | USART_SR_ORE | USART_SR_FE | USART_SR_NF)) {
    const uint8_t b = (uint8_t)USART_DR(USART1_BASE); /* SR then DR read clears the flags */
    if (sr & USART_SR_ORE) ring.rx_dropped++;
    if (sr & USART_SR_RXNE) cm_ring_rx_put(&ring, b);
  }
  if ((USART_CR1(USART1_BASE) & USART_CR1_TXEIE) && (sr & USART_SR_TXE)) {
    uint8_t t;
    if (cm_ring_tx_get(&ring, &t)) {
      USART_DR(USART1_BASE) = t;
    } else {
      USART_CR1(USART1_BASE) &= ~USART_CR1_TXEIE;
    }
  }
}

static void uart_init(void) {
  RCC_APB2ENR |= RCC_APB2ENR_USART1;
  (void)RCC_APB2ENR;
  /* PA9 = TX, PA10 = RX, AF7; RX pulled up so an unplugged line reads idle. */
  GPIO_AFR(GPIOA_BASE, 1) = (GPIO_AFR(GPIOA_BASE, 1) & ~0xFF0u) | (7u << 4) | (7u << 8);
  GPIO_PUPDR(GPIOA_BASE) = (GPIO_PUPDR(GPIOA_BASE) & ~(3u << 20)) | (GPIO_PULL_UP << 20);
  gpio_mode(GPIOA_BASE, 9, GPIO_MODE_AF);
  gpio_mode(GPIOA_BASE, 10, GPIO_MODE_AF);
  USART_CR1(USART1_BASE) = 0u;
  USART_CR2(USART1_BASE) = 0u;
  USART_CR3(USART1_BASE) = 0u;
  /* 16x oversampling: BRR = f_APB2 / baud, rounded (84 MHz / 115200 = 729.2: 0x2D9, +0.03%). */
  USART_BRR(USART1_BASE) = (ST_APB2_HZ + ST_UART_BAUD / 2u) / ST_UART_BAUD;
  cm_nvic_priority(IRQ_USART1, 0x40u);
  USART_CR1(USART1_BASE) = USART_CR1_UE | USART_CR1_TE | USART_CR1_RE | USART_CR1_RXNEIE;
  cm_nvic_enable(IRQ_USART1);
}

size_t hal_uart_read(uint8_t *buf, size_t cap) { return cm_ring_read(&ring, buf, cap); }

size_t hal_uart_write(const uint8_t *data, size_t len) {
  const size_t n = cm_ring_write(&ring, data, len);
  if (n > 0u) {
    const uint32_t s = cm_irq_save(); /* CR1 is also changed by the interrupt */
    USART_CR1(USART1_BASE) |= USART_CR1_TXEIE;
    cm_irq_restore(s);
  }
  return n;
}

size_t hal_uart_tx_free(void) { return cm_ring_tx_free(&ring); }
size_t hal_uart_rx_capacity(void) { return CM_RX_RING; }
uint32_t hal_uart_rx_dropped(void) { return ring.rx_dropped; }

/* ---------------------------------------------------------------- flash slots */

uint32_t hal_flash_slot_size(void) { return ST_SLOT_SIZE; }

const uint8_t *hal_flash_slot_ptr(uint8_t slot) {
  if (slot >= HAL_FLASH_SLOTS) return 0;
  return (const uint8_t *)(uintptr_t)(slot == 0u ? ST_SLOT0_ADDR : ST_SLOT1_ADDR);
}

static bool flash_wait(void) {
  while (FLASH_SR & FLASH_SR_BSY) {
  }
  const uint32_t sr = FLASH_SR;
  FLASH_SR = sr & (FLASH_SR_ERRORS | FLASH_SR_EOP); /* write 1 to clear */
  return (sr & FLASH_SR_ERRORS) == 0u;
}

static void flash_unlock(void) {
  if (FLASH_CR & FLASH_CR_LOCK) {
    FLASH_KEYR = FLASH_KEY1;
    FLASH_KEYR = FLASH_KEY2;
  }
}

/* The data cache may hold the old bytes of a sector just erased or programmed (RM0090 3.5.5). */
static void flash_cache_flush(void) {
  const uint32_t acr = FLASH_ACR;
  FLASH_ACR = acr & ~FLASH_ACR_DCEN;
  FLASH_ACR = (acr & ~FLASH_ACR_DCEN) | FLASH_ACR_DCRST;
  FLASH_ACR = acr & ~FLASH_ACR_DCRST;
}

bool hal_flash_erase(uint8_t slot) {
  if (slot >= HAL_FLASH_SLOTS) return false;
  flash_unlock();
  bool ok = flash_wait();
  FLASH_CR = FLASH_CR_SER | FLASH_CR_SNB(ST_SLOT_SECTOR0 + slot) | FLASH_CR_PSIZE_X32;
  FLASH_CR |= FLASH_CR_STRT; /* the CPU stalls on its next flash fetch until the erase ends */
  ok = flash_wait() && ok;
  FLASH_CR = FLASH_CR_LOCK;
  flash_cache_flush();
  const uint32_t *w = (const uint32_t *)(const void *)hal_flash_slot_ptr(slot);
  for (uint32_t i = 0; ok && i < ST_SLOT_SIZE / 4u; i++) ok = w[i] == 0xFFFFFFFFu;
  return ok;
}

bool hal_flash_write(uint8_t slot, uint32_t offset, const void *data, uint32_t len) {
  if (slot >= HAL_FLASH_SLOTS || (offset & 3u) || (len & 3u) || offset > ST_SLOT_SIZE ||
      len > ST_SLOT_SIZE - offset) {
    return false;
  }
  const uint8_t *src = data;
  volatile uint32_t *dst =
      (volatile uint32_t *)(uintptr_t)((uintptr_t)hal_flash_slot_ptr(slot) + offset);
  flash_unlock();
  bool ok = flash_wait();
  FLASH_CR = FLASH_CR_PG | FLASH_CR_PSIZE_X32;
  for (uint32_t i = 0; ok && i < len; i += 4u) {
    const uint32_t word = (uint32_t)src[i] | ((uint32_t)src[i + 1u] << 8) |
                          ((uint32_t)src[i + 2u] << 16) | ((uint32_t)src[i + 3u] << 24);
    dst[i / 4u] = word;
    ok = flash_wait();
  }
  FLASH_CR = FLASH_CR_LOCK;
  flash_cache_flush();
  const uint8_t *back = hal_flash_slot_ptr(slot) + offset;
  for (uint32_t i = 0; ok && i < len; i++) ok = back[i] == src[i];
  return ok;
}

/* ---------------------------------------------------------------- watchdog, reset, critical */

void hal_wdt_start(uint32_t timeout_ms) {
  /* LSI ~32 kHz: prescaler 4 << pr gives 8 >> pr counts per ms; the smallest pr that fits. */
  uint32_t pr = 0u;
  while (pr < 6u && (timeout_ms * 8u >> pr) > 0xFFFu) pr++;
  uint32_t rl = timeout_ms * 8u >> pr;
  if (rl > 0xFFFu) rl = 0xFFFu;
  IWDG_KR = IWDG_KEY_START;
  IWDG_KR = IWDG_KEY_UNLOCK;
  IWDG_PR = pr;
  IWDG_RLR = rl;
  while (IWDG_SR != 0u) {
  }
  IWDG_KR = IWDG_KEY_RELOAD;
}

void hal_wdt_kick(void) { IWDG_KR = IWDG_KEY_RELOAD; }

void hal_system_reset(void) {
  hal_pwm_all_off();
  reset_note = RESET_MAGIC | HAL_RESET_SOFTWARE;
  cm_system_reset();
}

uint32_t hal_critical_enter(void) { return cm_irq_save(); }
void hal_critical_exit(uint32_t state) { cm_irq_restore(state); }

/* A fault: the pins are already low; report the reset that follows like a watchdog reset so the
   core boots with a fault latched. */
#ifndef SMA_STM32_FAKE_PERIPH /* the test harness reports faults itself */
void cm_port_fatal(uint32_t exception) {
  (void)exception;
  reset_note = RESET_MAGIC | HAL_RESET_WATCHDOG;
}
#endif

/* ---------------------------------------------------------------- boot */

#ifndef SMA_STM32_FAKE_PERIPH
int main(void) {
  /* 1. pins were driven low by Reset_Handler before anything else. */
  reset_reason = read_reset_reason();
  const sma_board *board = sma_board_by_name(SMA_STM32_BOARD);
  if (board == 0) board = sma_board_by_channels(22u);

  /* 2. clocks, tick timer (not yet calling the core), UART. Flash needs no setup. */
  clock_init();
  tick_init(board->tick_us);
  uart_init();

  /* 3. outputs (timers forced low, then pins to the timers) and the watchdog. */
  hal_pwm_init(board->channel_count);
  hal_wdt_start(SMA_WDT_TIMEOUT_MS);

  /* 4. the core, then its tick. */
  sma_fw_init(&fw, board, (uint8_t)reset_reason);
  core_ticking = true;

  /* 5. main loop (busy; the tick and UART interrupts preempt it). */
  for (;;) {
    sma_fw_poll(&fw);
  }
}
#endif
