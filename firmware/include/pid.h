/* Per-wheel PID speed controller (report eq. 1) with dead-band feed-forward,
 * output clamping and integral anti-windup. Plain C, <stdint.h>, float: the AVR
 * runs two of these at 100 Hz in well under 1% of its time. */
#ifndef PID_H
#define PID_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    float kp;        /* PWM per rad/s of error */
    float ki;        /* PWM per rad of accumulated error */
    float kd;        /* PWM per rad/s^2 */
    float i_limit;   /* |integral term| clamp, PWM */
    float out_limit; /* |output| clamp, PWM */
} pid_gains_t;

typedef struct {
    float integral;  /* integral term in PWM units, so gain changes do not jump it */
    float prev_meas;
    uint8_t has_prev;
} pid_state_t;

void pid_reset(pid_state_t *s);

/* One step. ff is the feed-forward (dead-band) added before clamping. The
 * derivative acts on the measurement, not the error, so a set-point step gives
 * no kick (same as eq. 1 for a constant set-point). While the output is
 * saturated, the integral is only allowed to move back toward zero
 * (conditional integration), and it is always clamped to +-i_limit.
 * *saturated (may be NULL) is set to 1 when the output was clamped. */
float pid_update(pid_state_t *s, const pid_gains_t *g, float setpoint, float measured,
                 float ff, float dt, uint8_t *saturated);

#ifdef __cplusplus
}
#endif

#endif
