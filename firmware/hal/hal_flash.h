/* HAL: non-volatile storage for the two pattern-table slots. */
#ifndef SMA_HAL_FLASH_H
#define SMA_HAL_FLASH_H

#include <stdbool.h>
#include <stdint.h>

/*
 * Two slots (0 and 1), each hal_flash_slot_size() bytes (>= 16 KiB: the store puts a 64-byte
 * header and a table of up to 13292 bytes in it, see store.h). Slots are independent erase
 * units: erasing or writing one never touches the other.
 *
 * Flash semantics the store relies on (ports must provide them, posix and the RAM simulation
 * in the tests reproduce them):
 * - Erased bytes read 0xFF.
 * - Programming can only clear bits (new = old & data); the store only programs erased bytes.
 * - Power-cut semantics: a cut during hal_flash_erase() leaves the slot partially erased
 *   (any byte may be 0xFF or its old value); a cut during hal_flash_write() leaves every byte
 *   before the cut programmed, bytes after it untouched, and the byte at the cut undefined.
 *   Nothing written can change the other slot. The store's commit record is written last,
 *   so any cut leaves either the old table or the complete new one valid.
 * - The slot is memory-mapped for reading (Cortex-M flash, posix mmap/RAM image): the core
 *   validates and plays a table in place from hal_flash_slot_ptr(), it never copies it.
 *
 * Every call is from the main loop, with every coil already off (the store calls
 * hal_pwm_all_off() first). Erase and write may take milliseconds to seconds on real flash and
 * may stall the CPU; the protocol makes erase/commit barrier commands for that reason.
 */

#define HAL_FLASH_SLOTS 2u

/* Size of one slot in bytes. */
uint32_t hal_flash_slot_size(void);

/* Read-only, memory-mapped view of the whole slot (valid for the life of the program). */
const uint8_t *hal_flash_slot_ptr(uint8_t slot);

/* Erase the slot to 0xFF. Returns true on success (verified erased). */
bool hal_flash_erase(uint8_t slot);

/*
 * Program `len` bytes at `offset` in the slot (offset and len multiples of 4, the word size
 * every port supports; offset + len <= slot size). Returns true when the bytes read back as
 * written.
 */
bool hal_flash_write(uint8_t slot, uint32_t offset, const void *data, uint32_t len);

#endif
