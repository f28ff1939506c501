/* CRC-16/CCITT-FALSE, bitwise: 68-byte frames at 50 Hz do not justify a
 * 512-byte table in the Mega's 8 KiB of RAM (or flash reads via pgm_read). */
#include "robot_protocol.h"

uint16_t rp_crc16_update(uint16_t crc, const uint8_t *data, size_t n)
{
    for (size_t i = 0; i < n; ++i) {
        crc ^= (uint16_t)((uint16_t)data[i] << 8);
        for (uint8_t b = 0; b < 8; ++b) {
            crc = (crc & 0x8000u) ? (uint16_t)((crc << 1) ^ 0x1021u) : (uint16_t)(crc << 1);
        }
    }
    return crc;
}

uint16_t rp_crc16(const uint8_t *data, size_t n)
{
    return rp_crc16_update(0xFFFFu, data, n);
}
