/* The SITL images' memory: the RAM of an STM32H743 modelled in QEMU mps2's 4 MB at 0x20000000.
 *
 *   region    size   on the H743                holds here
 *   SRAM_D2   288K   SRAM1-3 (0x30000000)       .data, .bss, .shared: the transition queue and
 *                                               the parameter snapshot both sides touch, the
 *                                               policy blob buffer
 *   AXI_SRAM  512K   AXI SRAM (0x24000000)      .learner: networks, optimizer state,
 *                                               workspaces, the sampled batch and the replay
 *   DTCM      128K   DTCM (0x20000000)          .control: the control side (its rollout copy of
 *                                               the networks, oracle, link buffers), then the
 *                                               64 KB stack at the top
 *
 * The sizes are the part's; the addresses are QEMU's (the part's are not mapped there). Each
 * output section is confined to its region, so a learner, replay or control side that does not
 * fit fails the link ("region `AXI_SRAM' overflowed"). Objects go to their region with
 * __attribute__((section(".learner"))) and the like.
 *
 * startup.c copies .data and zeroes [_sbss, _ebss): here that range runs from .bss over
 * .shared, .learner and .control (and the unused gaps between them), and stops below the stack.
 */

MEMORY
{
  FLASH    (rx)  : ORIGIN = 0x00000000, LENGTH = 2M
  SRAM_D2  (rwx) : ORIGIN = 0x20000000, LENGTH = 288K
  AXI_SRAM (rwx) : ORIGIN = 0x20048000, LENGTH = 512K
  DTCM     (rwx) : ORIGIN = 0x200C8000, LENGTH = 128K
}

ENTRY(Reset_Handler)

STACK_SIZE = 64K;
__stack_top = ORIGIN(DTCM) + LENGTH(DTCM);

SECTIONS
{
  .isr_vector : { KEEP(*(.isr_vector)) } > FLASH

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

  .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > FLASH
  .ARM.exidx :
  {
    __exidx_start = .;
    *(.ARM.exidx* .gnu.linkonce.armexidx.*)
    __exidx_end = .;
  } > FLASH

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

  .data : ALIGN(4)
  {
    _sdata = .;
    *(.data .data.* .gnu.linkonce.d.*)
    . = ALIGN(4);
    _edata = .;
  } > SRAM_D2 AT > FLASH
  _sidata = LOADADDR(.data);

  .bss (NOLOAD) : ALIGN(64)
  {
    _sbss = .;
    *(.bss .bss.* .gnu.linkonce.b.*)
    *(COMMON)
    . = ALIGN(4);
  } > SRAM_D2
  PROVIDE(end = .);
  PROVIDE(_end = .);

  .shared (NOLOAD) : ALIGN(64)
  {
    __shared_start = .;
    *(.shared .shared.*)
    . = ALIGN(4);
    __shared_end = .;
  } > SRAM_D2

  .learner (NOLOAD) : ALIGN(64)
  {
    __learner_start = .;
    *(.learner .learner.*)
    . = ALIGN(4);
    __learner_end = .;
  } > AXI_SRAM

  .control (NOLOAD) : ALIGN(64)
  {
    __control_start = .;
    *(.control .control.*)
    . = ALIGN(4);
    __control_end = .;
    _ebss = .;
  } > DTCM

  .stack (__stack_top - STACK_SIZE) (NOLOAD) :
  {
    __stack_bottom = .;
    . = . + STACK_SIZE;
  } > DTCM
  ASSERT(__stack_bottom >= _ebss, "sitl.ld: .control overlaps the stack")
  ASSERT(. == __stack_top, "sitl.ld: stack not at the top of DTCM")

  /* The learner region's size, for the image to report. */
  __learner_region_bytes = LENGTH(AXI_SRAM);

  .ARM.attributes 0 : { KEEP(*(.ARM.attributes)) }
}
