/* Field-by-field little-endian (de)serialization of the frames in
 * robot_protocol.h. No struct memcpy: the AVR (16-bit int, no padding) and the
 * host (32-bit int, padded structs) must produce the same bytes. */
#include "robot_protocol.h"

typedef struct {
    uint8_t *p;
} wcur_t;

typedef struct {
    const uint8_t *p;
} rcur_t;

static void put_u8(wcur_t *c, uint8_t v) { *c->p++ = v; }
static void put_u16(wcur_t *c, uint16_t v)
{
    put_u8(c, (uint8_t)(v & 0xFFu));
    put_u8(c, (uint8_t)(v >> 8));
}
static void put_u32(wcur_t *c, uint32_t v)
{
    put_u16(c, (uint16_t)(v & 0xFFFFu));
    put_u16(c, (uint16_t)(v >> 16));
}
static void put_i16(wcur_t *c, int16_t v) { put_u16(c, (uint16_t)v); }
static void put_i32(wcur_t *c, int32_t v) { put_u32(c, (uint32_t)v); }

static uint8_t get_u8(rcur_t *c) { return *c->p++; }
static uint16_t get_u16(rcur_t *c)
{
    uint16_t lo = get_u8(c);
    uint16_t hi = get_u8(c);
    return (uint16_t)(lo | (uint16_t)(hi << 8));
}
static uint32_t get_u32(rcur_t *c)
{
    uint32_t lo = get_u16(c);
    uint32_t hi = get_u16(c);
    return lo | (hi << 16);
}
static int16_t get_i16(rcur_t *c) { return (int16_t)get_u16(c); }
static int32_t get_i32(rcur_t *c) { return (int32_t)get_u32(c); }

const char *rp_error_name(rp_error_t e)
{
    switch (e) {
    case RP_OK: return "ok";
    case RP_ERR_CRC: return "crc";
    case RP_ERR_COBS: return "cobs";
    case RP_ERR_VERSION: return "version";
    case RP_ERR_LENGTH: return "length";
    case RP_ERR_TYPE: return "unknown_type";
    default: return "?";
    }
}

uint8_t rp_body_size(uint8_t type)
{
    switch (type) {
    case RP_T_WHEEL_CMD: return RP_WHEEL_CMD_SIZE;
    case RP_T_CONFIG: return RP_CONFIG_SIZE;
    case RP_T_PING: return RP_PING_SIZE;
    case RP_T_TELEMETRY: return RP_TELEMETRY_SIZE;
    case RP_T_PONG: return RP_PONG_SIZE;
    default: return 0;
    }
}

static void put_body(wcur_t *c, const rp_frame_t *f)
{
    uint8_t i;
    switch (f->type) {
    case RP_T_WHEEL_CMD:
        put_i16(c, f->u.wheel_cmd.left_mrad_s);
        put_i16(c, f->u.wheel_cmd.right_mrad_s);
        break;
    case RP_T_CONFIG: {
        const rp_config_t *k = &f->u.config;
        put_i32(c, k->kp_q16);
        put_i32(c, k->ki_q16);
        put_i32(c, k->kd_q16);
        put_u16(c, k->i_limit_pwm);
        put_u8(c, k->deadband_left);
        put_u8(c, k->deadband_right);
        put_u8(c, k->pwm_limit);
        put_u16(c, k->watchdog_ms);
        put_u16(c, k->ticks_per_rev);
        put_u16(c, k->speed_limit_mrad_s);
        break;
    }
    case RP_T_PING:
        put_u32(c, f->u.ping.nonce);
        break;
    case RP_T_PONG:
        put_u32(c, f->u.pong.nonce);
        put_u32(c, f->u.pong.time_ms);
        break;
    case RP_T_TELEMETRY: {
        const rp_telemetry_t *t = &f->u.telemetry;
        put_u32(c, t->time_ms);
        put_i32(c, t->enc_left);
        put_i32(c, t->enc_right);
        for (i = 0; i < RP_IR_COUNT; ++i) put_u16(c, t->ir[i]);
        for (i = 0; i < 3; ++i) put_i16(c, t->accel[i]);
        for (i = 0; i < 3; ++i) put_i16(c, t->gyro[i]);
        put_u16(c, t->status);
        put_u16(c, t->err_crc);
        put_u16(c, t->err_cobs);
        put_u16(c, t->err_version);
        put_u16(c, t->err_length);
        put_u16(c, t->err_type);
        put_u16(c, t->rejected);
        put_u16(c, t->last_cmd_seq);
        put_u16(c, t->cmd_age_ms);
        put_i16(c, t->pwm_left);
        put_i16(c, t->pwm_right);
        put_i16(c, t->speed_left_mrad_s);
        put_i16(c, t->speed_right_mrad_s);
        break;
    }
    default:
        break;
    }
}

