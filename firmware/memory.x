/* Memory map of QEMU's mps2-an386 (ARM MPS2 FPGA board, AN386 = Cortex-M4 with FPU):
 *   0x0000_0000  ZBT SSRAM1, 4 MiB: code ("flash"; QEMU loads the image here)
 *   0x2000_0000  ZBT SSRAM2/3, 4 MiB: data
 *
 * FLASH: the first 2 MiB of SSRAM1 for the program (.vector_table, .text, .rodata and the
 *   load image of .data).
 * TESTDATA: the upper 2 MiB of SSRAM1 for the recorded input vector (section .testdata), so
 *   that .text + .rodata are the controller's own figures; a production image has no such
 *   section.
 * RAM: only the motor board's 16 KiB budget of SSRAM2 is declared, so the linker refuses
 *   .data + .bss beyond it, and the stack (from the end of .bss up to 0x2000_4000) is what
 *   is left of the budget; main measures how much of it was used.
 *
 * For a real board replace the three lines with its map (see docs/MOTOR_BOARD.md), e.g. an
 * STM32F446RE (512 KiB flash, 128 KiB SRAM):
 *   FLASH    : ORIGIN = 0x08000000, LENGTH = 384K
 *   TESTDATA : ORIGIN = 0x08060000, LENGTH = 128K
 *   RAM      : ORIGIN = 0x20000000, LENGTH = 128K
 */
MEMORY
{
  FLASH    : ORIGIN = 0x00000000, LENGTH = 2M
  TESTDATA : ORIGIN = 0x00200000, LENGTH = 2M
  RAM      : ORIGIN = 0x20000000, LENGTH = 16K
}

SECTIONS
{
  .testdata : ALIGN(4)
  {
    KEEP(*(.testdata .testdata.*));
  } > TESTDATA
} INSERT AFTER .rodata;
