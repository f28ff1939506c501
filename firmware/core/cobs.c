/* Consistent Overhead Byte Stuffing (Cheshire & Baker 1999): removes every 0x00
 * from a frame so 0x00 can delimit frames and a receiver resyncs at the next one. */
#include "robot_protocol.h"

size_t rp_cobs_encode(const uint8_t *in, size_t n, uint8_t *out)
{
    size_t code_at = 0; /* where the current block's code byte goes */
    size_t o = 1;
    uint8_t code = 1;
    for (size_t i = 0; i < n; ++i) {
        if (in[i] == 0) {
            out[code_at] = code;
            code_at = o++;
            code = 1;
        } else {
            out[o++] = in[i];
            if (++code == 0xFF) { /* full 254-byte block: no implied zero */
                out[code_at] = code;
                code = 1;
                if (i + 1 == n) {
                    return o; /* canonical form: no empty block after a full one */
                }
                code_at = o++;
            }
        }
    }
    out[code_at] = code;
    return o;
}

int rp_cobs_decode(const uint8_t *in, size_t n, uint8_t *out, size_t cap, size_t *out_n)
{
    size_t i = 0, o = 0;
    if (n == 0) {
        return -1;
    }
    while (i < n) {
        uint8_t code = in[i++];
        if (code == 0) {
            return -1;
        }
        for (uint8_t k = 1; k < code; ++k) {
            if (i >= n || in[i] == 0 || o >= cap) {
                return -1;
            }
            out[o++] = in[i++];
        }
        if (code != 0xFF && i < n) { /* implied zero between blocks */
            if (o >= cap) {
                return -1;
            }
            out[o++] = 0;
        }
    }
    *out_n = o;
    return 0;
}
