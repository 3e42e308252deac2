/* Linker script of the image on an STM32F405/407 (1 MiB flash at 0x08000000, 128 KiB SRAM at 0x20000000).
 * The stack is a fixed region after .bss (AP_STACK bytes), so `size` reports the whole RAM
 * the image needs; a real board changes MEMORY only. */
ENTRY(reset_handler)

MEMORY
{
  FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 896K /* sectors 0-10; sector 11 holds the settings */
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}

AP_STACK = DEFINED(AP_STACK) ? AP_STACK : 2048;

SECTIONS
{
  .text :
  {
    KEEP(*(.vectors))
    *(.text .text.*)
    *(.rodata .rodata.*)
    . = ALIGN(4);
  } > FLASH

  .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > FLASH

  . = ALIGN(4);
  __data_load = .;
  .data : AT(__data_load)
  {
    __data_start = .;
    *(.data .data.*)
    . = ALIGN(4);
    __data_end = .;
  } > RAM

  .bss (NOLOAD) :
  {
    __bss_start__ = .;
    *(.bss .bss.*)
    *(COMMON)
    . = ALIGN(4);
    __bss_end__ = .;
  } > RAM

  .stack (NOLOAD) :
  {
    . = ALIGN(8);
    __stack_bottom = .;
    . += AP_STACK;
    __stack = .;
  } > RAM
}
