/* board_template.ld: a real STM32-class Cortex-M4F (here an STM32F4 with 512 KiB of
   flash at 0x08000000 and 128 KiB of SRAM at 0x20000000): set ORIGIN and LENGTH to
   your chip's reference manual. */
MEMORY
{
    FLASH (rx) : ORIGIN = 0x08000000, LENGTH = 512K
    RAM (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}
INCLUDE cortex_m4_sections.ld
