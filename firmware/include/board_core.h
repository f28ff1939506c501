/*
 * board_core.h - the hardware-independent motor board: protocol handling,
 * watchdog, per-wheel PID and telemetry scheduling. The AVR firmware is a thin
 * shell around it (timers, UART, encoders, ADC, I2C); libboardcore.so is the
 * same code built for the host so a Python "Arduino stand-in" can drive it over
 * ctypes against simulated physics.
 *
 * Stand-in C API (all the host needs; every pointer is owned by the caller):
 *
 *   bc_core_t *c = bc_create();             // malloc + bc_init; bc_destroy(c) frees
 *   bc_feed_rx(c, bytes, n);                // bytes received from the host (any chunking)
 *   bc_step(c, dt_ms, &inputs);             // advance board time by dt_ms and run the
 *                                           // watchdog + one control period with these
 *                                           // sensor readings; call it every 10 ms
 *   bc_pwm(c, &left, &right);               // signed PWM now applied, -255..255
 *   n = bc_tx_take(c, out, cap);            // bytes the board would transmit (drains)
 *
 * The firmware calls bc_step every BC_CONTROL_PERIOD_MS; telemetry is emitted
 * from bc_step every BC_TELEMETRY_PERIOD_MS of accumulated board time, PONG
 * frames from bc_feed_rx. Encoder counts are cumulative (wrap is fine: only
 * differences are used), positive = wheel driving the robot forward.
 */
#ifndef BOARD_CORE_H
#define BOARD_CORE_H

#include <stddef.h>
#include <stdint.h>

#include "pid.h"
#include "robot_protocol.h"

#ifdef __cplusplus
extern "C" {
#endif

#define BC_CONTROL_PERIOD_MS 10u   /* PID at 100 Hz */
#define BC_TELEMETRY_PERIOD_MS 20u /* telemetry at 50 Hz (robot.yaml serial.telemetry_rate) */
#define BC_SPEED_WINDOW 4u         /* speed = counts over the last 4 periods (40 ms): one
                                      count in 10 ms is 0.17 rad/s, too coarse alone */
#define BC_TX_CAP 192u             /* room for two telemetry frames and a pong */

/* Defaults (robot.yaml drive.*; gains tuned on the simavr motor model). */
#define BC_DEFAULT_KP 8.0f
#define BC_DEFAULT_KI 150.0f
#define BC_DEFAULT_KD 0.0f
#define BC_DEFAULT_I_LIMIT 200u
#define BC_DEFAULT_DEADBAND_LEFT 45u
#define BC_DEFAULT_DEADBAND_RIGHT 47u
#define BC_DEFAULT_PWM_LIMIT 255u
#define BC_DEFAULT_WATCHDOG_MS 150u /* + one control period < 200 ms stop guarantee */
#define BC_DEFAULT_TICKS_PER_REV 360u
#define BC_DEFAULT_SPEED_LIMIT_MRAD_S 12000u

/* Accepted CONFIG ranges; anything else is refused whole. watchdog_ms is capped so
 * that watchdog_ms + BC_CONTROL_PERIOD_MS stays within the 200 ms guarantee. */
#define BC_WATCHDOG_MIN_MS 20u
#define BC_WATCHDOG_MAX_MS 190u

typedef struct {
    int32_t enc_left;
    int32_t enc_right;
    uint16_t ir[RP_IR_COUNT];
    int16_t accel[3];
    int16_t gyro[3];
    uint8_t imu_ok; /* 0: the IMU read timed out or NACKed */
} bc_inputs_t;

typedef struct {
    rp_reader_t reader;
    rp_config_t cfg;          /* as received (or defaults) */
    pid_gains_t gains[2];     /* derived from cfg; [0] left, [1] right */
    pid_state_t pid[2];
    float target[2];          /* rad/s */
    int16_t pwm[2];
    float speed[2];           /* measured, rad/s */
    int32_t hist_count[2][BC_SPEED_WINDOW + 1];
    uint32_t hist_time[BC_SPEED_WINDOW + 1];
    uint8_t hist_len;
    uint8_t hist_head;
    uint32_t now_ms;
    uint32_t last_cmd_ms;
    uint8_t cmd_active;       /* a WHEEL_CMD is in force (motors enabled) */
    uint8_t cmd_seen;         /* any WHEEL_CMD since reset (cmd_age_ms is meaningful) */
    uint16_t flags;           /* sticky RP_ST_* bits kept by the core */
    uint16_t sat_flags;       /* saturation in the last control period */
    uint16_t last_cmd_seq;
    uint16_t rejected;
    uint16_t tx_seq;
    uint16_t telem_acc_ms;
    bc_inputs_t in;
    uint8_t tx[BC_TX_CAP];
    uint16_t tx_len;
} bc_core_t;

void bc_init(bc_core_t *c);
void bc_feed_rx(bc_core_t *c, const uint8_t *data, size_t n);
void bc_step(bc_core_t *c, uint16_t dt_ms, const bc_inputs_t *in);
void bc_pwm(const bc_core_t *c, int16_t *left, int16_t *right);
size_t bc_tx_take(bc_core_t *c, uint8_t *out, size_t cap);
/* Latch a status bit raised by the hardware shell (RP_ST_RX_OVERFLOW). */
void bc_raise_flag(bc_core_t *c, uint16_t flag);
/* Fill the default configuration. */
void bc_default_config(rp_config_t *cfg);

#ifndef __AVR__
/* Host-only helpers for ctypes (the AVR allocates one core statically). */
bc_core_t *bc_create(void);
void bc_destroy(bc_core_t *c);
size_t bc_sizeof(void);
size_t bc_inputs_sizeof(void); /* lets a binding check its mirror of bc_inputs_t */
#endif

#ifdef __cplusplus
}
#endif

#endif
