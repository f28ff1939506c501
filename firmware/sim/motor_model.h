/* DC motor + wheel + quadrature encoder model fed by the PWM duty the firmware
 * sets. First order: omega' = (omega_ss(pwm) - omega) / tau, with a dead zone
 * below which the motor does not turn (why the firmware adds +45/+47), and static
 * friction that stops an unpowered wheel once it is slower than 0.05 rad/s. */
#ifndef MOTOR_MODEL_H
#define MOTOR_MODEL_H

#include <stdint.h>

typedef struct {
    double deadzone;     /* PWM counts with no motion */
    double omega_max;    /* rad/s at PWM 255 */
    double tau;          /* s */
    int ticks_per_rev;   /* quadrature edges per wheel revolution */
    double omega;        /* rad/s, positive = forward */
    double angle;        /* rad */
    int64_t count;       /* quadrature count last emitted on the pins */
} motor_model_t;

void motor_model_init(motor_model_t *m, double deadzone, double omega_max, double tau, int ticks_per_rev);
/* Advance by dt seconds under a signed PWM (-255..255). */
void motor_model_step(motor_model_t *m, int pwm, double dt);
/* Quadrature count the true angle corresponds to. */
int64_t motor_model_target_count(const motor_model_t *m);
/* Encoder line levels for a count: A leads B going forward (00 10 11 01). */
void motor_model_levels(int64_t count, int *a, int *b);

#endif
