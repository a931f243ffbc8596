/* Cortex-M reset path shared by the ports: channel pins low first, then FPU, .data, .bss, main. */
#include <stdint.h>

#include "cortexm.h"
#include "cm_startup.h"

/* Symbols from the port's linker script. */
extern uint32_t _sidata[], _sdata[], _edata[], _sbss[], _ebss[], _sstack[], _estack[];

int main(void);

void Reset_Handler(void) __attribute__((noreturn, used));
void cm_default_handler(void) __attribute__((used));

/* Core exceptions nobody claims land in cm_default_handler. */
#define CM_WEAK_HANDLER(name) void name(void) __attribute__((weak, alias("cm_default_handler")))
CM_WEAK_HANDLER(NMI_Handler);
CM_WEAK_HANDLER(HardFault_Handler);
CM_WEAK_HANDLER(MemManage_Handler);
CM_WEAK_HANDLER(BusFault_Handler);
CM_WEAK_HANDLER(UsageFault_Handler);
CM_WEAK_HANDLER(SVC_Handler);
CM_WEAK_HANDLER(DebugMon_Handler);
CM_WEAK_HANDLER(PendSV_Handler);
CM_WEAK_HANDLER(SysTick_Handler);

/* The first 16 words of the vector table; the port appends its IRQ vectors (.isr_vector.irq). */
__attribute__((section(".isr_vector.core"), used)) const cm_vector cm_core_vectors[16] = {
    (cm_vector)(uintptr_t)_estack,
    Reset_Handler,
    NMI_Handler,
    HardFault_Handler,
    MemManage_Handler,
    BusFault_Handler,
    UsageFault_Handler,
    0,
    0,
    0,
    0,
    SVC_Handler,
    DebugMon_Handler,
    0,
    PendSV_Handler,
    SysTick_Handler,
};

void Reset_Handler(void) {
  /* Safety first: nothing, not even RAM init, runs before every coil is driven off. The port's
     function touches peripheral registers only (no .data, no .bss). */
  cm_port_pins_off_at_reset();

  /* FPU on before any compiled code might touch an FP register. */
  SCB_CPACR |= SCB_CPACR_CP10_CP11_FULL;
  cm_dsb();
  cm_isb();

  /* Paint the unused stack so its high-water mark can be read later (bench/firmware_stack.sh):
     from the bottom up to 64 bytes below the live frame. */
  uint32_t sp;
  __asm volatile("mov %0, sp" : "=r"(sp));
  for (volatile uint32_t *p = _sstack; (uint32_t)(uintptr_t)p < sp - 64u; p++) *p = CM_STACK_PAINT;

  /* Word loops written with volatile so the compiler cannot turn them into library calls. */
  volatile uint32_t *dst = _sdata;
  const uint32_t *src = _sidata;
  while (dst < _edata) *dst++ = *src++;
  for (dst = _sbss; dst < _ebss;) *dst++ = 0u;

  SCB_VTOR = (uint32_t)(uintptr_t)cm_core_vectors;
  /* Trap divide by zero and unaligned word accesses the core should never do. */
  SCB_CCR |= (1u << 4);
  cm_dsb();
  cm_isb();

  cm_main_returned(main());
  cm_system_reset();
}

/* main never returns on a board; if it does, start over with the coils off. The target test
   image overrides this to exit QEMU with main's status. */
__attribute__((weak)) void cm_main_returned(int rc) { (void)rc; }

/* Unclaimed exception or fault: coils off, let the port report it, then reset. */
void cm_default_handler(void) {
  cm_port_pins_off_at_reset();
  uint32_t ipsr;
  __asm volatile("mrs %0, ipsr" : "=r"(ipsr));
  cm_port_fatal(ipsr & 0x1FFu);
  cm_system_reset();
}

__attribute__((weak)) void cm_port_fatal(uint32_t exception) { (void)exception; }

void cm_system_reset(void) {
  cm_dsb();
  SCB_AIRCR = SCB_AIRCR_VECTKEY | SCB_AIRCR_SYSRESETREQ;
  cm_dsb();
  for (;;) {
  }
}
