/*
 * robot_protocol.h - THE wire protocol between the host (motor bridge) and the
 * motor board. Written once: the firmware, the host unit tests, libboardcore.so
 * and (by hand, checked against the shared fixtures) services/boardproto follow it.
 * PROTOCOL.md is the prose version of this header.
 *
 * Wire format, 115200 baud 8N1:
 *   frame   = COBS(raw) 0x00
 *   raw     = version:u8 type:u8 seq:u16 body[...] crc:u16
 *   crc     = CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection,
 *             xorout 0x0000; check("123456789") = 0x29B1) over version..body.
 * All multi-byte fields are little-endian and serialized field by field (no
 * struct memcpy), so host and AVR agree whatever their padding and int width.
 *
 * Decode checks run in this order and the first failure names the error:
 *   length (encoded longer than RP_MAX_ENCODED) -> cobs -> length (raw shorter
 *   than header+crc) -> crc -> version -> unknown_type -> length (body size
 *   differs from the type's fixed size).
 *
 * Pure C99 with <stdint.h>: builds with avr-gcc and with the host compiler.
 */
#ifndef ROBOT_PROTOCOL_H
#define ROBOT_PROTOCOL_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define RP_VERSION 1u
#define RP_BAUD 115200ul
#define RP_DELIMITER 0x00u

#define RP_HEADER_SIZE 4u /* version, type, seq */
#define RP_CRC_SIZE 2u
#define RP_OVERHEAD (RP_HEADER_SIZE + RP_CRC_SIZE)

/* Frame types. Host to board: 0x01..0x7F. Board to host: 0x81..0xFF. */
enum rp_type {
    RP_T_WHEEL_CMD = 0x01, /* wheel speed set-points */
    RP_T_CONFIG = 0x02,    /* PID gains, dead-band, limits, watchdog */
    RP_T_PING = 0x03,      /* liveness probe, answered by PONG */
    RP_T_TELEMETRY = 0x81, /* sent at 50 Hz */
    RP_T_PONG = 0x82       /* answer to PING */
};

/* Body sizes in bytes (fixed per type; a mismatch is a length error). */
#define RP_WHEEL_CMD_SIZE 4u
#define RP_CONFIG_SIZE 23u
#define RP_PING_SIZE 4u
#define RP_TELEMETRY_SIZE 62u
#define RP_PONG_SIZE 8u

#define RP_MAX_BODY RP_TELEMETRY_SIZE
#define RP_MAX_RAW (RP_OVERHEAD + RP_MAX_BODY)
/* COBS adds one byte per 254 started; plus the delimiter. */
#define RP_MAX_ENCODED (RP_MAX_RAW + RP_MAX_RAW / 254u + 1u)
#define RP_MAX_WIRE (RP_MAX_ENCODED + 1u)

/* Fixed-point scales. */
#define RP_MRAD_PER_RAD 1000      /* wheel speeds: int16 milli-rad/s */
#define RP_Q16_ONE 65536l         /* PID gains: int32 Q16.16 */

/* WHEEL_CMD: signed wheel angular speed, milli-rad/s, positive drives forward. */
typedef struct {
    int16_t left_mrad_s;
    int16_t right_mrad_s;
} rp_wheel_cmd_t;

/* CONFIG: applied as a whole, or refused as a whole (telemetry.rejected++) when a
 * value is out of range (see PROTOCOL.md). Gains are in PWM counts per rad/s
 * (kp), per rad (ki) and per rad/s^2 (kd). */
typedef struct {
    int32_t kp_q16;
    int32_t ki_q16;
    int32_t kd_q16;
    uint16_t i_limit_pwm;        /* |integral term| clamp, PWM counts */
    uint8_t deadband_left;       /* PWM feed-forward added to a non-zero set-point */
    uint8_t deadband_right;
    uint8_t pwm_limit;           /* |PWM| output clamp, 1..255 */
    uint16_t watchdog_ms;        /* stop motors this long after the last command */
    uint16_t ticks_per_rev;      /* encoder counts per wheel revolution */
    uint16_t speed_limit_mrad_s; /* |set-point| clamp */
} rp_config_t;

typedef struct {
    uint32_t nonce;
} rp_ping_t;

typedef struct {
    uint32_t nonce;   /* echoed from the PING */
    uint32_t time_ms; /* board time when answered */
} rp_pong_t;