static void get_body(rcur_t *c, rp_frame_t *f)
{
    uint8_t i;
    switch (f->type) {
    case RP_T_WHEEL_CMD:
        f->u.wheel_cmd.left_mrad_s = get_i16(c);
        f->u.wheel_cmd.right_mrad_s = get_i16(c);
        break;
    case RP_T_CONFIG: {
        rp_config_t *k = &f->u.config;
        k->kp_q16 = get_i32(c);
        k->ki_q16 = get_i32(c);
        k->kd_q16 = get_i32(c);
        k->i_limit_pwm = get_u16(c);
        k->deadband_left = get_u8(c);
        k->deadband_right = get_u8(c);
        k->pwm_limit = get_u8(c);
        k->watchdog_ms = get_u16(c);
        k->ticks_per_rev = get_u16(c);
        k->speed_limit_mrad_s = get_u16(c);
        break;
    }
    case RP_T_PING:
        f->u.ping.nonce = get_u32(c);
        break;
    case RP_T_PONG:
        f->u.pong.nonce = get_u32(c);
        f->u.pong.time_ms = get_u32(c);
        break;
    case RP_T_TELEMETRY: {
        rp_telemetry_t *t = &f->u.telemetry;
        t->time_ms = get_u32(c);
        t->enc_left = get_i32(c);
        t->enc_right = get_i32(c);
        for (i = 0; i < RP_IR_COUNT; ++i) t->ir[i] = get_u16(c);
        for (i = 0; i < 3; ++i) t->accel[i] = get_i16(c);
        for (i = 0; i < 3; ++i) t->gyro[i] = get_i16(c);
        t->status = get_u16(c);
        t->err_crc = get_u16(c);
        t->err_cobs = get_u16(c);
        t->err_version = get_u16(c);
        t->err_length = get_u16(c);
        t->err_type = get_u16(c);
        t->rejected = get_u16(c);
        t->last_cmd_seq = get_u16(c);
        t->cmd_age_ms = get_u16(c);
        t->pwm_left = get_i16(c);
        t->pwm_right = get_i16(c);
        t->speed_left_mrad_s = get_i16(c);
        t->speed_right_mrad_s = get_i16(c);
        break;
    }
    default:
        break;
    }
}

size_t rp_encode(const rp_frame_t *f, uint8_t *out, size_t cap)
{
    uint8_t raw[RP_MAX_RAW];
    uint8_t body = rp_body_size(f->type);
    if (body == 0) {
        return 0;
    }
    size_t raw_n = RP_OVERHEAD + body;
    size_t need = raw_n + raw_n / 254u + 1u + 1u;
    if (cap < need) {
        return 0;
    }
    wcur_t c = {raw};
    put_u8(&c, f->version);
    put_u8(&c, f->type);
    put_u16(&c, f->seq);
    put_body(&c, f);
    put_u16(&c, rp_crc16(raw, raw_n - RP_CRC_SIZE));
    size_t n = rp_cobs_encode(raw, raw_n, out);
    out[n++] = RP_DELIMITER;
    return n;
}

rp_error_t rp_decode(const uint8_t *cobs, size_t n, rp_frame_t *out)
{
    uint8_t raw[RP_MAX_RAW];
    size_t raw_n = 0;
    if (n > RP_MAX_ENCODED) {
        return RP_ERR_LENGTH; /* cannot be any frame we know; do not even decode */
    }
    if (rp_cobs_decode(cobs, n, raw, sizeof raw, &raw_n) != 0) {
        return RP_ERR_COBS;
    }
    if (raw_n < RP_OVERHEAD) {
        return RP_ERR_LENGTH;
    }
    uint16_t want = (uint16_t)(raw[raw_n - 2] | (uint16_t)(raw[raw_n - 1] << 8));
    if (rp_crc16(raw, raw_n - RP_CRC_SIZE) != want) {
        return RP_ERR_CRC;
    }
    rcur_t c = {raw};
    out->version = get_u8(&c);
    out->type = get_u8(&c);
    out->seq = get_u16(&c);
    if (out->version != RP_VERSION) {
        return RP_ERR_VERSION;
    }
    uint8_t body = rp_body_size(out->type);
    if (body == 0) {
        return RP_ERR_TYPE;
    }
    if (raw_n != (size_t)RP_OVERHEAD + body) {
        return RP_ERR_LENGTH;
    }
    get_body(&c, out);
    return RP_OK;
}
