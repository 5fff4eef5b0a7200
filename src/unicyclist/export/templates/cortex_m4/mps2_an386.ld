/* mps2_an386.ld: QEMU's mps2-an386 (code in the 4 MiB SSRAM1 at 0, data in SSRAM2/3). */
MEMORY
{
    FLASH (rx) : ORIGIN = 0x00000000, LENGTH = 4M
    RAM (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}
INCLUDE cortex_m4_sections.ld
