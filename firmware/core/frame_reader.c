/* Streaming frame reader: splits a byte stream at 0x00 and never trusts a frame
 * that failed any check; it only counts it, so garbage on the line cannot act. */
#include "robot_protocol.h"

void rp_reader_init(rp_reader_t *r)
{
    r->len = 0;
    r->overflow = 0;
    for (uint8_t i = 0; i < RP_ERR_COUNT; ++i) {
        r->errors[i] = 0;
    }
}

int rp_reader_push(rp_reader_t *r, uint8_t byte, rp_frame_t *out)
{
    if (byte != RP_DELIMITER) {
        if (r->len < sizeof r->buf) {
            r->buf[r->len++] = byte;
        } else {
            r->overflow = 1;
        }
        return 0;
    }
    /* delimiter: close the frame */
    uint8_t len = r->len;
    uint8_t overflow = r->overflow;
    r->len = 0;
    r->overflow = 0;
    if (overflow) {
        r->errors[RP_ERR_LENGTH]++;
        return 0;
    }
    if (len == 0) {
        return 0; /* back-to-back delimiters are idle fill, not errors */
    }
    rp_error_t e = rp_decode(r->buf, len, out);
    r->errors[e]++;
    return e == RP_OK;
}
