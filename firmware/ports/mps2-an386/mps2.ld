/* Linker script of the mps2-an386 firmware image: code in SSRAM1 (the "flash" QEMU loads),
   data, table slots and stack in SSRAM2/3. Limited to 1 MiB code / 256 KiB RAM so the figures
   stay those of a small MCU. */
MEMORY
{
  CODE (rx)  : ORIGIN = 0x00000000, LENGTH = 1M
  RAM  (rwx) : ORIGIN = 0x20000000, LENGTH = 256K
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

  /* Not cleared at reset: the reset reason the firmware leaves for itself. */
  .noinit (NOLOAD) : ALIGN(4) { *(.noinit .noinit.*) } > RAM

  .stack (NOLOAD) : ALIGN(8)
  {
    _sstack = .; /* painted at reset: bench/firmware_stack.sh reads the high-water mark */
    . += 8K;
    _estack = .;
  } > RAM
}
