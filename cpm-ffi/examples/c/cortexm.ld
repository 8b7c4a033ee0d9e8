/* The C firmware's sections, after the machine's MEMORY (FLASH, RAM) of the
 * Rust firmware's layout: link with -T memory-<board>.x -T cortexm.ld
 * (examples/firmware/memory-microbit.x, memory-mps2-an386.x). */
ENTRY(Reset_Handler)
_estack = ORIGIN(RAM) + LENGTH(RAM);

SECTIONS
{
  .vector_table ORIGIN(FLASH) : { KEEP(*(.vector_table)) } > FLASH
  .text : { *(.text .text.*) } > FLASH
  .rodata : { *(.rodata .rodata.*) . = ALIGN(4); } > FLASH
  _sidata = LOADADDR(.data);
  .data : { _sdata = .; *(.data .data.*) . = ALIGN(4); _edata = .; } > RAM AT > FLASH
  .bss (NOLOAD) : { _sbss = .; *(.bss .bss.* COMMON) . = ALIGN(4); _ebss = .; } > RAM
  /* The library aborts on panic (and links only if none is reachable):
     nothing unwinds, as in cortex-m-rt's link.x. */
  /DISCARD/ : { *(.ARM.exidx .ARM.exidx.* .ARM.extab.* .eh_frame) }
}
