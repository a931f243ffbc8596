/* Linker script of the on-target test images: QEMU mps2-an386, code in SSRAM1, data in
   SSRAM2/3, with a heap for the test support code and a large stack for table buffers. */
MEMORY
{
  CODE (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  RAM  (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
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

  .heap (NOLOAD) : ALIGN(8)
  {
    _heap_start = .;
    . += 2M;
    _heap_end = .;
  } > RAM

  .stack (NOLOAD) : ALIGN(8)
  {
    . += 512K;
    _estack = .;
  } > RAM

  /DISCARD/ : { *(.ARM.attributes.discard) }
}
