#include "pid.h"

static float clampf(float v, float lim)
{
    if (v > lim) return lim;
    if (v < -lim) return -lim;
    return v;
}

void pid_reset(pid_state_t *s)
{
    s->integral = 0.0f;
    s->prev_meas = 0.0f;
    s->has_prev = 0;
}

float pid_update(pid_state_t *s, const pid_gains_t *g, float setpoint, float measured,
                 float ff, float dt, uint8_t *saturated)
{
    float e = setpoint - measured;
    float p = g->kp * e;
    float d = 0.0f;
    if (s->has_prev && dt > 0.0f) {
        d = -g->kd * (measured - s->prev_meas) / dt;
    }
    s->prev_meas = measured;
    s->has_prev = 1;

    float i_new = clampf(s->integral + g->ki * e * dt, g->i_limit);
    float raw = p + i_new + d + ff;
    /* Anti-windup: if this step would push an already saturated output further
     * into saturation, keep the old integral instead. */
    if ((raw > g->out_limit && i_new > s->integral) || (raw < -g->out_limit && i_new < s->integral)) {
        i_new = s->integral;
        raw = p + i_new + d + ff;
    }
    s->integral = i_new;

    float out = clampf(raw, g->out_limit);
    if (saturated) {
        *saturated = (out != raw);
    }
    return out;
}
