/* A Cortex-M4F with 1 MB of flash and 192 kB of RAM (an STM32F407's; the
   128 kB main SRAM here). The vector table is the initial stack pointer and
   the reset handler; everything else is what the program reaches from it. */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 1024K
  RAM   : ORIGIN = 0x20000000, LENGTH = 128K
}

ENTRY(_start);
_stack_top = ORIGIN(RAM) + LENGTH(RAM);

SECTIONS
{
  .vector_table ORIGIN(FLASH) : { LONG(_stack_top); LONG(_start); } > FLASH
  .text : { *(.text .text.*); } > FLASH
  .rodata : ALIGN(4) { *(.rodata .rodata.*); } > FLASH
  .data : ALIGN(4) { *(.data .data.*); } > RAM AT > FLASH
  .bss (NOLOAD) : ALIGN(4) { *(.bss .bss.*); *(COMMON); } > RAM
  /DISCARD/ : { *(.ARM.exidx .ARM.exidx.* .ARM.extab.*); }
}