/* Status flags in telemetry.status. */
#define RP_ST_IMU_MISSING (1u << 0)      /* last I2C read of the IMU timed out / NACKed */
#define RP_ST_WATCHDOG_TRIPPED (1u << 1) /* motors stopped by the watchdog; cleared by a command */
#define RP_ST_MOTORS_ENABLED (1u << 2)   /* a valid WHEEL_CMD is in force */
#define RP_ST_HOST_SEEN (1u << 3)        /* a valid frame arrived since boot */
#define RP_ST_SAT_LEFT (1u << 4)         /* left PWM hit pwm_limit this period */
#define RP_ST_SAT_RIGHT (1u << 5)
#define RP_ST_RX_OVERFLOW (1u << 6)      /* UART receive buffer overflowed (latched) */
#define RP_ST_TX_OVERFLOW (1u << 7)      /* a board frame was dropped: TX full (latched) */
#define RP_ST_CONFIG_APPLIED (1u << 8)   /* a CONFIG frame replaced the defaults */

#define RP_IR_COUNT 6u

/* TELEMETRY, 50 Hz. Counters wrap modulo 2^16; the host works with differences. */
typedef struct {
    uint32_t time_ms;          /* board time since reset */
    int32_t enc_left;          /* cumulative encoder counts */
    int32_t enc_right;
    uint16_t ir[RP_IR_COUNT];  /* raw 10-bit ADC, channels 0..5 */
    int16_t accel[3];          /* MPU-6050 raw, x y z; 0 when the IMU is missing */
    int16_t gyro[3];
    uint16_t status;           /* RP_ST_* */
    uint16_t err_crc;          /* frames dropped per error kind */
    uint16_t err_cobs;
    uint16_t err_version;
    uint16_t err_length;
    uint16_t err_type;
    uint16_t rejected;         /* well-formed CONFIG frames refused for their values */
    uint16_t last_cmd_seq;     /* seq of the last host frame acted upon */
    uint16_t cmd_age_ms;       /* ms since the last WHEEL_CMD, saturates at 65535 */
    int16_t pwm_left;          /* signed PWM applied, -255..255 */
    int16_t pwm_right;
    int16_t speed_left_mrad_s; /* measured wheel speed */
    int16_t speed_right_mrad_s;
} rp_telemetry_t;

typedef struct {
    uint8_t version;
    uint8_t type;
    uint16_t seq;
    union {
        rp_wheel_cmd_t wheel_cmd;
        rp_config_t config;
        rp_ping_t ping;
        rp_pong_t pong;
        rp_telemetry_t telemetry;
    } u;
} rp_frame_t;

typedef enum {
    RP_OK = 0,
    RP_ERR_CRC,
    RP_ERR_COBS,
    RP_ERR_VERSION,
    RP_ERR_LENGTH,
    RP_ERR_TYPE, /* unknown_type */
    RP_ERR_COUNT
} rp_error_t;

/* Name of an error kind as used in fixtures.json and by boardproto ("crc", ...). */
const char *rp_error_name(rp_error_t e);

/* CRC-16/CCITT-FALSE; rp_crc16_update lets a caller run it over pieces. */
uint16_t rp_crc16_update(uint16_t crc, const uint8_t *data, size_t n);
uint16_t rp_crc16(const uint8_t *data, size_t n);

/* COBS. encode: out needs n + n/254 + 1 bytes; returns bytes written (no delimiter).
 * decode: returns 0 and sets *out_n, or -1 on a zero byte, a code running past
 * the end, empty input or an output longer than cap. */
size_t rp_cobs_encode(const uint8_t *in, size_t n, uint8_t *out);
int rp_cobs_decode(const uint8_t *in, size_t n, uint8_t *out, size_t cap, size_t *out_n);

/* Body size for a type, 0 if the type is unknown. */
uint8_t rp_body_size(uint8_t type);

/* Serialize f (its version field is written as given, so tests can forge one) to
 * COBS + delimiter. Returns the wire length, or 0 if the type is unknown or cap
 * is too small. */
size_t rp_encode(const rp_frame_t *f, uint8_t *out, size_t cap);

/* Decode one COBS-encoded frame WITHOUT its delimiter. On error *out is undefined. */
rp_error_t rp_decode(const uint8_t *cobs, size_t n, rp_frame_t *out);

/* Streaming reader: push bytes one by one; a frame is complete at each 0x00.
 * Empty frames (back-to-back delimiters) are skipped silently; an over-long frame
 * is dropped up to the next delimiter and counted once as a length error. */
typedef struct {
    uint8_t buf[RP_MAX_ENCODED];
    uint8_t len;
    uint8_t overflow;
    uint16_t errors[RP_ERR_COUNT]; /* index by rp_error_t; [RP_OK] counts good frames */
} rp_reader_t;

void rp_reader_init(rp_reader_t *r);
/* Returns 1 and fills *out when byte completes a valid frame; otherwise 0. */
int rp_reader_push(rp_reader_t *r, uint8_t byte, rp_frame_t *out);

#ifdef __cplusplus
}
#endif

#endif /* ROBOT_PROTOCOL_H */
