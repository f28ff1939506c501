#include "kinematics.h"

float kin_ticks_to_rad_s(int32_t dticks, float dt, uint16_t ticks_per_rev)
{
    if (dt <= 0.0f || ticks_per_rev == 0) {
        return 0.0f;
    }
    return KIN_TWO_PI * (float)dticks / (dt * (float)ticks_per_rev);
}

void kin_wheels_from_twist(float v, float w, float base_width, float wheel_radius,
                           float *w_left, float *w_right)
{
    *w_left = (v - 0.5f * base_width * w) / wheel_radius;
    *w_right = (v + 0.5f * base_width * w) / wheel_radius;
}

void kin_odom_delta(int32_t dl_ticks, int32_t dr_ticks, uint16_t ticks_per_rev,
                    float wheel_radius, float base_width, float *ds, float *dtheta)
{
    float k = KIN_TWO_PI * wheel_radius / (float)ticks_per_rev;
    float dl = k * (float)dl_ticks;
    float dr = k * (float)dr_ticks;
    *ds = 0.5f * (dl + dr);
    *dtheta = (dr - dl) / base_width;
}

int16_t kin_rad_s_to_mrad(float w)
{
    float m = w * 1000.0f;
    if (m >= 32767.0f) return 32767;
    if (m <= -32768.0f) return -32768;
    return (int16_t)(m >= 0.0f ? m + 0.5f : m - 0.5f);
}

float kin_mrad_to_rad_s(int16_t m)
{
    return (float)m / 1000.0f;
}

float kin_q16_to_float(int32_t q)
{
    return (float)q / 65536.0f;
}
