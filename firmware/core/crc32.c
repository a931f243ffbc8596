/* CRC-32/ISO-HDLC (zlib/PNG) used for the pattern table's integrity check and identity. */
#include "sma/table.h"

/*
 * Nibble-wise table: 64 bytes of constant data instead of the usual 1 KiB, a fair trade on a
 * board that checks a 13 kB table once per upload or boot. Entry i is the CRC register update
 * for the low nibble value i of the reflected polynomial 0xEDB88320.
 */
static const uint32_t crc_nibble[16] = {
    0x00000000u, 0x1DB71064u, 0x3B6E20C8u, 0x26D930ACu, 0x76DC4190u, 0x6B6B51F4u,
    0x4DB26158u, 0x5005713Cu, 0xEDB88320u, 0xF00F9344u, 0xD6D6A3E8u, 0xCB61B38Cu,
    0x9B64C2B0u, 0x86D3D2D4u, 0xA00AE278u, 0xBDBDF21Cu,
};

uint32_t sma_crc32(uint32_t crc, const void *data, size_t len) {
  const uint8_t *p = (const uint8_t *)data;
  /* The register holds the complement between calls, so chaining works like zlib's crc32(). */
  uint32_t r = ~crc;
  size_t i;
  for (i = 0; i < len; i++) {
    r ^= p[i];
    r = (r >> 4) ^ crc_nibble[r & 0x0Fu];
    r = (r >> 4) ^ crc_nibble[r & 0x0Fu];
  }
  return ~r;
}
