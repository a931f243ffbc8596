/* Cortex-M4 core registers (SCB, NVIC, SysTick, FPU) and intrinsics, from the ARMv7-M ARM. */
#ifndef SMA_CORTEXM_H
#define SMA_CORTEXM_H

#include <stdint.h>

#define CM_REG(addr) (*(volatile uint32_t *)(addr))

/* System control block (ARMv7-M ARM B3.2.2). */
#define SCB_ICSR CM_REG(0xE000ED04u)
#define SCB_VTOR CM_REG(0xE000ED08u)
#define SCB_AIRCR CM_REG(0xE000ED0Cu)
#define SCB_SCR CM_REG(0xE000ED10u)
#define SCB_CCR CM_REG(0xE000ED14u)
#define SCB_SHPR3 CM_REG(0xE000ED20u)
#define SCB_SHCSR CM_REG(0xE000ED24u)
#define SCB_CFSR CM_REG(0xE000ED28u)
#define SCB_CPACR CM_REG(0xE000ED88u)
#define SCB_AIRCR_VECTKEY (0x05FAu << 16)
#define SCB_AIRCR_SYSRESETREQ (1u << 2)
#define SCB_CPACR_CP10_CP11_FULL (0xFu << 20)

/* FPU context control: lazy stacking stays on (the reset default). */
#define FPU_FPCCR CM_REG(0xE000EF34u)

/* SysTick (B3.3). */
#define SYST_CSR CM_REG(0xE000E010u)
#define SYST_RVR CM_REG(0xE000E014u)
#define SYST_CVR CM_REG(0xE000E018u)
#define SYST_CSR_ENABLE (1u << 0)
#define SYST_CSR_TICKINT (1u << 1)
#define SYST_CSR_CLKSOURCE (1u << 2)
#define SYST_CSR_COUNTFLAG (1u << 16)

/* NVIC (B3.4): 32 interrupts per enable/pending word, 8-bit priority fields. */
#define NVIC_ISER(n) CM_REG(0xE000E100u + 4u * (n))
#define NVIC_ICER(n) CM_REG(0xE000E180u + 4u * (n))
#define NVIC_ISPR(n) CM_REG(0xE000E200u + 4u * (n))
#define NVIC_ICPR(n) CM_REG(0xE000E280u + 4u * (n))
#define NVIC_IPR8(n) (*(volatile uint8_t *)(0xE000E400u + (n)))

static inline void cm_nvic_enable(unsigned irq) { NVIC_ISER(irq >> 5) = 1u << (irq & 31u); }
static inline void cm_nvic_disable(unsigned irq) { NVIC_ICER(irq >> 5) = 1u << (irq & 31u); }
static inline void cm_nvic_clear_pending(unsigned irq) { NVIC_ICPR(irq >> 5) = 1u << (irq & 31u); }
/* prio: 0 is the most urgent; only the implemented top bits of the byte count. */
static inline void cm_nvic_priority(unsigned irq, uint8_t prio) { NVIC_IPR8(irq) = prio; }

static inline void cm_irq_disable(void) { __asm volatile("cpsid i" ::: "memory"); }
static inline void cm_irq_enable(void) { __asm volatile("cpsie i" ::: "memory"); }
static inline void cm_dsb(void) { __asm volatile("dsb 0xF" ::: "memory"); }
static inline void cm_isb(void) { __asm volatile("isb 0xF" ::: "memory"); }
static inline void cm_wfi(void) { __asm volatile("wfi" ::: "memory"); }

/* PRIMASK save/restore for short critical sections that may nest. */
static inline uint32_t cm_irq_save(void) {
  uint32_t primask;
  __asm volatile("mrs %0, primask\n\tcpsid i" : "=r"(primask)::"memory");
  return primask;
}
static inline void cm_irq_restore(uint32_t primask) {
  __asm volatile("msr primask, %0" ::"r"(primask) : "memory");
}

/* Request a system reset through the SCB; does not return. */
void cm_system_reset(void) __attribute__((noreturn));

#endif
