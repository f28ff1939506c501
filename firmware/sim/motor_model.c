#include "motor_model.h"

#include <math.h>

#define STICTION_RAD_S 0.05

void motor_model_init(motor_model_t *m, double deadzone, double omega_max, double tau, int ticks_per_rev)
{
    m->deadzone = deadzone;
    m->omega_max = omega_max;
    m->tau = tau;
    m->ticks_per_rev = ticks_per_rev;
    m->omega = 0.0;
    m->angle = 0.0;
    m->count = 0;
}

void motor_model_step(motor_model_t *m, int pwm, double dt)
{
    double mag = fabs((double)pwm) - m->deadzone;
    double ss = 0.0;
    if (mag > 0.0) {
        ss = m->omega_max * mag / (255.0 - m->deadzone);
        if (pwm < 0) ss = -ss;
    }
    m->omega += (ss - m->omega) * (dt / m->tau);
    if (ss == 0.0 && fabs(m->omega) < STICTION_RAD_S) {
        m->omega = 0.0; /* static friction: an unpowered wheel stops, it does not creep forever */
    }
    m->angle += m->omega * dt;
}

int64_t motor_model_target_count(const motor_model_t *m)
{
    return (int64_t)floor(m->angle / (2.0 * M_PI) * m->ticks_per_rev);
}

void motor_model_levels(int64_t count, int *a, int *b)
{
    static const int A[4] = {0, 1, 1, 0};
    static const int B[4] = {0, 0, 1, 1};
    int phase = (int)(((count % 4) + 4) % 4);
    *a = A[phase];
    *b = B[phase];
}
