/* QEMU mps2-an386 (Cortex-M4 with FPU), the default board: 4 MiB code SSRAM at 0, 4 MiB data SSRAM.
 *
 * FLASH: the image (its loadable sections; QEMU copies them in again at every
 * system reset).
 * STORE: the calibration store's flash (src/board/flash.rs: 4 sectors of 16 KiB,
 * driven with NOR rules). No section goes there, so nothing QEMU loads from the
 * image touches it and it keeps what the store wrote across a system reset; a
 * `-device loader,file=IMAGE,addr=0x200000` preloads it. Its address is also
 * board::flash::BASE (checked at boot).
 */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 2M
  STORE : ORIGIN = 0x00200000, LENGTH = 64K
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}

__store_start = ORIGIN(STORE);
__store_end = ORIGIN(STORE) + LENGTH(STORE);
