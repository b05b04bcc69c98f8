/* QEMU mps2-an500 (Cortex-M7) and mps2-an386 (Cortex-M4): 4 MB of code memory at 0x0
 * used as flash (QEMU loads the ELF's load addresses there), 4 MB of RAM at 0x20000000.
 * Symbols used by startup.c: __stack_top, _sidata, _sdata, _edata, _sbss, _ebss. */

MEMORY
{
  FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

ENTRY(Reset_Handler)

STACK_SIZE = 64K;
__stack_top = ORIGIN(RAM) + LENGTH(RAM);

SECTIONS
{
  /* VTOR resets to 0: the table must be first. Nothing references it, so KEEP it from
   * --gc-sections. */
  .isr_vector :
  {
    KEEP(*(.isr_vector))
  } > FLASH

  .text :
  {
    *(.text .text.* .gnu.linkonce.t.*)
    *(.glue_7) *(.glue_7t) *(.vfp11_veneer) *(.v4_bx)
    KEEP(*(.init))
    KEEP(*(.fini))
  } > FLASH

  .rodata :
  {
    *(.rodata .rodata.* .gnu.linkonce.r.*)
    . = ALIGN(4);
  } > FLASH

  /* Unwind tables: present even with -fno-exceptions (libgcc, C objects). */
  .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > FLASH
  .ARM.exidx :
  {
    __exidx_start = .;
    *(.ARM.exidx* .gnu.linkonce.armexidx.*)
    __exidx_end = .;
  } > FLASH

  /* Walked by __libc_init_array / __libc_fini_array. */
  .preinit_array :
  {
    . = ALIGN(4);
    PROVIDE_HIDDEN(__preinit_array_start = .);
    KEEP(*(.preinit_array*))
    PROVIDE_HIDDEN(__preinit_array_end = .);
  } > FLASH
  .init_array :
  {
    . = ALIGN(4);
    PROVIDE_HIDDEN(__init_array_start = .);
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array*))
    PROVIDE_HIDDEN(__init_array_end = .);
  } > FLASH
  .fini_array :
  {
    . = ALIGN(4);
    PROVIDE_HIDDEN(__fini_array_start = .);
    KEEP(*(SORT(.fini_array.*)))
    KEEP(*(.fini_array*))
    PROVIDE_HIDDEN(__fini_array_end = .);
  } > FLASH

  /* Runs from RAM, stored in flash: startup.c copies _sidata -> [_sdata, _edata). */
  .data : ALIGN(4)
  {
    _sdata = .;
    *(.data .data.* .gnu.linkonce.d.*)
    . = ALIGN(4);
    _edata = .;
  } > RAM AT > FLASH
  _sidata = LOADADDR(.data);

  .bss (NOLOAD) : ALIGN(4)
  {
    _sbss = .;
    *(.bss .bss.* .gnu.linkonce.b.*)
    *(COMMON)
    . = ALIGN(4);
    _ebss = .;
  } > RAM
  /* libnosys' _sbrk would start the heap here; ours always fails (no heap on firmware). */
  PROVIDE(end = _ebss);
  PROVIDE(_end = _ebss);

  /* A real section so the map file and `size` account for it and an overflow of
   * .data + .bss into the stack is a link error. */
  .stack (__stack_top - STACK_SIZE) (NOLOAD) :
  {
    __stack_bottom = .;
    . = . + STACK_SIZE;
  } > RAM
  ASSERT(__stack_bottom >= _ebss, "mps2.ld: .data + .bss overlap the stack")
  ASSERT(. == __stack_top, "mps2.ld: stack not at the top of RAM")

  /* Not allocated; kept so tools see the build attributes. */
  .ARM.attributes 0 : { KEEP(*(.ARM.attributes)) }
}
