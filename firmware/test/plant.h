// First-order DC motor + quadrature-free encoder model for host tests of the core:
// omega' = (k * max(0, |pwm| - deadzone) * sign(pwm) - omega) / tau.
#ifndef TEST_PLANT_H
#define TEST_PLANT_H

#include <cmath>
#include <cstdint>

struct Plant {
    double deadzone = 40.0;          // PWM below which the motor does not turn
    double k = 12.0 / (255.0 - 40.0); // rad/s per PWM above the dead zone
    double tau = 0.08;               // s
    double omega = 0.0;              // rad/s
    double angle = 0.0;              // rad
    int ticks_per_rev = 360;

    void step(int pwm, double dt)
    {
        double mag = std::fabs(double(pwm)) - deadzone;
        double ss = mag > 0 ? k * mag * (pwm > 0 ? 1 : -1) : 0.0;
        omega += (ss - omega) * dt / tau;
        angle += omega * dt;
    }
    int32_t ticks() const { return int32_t(std::floor(angle / (2 * M_PI) * ticks_per_rev)); }
};

#endif
