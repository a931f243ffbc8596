/* Linker script of the STM32F405/407 image (1 MiB flash, 128 KiB SRAM1+2). Flash sector 0 holds
   the vector table and the startup code; sectors 1 and 2 (16 KiB each) are the two table slots
   and are never part of the image; the application continues at sector 3. */
MEMORY
{
  BOOT  (rx)  : ORIGIN = 0x08000000, LENGTH = 16K   /* sector 0 */
  SLOTS (r)   : ORIGIN = 0x08004000, LENGTH = 32K   /* sectors 1-2: table slots 0 and 1 */
  FLASH (rx)  : ORIGIN = 0x0800C000, LENGTH = 976K  /* sectors 3-11 */
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}

ENTRY(Reset_Handler)

SECTIONS
{
  .boot : ALIGN(512)
  {
    KEEP(*(.isr_vector.core))
    KEEP(*(.isr_vector.irq))
    *startup.c.obj(.text .text.*)
    . = ALIGN(4);
  } > BOOT

  .text : ALIGN(4)
  {
    *(.text .text.*)
    *(.rodata .rodata.*)
    . = ALIGN(4);
  } > FLASH

  .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > FLASH

  _sidata = ALIGN(4);
  .data : AT(_sidata) ALIGN(4)
  {
    _sdata = .;
    *(.data .data.*)
    /* Never empty: objcopy would place an empty .data at its RAM address and write a
       400 MB .bin spanning flash to RAM. */
    LONG(0)
    . = ALIGN(4);
    _edata = .;
  } > RAM

  .bss (NOLOAD) : ALIGN(4)
  {
    _sbss = .;
    *(.bss .bss.*)
    *(COMMON)
    . = ALIGN(4);
    _ebss = .;
  } > RAM

  .noinit (NOLOAD) : ALIGN(4) { *(.noinit .noinit.*) } > RAM

  .stack (NOLOAD) : ALIGN(8)
  {
    _sstack = .; /* painted at reset: bench/firmware_stack.sh reads the high-water mark */
    . += 8K;
    _estack = .;
  } > RAM
}
