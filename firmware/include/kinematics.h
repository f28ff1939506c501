/* Wheel/robot kinematics helpers shared by firmware and host tests.
 * SI units: rad, rad/s, m, s. */
#ifndef KINEMATICS_H
#define KINEMATICS_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define KIN_TWO_PI 6.28318530718f

/* Report eq. 2: omega = 2 pi dcount / (dt M). */
float kin_ticks_to_rad_s(int32_t dticks, float dt, uint16_t ticks_per_rev);

/* Report eq. 3-4: wheel speeds (rad/s) from a twist (v m/s, w rad/s). */
void kin_wheels_from_twist(float v, float w, float base_width, float wheel_radius,
                           float *w_left, float *w_right);

/* Report eq. 5-9 with the project's sign fix: dtheta = (dr - dl) / B (CCW positive). */
void kin_odom_delta(int32_t dl_ticks, int32_t dr_ticks, uint16_t ticks_per_rev,
                    float wheel_radius, float base_width, float *ds, float *dtheta);

/* Fixed-point conversions for the wire (rounding to nearest, saturating). */
int16_t kin_rad_s_to_mrad(float w);
float kin_mrad_to_rad_s(int16_t m);
float kin_q16_to_float(int32_t q);

#ifdef __cplusplus
}
#endif

#endif
