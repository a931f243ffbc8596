/* hal_flash for the mps2 (no flash controller): the two slots live in RAM and are written
   through to a host file over semihosting, so killing QEMU mid-write is a real power cut. */
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "hal_flash.h"
#include "mps2_port.h"
#include "semihost.h"

#define SLOT_SIZE 16384u

static uint8_t flash_img[HAL_FLASH_SLOTS][SLOT_SIZE] __attribute__((aligned(4)));
static int flash_fd = -1;

/* Write `len` bytes of the image at slot/offset to the host file (no-op without one). */
static bool file_sync(uint8_t slot, uint32_t offset, uint32_t len) {
  if (flash_fd < 0) return true;
  if (sh_seek(flash_fd, (uint32_t)slot * SLOT_SIZE + offset) != 0) return false;
  return sh_write(flash_fd, &flash_img[slot][offset], len) == 0;
}

bool mps2_flash_init(const char *path) {
  if (flash_fd >= 0) (void)sh_close(flash_fd); /* re-init (tests): a restart from the file */
  flash_fd = -1;
  memset(flash_img, 0xFF, sizeof flash_img);
  flash_fd = sh_open(path, SH_MODE_RPB);
  if (flash_fd < 0) {
    /* First boot: a new, erased flash. */
    flash_fd = sh_open(path, SH_MODE_WPB);
    if (flash_fd < 0) return false;
  }
  int len = sh_flen(flash_fd);
  uint32_t have = len > 0 ? (uint32_t)len : 0u;
  if (have > sizeof flash_img) have = sizeof flash_img;
  if (have > 0u && (sh_seek(flash_fd, 0u) != 0 || sh_read(flash_fd, flash_img, have) != 0)) {
    (void)sh_close(flash_fd);
    flash_fd = -1;
    memset(flash_img, 0xFF, sizeof flash_img);
    return false;
  }
  /* A short (new) file is extended with erased bytes. */
  for (uint8_t s = 0; s < HAL_FLASH_SLOTS; s++) {
    uint32_t start = (uint32_t)s * SLOT_SIZE;
    if (have < start + SLOT_SIZE) {
      uint32_t from = have > start ? have - start : 0u;
      if (!file_sync(s, from, SLOT_SIZE - from)) return false;
    }
  }
  return true;
}

uint32_t hal_flash_slot_size(void) { return SLOT_SIZE; }

const uint8_t *hal_flash_slot_ptr(uint8_t slot) {
  return slot < HAL_FLASH_SLOTS ? flash_img[slot] : NULL;
}

bool hal_flash_erase(uint8_t slot) {
  if (slot >= HAL_FLASH_SLOTS) return false;
  /* Erase in 1 KiB pieces, each written through, as a sector erase that a cut can interrupt. */
  for (uint32_t off = 0; off < SLOT_SIZE; off += 1024u) {
    memset(&flash_img[slot][off], 0xFF, 1024u);
    if (!file_sync(slot, off, 1024u)) return false;
  }
  for (uint32_t i = 0; i < SLOT_SIZE; i++) {
    if (flash_img[slot][i] != 0xFFu) return false;
  }
  return true;
}

bool hal_flash_write(uint8_t slot, uint32_t offset, const void *data, uint32_t len) {
  const uint8_t *src = data;
  if (slot >= HAL_FLASH_SLOTS || (offset & 3u) != 0u || (len & 3u) != 0u || offset > SLOT_SIZE ||
      len > SLOT_SIZE - offset) {
    return false;
  }
  /* NOR programming: bits only go from 1 to 0. */
  for (uint32_t i = 0; i < len; i++) flash_img[slot][offset + i] &= src[i];
  if (!file_sync(slot, offset, len)) return false;
  return memcmp(&flash_img[slot][offset], src, len) == 0;
}
