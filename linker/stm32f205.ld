/* STM32F205 (1 MiB flash, 112 + 16 KiB SRAM, no CCM; QEMU netduino2) for the fsmc firmware.
 * The same layout as linker/stm32f405.ld without the F4's CCM.
 *
 * The main stack sits at the BOTTOM of SRAM (0x20000000 up to _estack): it grows down, so an
 * overflow runs below 0x20000000 into reserved address space and faults at once instead of
 * corrupting .data/.bss. There is no heap: nothing here defines one and the firmware does not
 * provide _sbrk, so any reference to malloc/operator new fails the link. */
ENTRY(Reset_Handler)

MEMORY
{
  FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 1024K
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}

_stack_size = 8K;

SECTIONS
{
  .isr_vector : ALIGN(4)
  {
    KEEP(*(.isr_vector))
  } > FLASH

  .text : ALIGN(4)
  {
    KEEP(*(.fsmc_board))  /* "FSMC-QEMU-MACHINE=...": fsmc-pil reads the machine from the image */
    *(.text .text.*)
    *(.rodata .rodata.*)
    . = ALIGN(4);
    __preinit_array_start = .;
    KEEP(*(.preinit_array))
    __preinit_array_end = .;
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array))
    __init_array_end = .;
    . = ALIGN(4);
  } > FLASH

  .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > FLASH

  /* The stack first, at the bottom of RAM. */
  .stack (NOLOAD) : ALIGN(8)
  {
    _sstack = .;
    . = . + _stack_size;
    . = ALIGN(8);
    _estack = .;
  } > RAM

  .data : ALIGN(4)
  {
    _sdata = .;
    *(.data .data.*)
    . = ALIGN(4);
    _edata = .;
  } > RAM AT > FLASH
  _sidata = LOADADDR(.data);

  .bss (NOLOAD) : ALIGN(4)
  {
    _sbss = .;
    *(.bss .bss.*)
    *(COMMON)
    . = ALIGN(4);
    _ebss = .;
  } > RAM

  /* Fault records survive a reset (not zeroed by the start-up code). */
  .noinit (NOLOAD) : ALIGN(4)
  {
    *(.noinit .noinit.*)
  } > RAM

  /DISCARD/ : { *(.ARM.attributes) *(.comment) }
}
