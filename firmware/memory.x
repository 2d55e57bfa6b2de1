/* QEMU's mps2-an386 (ARM MPS2 FPGA image AN386, Cortex-M4 with FPU), as QEMU
 * models it (hw/arm/mps2.c):
 *   0x00000000 .. 0x003fffff  ZBT SSRAM1, 4 MiB (code; the vector table at 0)
 *   0x20000000 .. 0x203fffff  ZBT SSRAM2 & 3, 4 MiB (data)
 * QEMU loads the ELF into SSRAM1 and boots from the vector table at 0. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
