/* MPS2 AN385 / AN386 (Cortex-M3 / M4): code in the 4 MB ZBT SRAM at 0, data in the 4 MB
   at 0x20000000. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
