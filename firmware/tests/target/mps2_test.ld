/* Linker script of the on-target test images: QEMU mps2-an386, code in SSRAM1, data and a
   large stack (table buffers) in SSRAM2/3, the test support code's heap in the 16 MiB PSRAM. */
MEMORY
{
  CODE (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  RAM  (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
  PSRAM (rwx) : ORIGIN = 0x21000000, LENGTH = 16M
}

ENTRY(Reset_Handler)

SECTIONS
{
  .text : ALIGN(256)
  {
    KEEP(*(.isr_vector.core))
    KEEP(*(.isr_vector.irq))
    *(.text .text.*)
    *(.rodata .rodata.*)
    . = ALIGN(4);
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array))
    __init_array_end = .;
    . = ALIGN(4);
  } > CODE

  .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > CODE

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

  /* Kept through a system reset (tests of the reset path). */
  .noinit (NOLOAD) : ALIGN(4) { *(.noinit .noinit.*) } > RAM

  .heap (NOLOAD) : ALIGN(8)
  {
    _heap_start = .;
    . = ORIGIN(PSRAM) + LENGTH(PSRAM);
    _heap_end = .;
  } > PSRAM

  .stack (NOLOAD) : ALIGN(8)
  {
    _sstack = .;
    . += 512K;
    _estack = .;
  } > RAM

  /DISCARD/ : { *(.ARM.attributes.discard) }
}
