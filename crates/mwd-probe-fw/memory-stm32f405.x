/* STM32F405/F407 (1 MiB flash, 128 KiB SRAM at 0x2000_0000), the probe board and
 * QEMU's netduinoplus2 alike (QEMU maps 192 KiB of SRAM; the image uses 128).
 *
 * Flash sectors: 0–3 16 KiB each from 0x0800_0000, 4 64 KiB, 5–11 128 KiB.
 * - sector 0: the vector table (the core boots from it);
 * - sectors 1 and 2: the calibration store (STORE, src/board/stm32f4/flash.rs),
 *   no section goes there, so programming the image leaves it as it was
 *   (probe-rs and OpenOCD erase only the sectors the image occupies);
 * - from sector 3: the code and read-only data (_stext).
 * Its address is also board::flash::BASE (checked at boot); in QEMU a
 * `-device loader,file=IMAGE,addr=0x08004000` preloads it.
 */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 1M
  RAM   : ORIGIN = 0x20000000, LENGTH = 128K
}

_stext = 0x0800C000;
__store_start = 0x08004000;
__store_end = 0x0800C000;
