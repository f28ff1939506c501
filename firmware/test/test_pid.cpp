#include <gtest/gtest.h>

#include "pid.h"

static pid_gains_t gains(float kp, float ki, float kd)
{
    pid_gains_t g{};
    g.kp = kp; g.ki = ki; g.kd = kd; g.i_limit = 100; g.out_limit = 255;
    return g;
}

TEST(Pid, ProportionalPlusFeedForward)
{
    pid_state_t s; pid_reset(&s);
    pid_gains_t g = gains(10, 0, 0);
    EXPECT_FLOAT_EQ(pid_update(&s, &g, 3.0f, 1.0f, 45.0f, 0.01f, nullptr), 65.0f);
}

TEST(Pid, OutputIsClampedBothWays)
{
    pid_state_t s; pid_reset(&s);
    pid_gains_t g = gains(1000, 0, 0);
    uint8_t sat = 0;
    EXPECT_FLOAT_EQ(pid_update(&s, &g, 10, 0, 0, 0.01f, &sat), 255.0f);
    EXPECT_EQ(sat, 1);
    EXPECT_FLOAT_EQ(pid_update(&s, &g, -10, 0, 0, 0.01f, &sat), -255.0f);
    EXPECT_EQ(sat, 1);
    pid_update(&s, &g, 0.01f, 0, 0, 0.01f, &sat);
    EXPECT_EQ(sat, 0);
}

TEST(Pid, IntegralDoesNotWindUpWhileSaturated)
{
    pid_state_t s; pid_reset(&s);
    pid_gains_t g = gains(300, 50, 0);
    g.i_limit = 1000;
    for (int i = 0; i < 1000; ++i) pid_update(&s, &g, 10, 0, 0, 0.01f, nullptr); // stalled wheel
    EXPECT_FLOAT_EQ(s.integral, 0.0f); // P alone saturates, so the integral never started
    // Once the error is small the output leaves saturation immediately.
    uint8_t sat = 1;
    float u = pid_update(&s, &g, 10, 9.9f, 0, 0.01f, &sat);
    EXPECT_EQ(sat, 0);
    EXPECT_NEAR(u, 30.0f + 50 * 0.1f * 0.01f, 1e-3);
}

TEST(Pid, IntegralIsClamped)
{
    pid_state_t s; pid_reset(&s);
    pid_gains_t g = gains(0, 100, 0);
    g.i_limit = 20;
    for (int i = 0; i < 500; ++i) pid_update(&s, &g, 1, 0, 0, 0.01f, nullptr);
    EXPECT_FLOAT_EQ(s.integral, 20.0f);
}

TEST(Pid, DerivativeOnMeasurementHasNoSetpointKick)
{
    pid_state_t s; pid_reset(&s);
    pid_gains_t g = gains(0, 0, 1);
    pid_update(&s, &g, 0, 1.0f, 0, 0.01f, nullptr);
    EXPECT_FLOAT_EQ(pid_update(&s, &g, 5, 1.0f, 0, 0.01f, nullptr), 0.0f); // set-point jump
    EXPECT_NEAR(pid_update(&s, &g, 5, 1.1f, 0, 0.01f, nullptr), -10.0f, 1e-3); // measurement moves
}
