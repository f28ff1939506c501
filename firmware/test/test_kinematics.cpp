#include <gtest/gtest.h>

#include "kinematics.h"

TEST(Kinematics, Eq2TicksToRadPerSecond)
{
    // 360 ticks in 1 s at M = 360 is one revolution per second.
    EXPECT_NEAR(kin_ticks_to_rad_s(360, 1.0f, 360), 6.2831853f, 1e-5);
    EXPECT_NEAR(kin_ticks_to_rad_s(-9, 0.04f, 360), -3.9269908f, 1e-5);
    EXPECT_EQ(kin_ticks_to_rad_s(5, 0.0f, 360), 0.0f);
}

TEST(Kinematics, TwistToWheels)
{
    float l, r;
    kin_wheels_from_twist(0.3f, 1.0f, 0.20f, 0.05f, &l, &r);
    EXPECT_NEAR(l, 4.0f, 1e-5);
    EXPECT_NEAR(r, 8.0f, 1e-5);
}

TEST(Kinematics, OdomTurnsCounterClockwiseWhenRightWheelLeads)
{
    float ds, dth;
    kin_odom_delta(0, 360, 360, 0.05f, 0.20f, &ds, &dth);
    EXPECT_NEAR(ds, 0.5f * 2 * 3.14159265f * 0.05f, 1e-5);
    EXPECT_GT(dth, 0.0f); // the report's eq. 9 has the opposite sign
}

TEST(Kinematics, FixedPointRoundsAndSaturates)
{
    EXPECT_EQ(kin_rad_s_to_mrad(1.2345f), 1235);
    EXPECT_EQ(kin_rad_s_to_mrad(-1.2345f), -1235);
    EXPECT_EQ(kin_rad_s_to_mrad(100.0f), 32767);
    EXPECT_EQ(kin_rad_s_to_mrad(-100.0f), -32768);
    EXPECT_FLOAT_EQ(kin_q16_to_float(65536 * 3 / 2), 1.5f);
}
