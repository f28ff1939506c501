// The board's behaviour, hardware-free: start-up state, watchdog, rejection of
// corrupted frames, telemetry rate, PID closing the loop on a motor model.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "board_core.h"
#include "plant.h"

using Bytes = std::vector<uint8_t>;

static Bytes wire_of(rp_frame_t f)
{
    f.version = RP_VERSION;
    uint8_t out[RP_MAX_WIRE];
    size_t n = rp_encode(&f, out, sizeof out);
    return Bytes(out, out + n);
}

static Bytes wheel_cmd(uint16_t seq, int16_t l, int16_t r)
{
    rp_frame_t f{};
    f.type = RP_T_WHEEL_CMD;
    f.seq = seq;
    f.u.wheel_cmd.left_mrad_s = l;
    f.u.wheel_cmd.right_mrad_s = r;
    return wire_of(f);
}

struct Board {
    bc_core_t c;
    Plant left, right;
    bc_inputs_t in{};
    std::vector<rp_frame_t> rx; // frames the board sent
    rp_reader_t host;

    Board() { bc_init(&c); rp_reader_init(&host); right.deadzone = 42; }
    void send(const Bytes &b) { bc_feed_rx(&c, b.data(), b.size()); }
    void step(int n = 1)
    {
        for (int i = 0; i < n; ++i) {
            int16_t pl, pr;
            bc_pwm(&c, &pl, &pr);
            for (int k = 0; k < 10; ++k) { left.step(pl, 0.001); right.step(pr, 0.001); }
            in.enc_left = left.ticks();
            in.enc_right = right.ticks();
            bc_step(&c, BC_CONTROL_PERIOD_MS, &in);
            uint8_t buf[64];
            size_t m;
            rp_frame_t f;
            while ((m = bc_tx_take(&c, buf, sizeof buf)) > 0)
                for (size_t j = 0; j < m; ++j)
                    if (rp_reader_push(&host, buf[j], &f)) rx.push_back(f);
        }
    }
    const rp_telemetry_t &last() const { return rx.back().u.telemetry; }
};

TEST(BoardCore, MotorsOffAtStartUpUntilTheHostSpeaks)
{
    Board b;
    b.step(100);
    ASSERT_EQ(b.rx.size(), 50u); // 1 s at 50 Hz
    for (const auto &f : b.rx) {
        EXPECT_EQ(f.type, RP_T_TELEMETRY);
        EXPECT_EQ(f.u.telemetry.pwm_left, 0);
        EXPECT_EQ(f.u.telemetry.pwm_right, 0);
        EXPECT_FALSE(f.u.telemetry.status & RP_ST_MOTORS_ENABLED);
        EXPECT_FALSE(f.u.telemetry.status & RP_ST_HOST_SEEN);
        EXPECT_EQ(f.u.telemetry.cmd_age_ms, 0xFFFF);
    }
    EXPECT_EQ(b.rx[1].seq, uint16_t(b.rx[0].seq + 1));
}

TEST(BoardCore, PidReachesCommandedSpeedWithDifferentDeadZones)
{
    Board b;
    for (int i = 0; i < 200; ++i) { // 2 s, commands at 50 Hz
        if (i % 2 == 0) b.send(wheel_cmd(uint16_t(i), 6000, 3000));
        b.step();
    }
    EXPECT_NEAR(b.left.omega, 6.0, 0.06);
    EXPECT_NEAR(b.right.omega, 3.0, 0.06);
    // Telemetry speed is counts over a 40 ms window: one count is 2*pi/360/0.04 = 436 mrad/s.
    EXPECT_NEAR(b.last().speed_left_mrad_s, 6000, 440);
    EXPECT_TRUE(b.last().status & RP_ST_MOTORS_ENABLED);
}

TEST(BoardCore, ReverseUsesNegativeFeedForward)
{
    Board b;
    for (int i = 0; i < 150; ++i) { b.send(wheel_cmd(uint16_t(i), -4000, -4000)); b.step(); }
    EXPECT_NEAR(b.left.omega, -4.0, 0.06);
    EXPECT_LT(b.last().pwm_right, -47);
}

TEST(BoardCore, WatchdogStopsWithin200ms)
{
    Board b;
    for (int i = 0; i < 50; ++i) { b.send(wheel_cmd(uint16_t(i), 5000, 5000)); b.step(); }
    int16_t pl, pr;
    bc_pwm(&b.c, &pl, &pr);
    ASSERT_GT(pl, 0);
    int stopped_after = -1;
    for (int i = 1; i <= 30; ++i) {
        b.step();
        bc_pwm(&b.c, &pl, &pr);
        if (pl == 0 && pr == 0) { stopped_after = i * BC_CONTROL_PERIOD_MS; break; }
    }
    EXPECT_GT(stopped_after, 100);
    EXPECT_LE(stopped_after, 200);
    b.step(2);
    EXPECT_TRUE(b.last().status & RP_ST_WATCHDOG_TRIPPED);
    EXPECT_FALSE(b.last().status & RP_ST_MOTORS_ENABLED);
    // A new command clears the trip.
    b.send(wheel_cmd(1000, 5000, 5000));
    b.step(2);
    EXPECT_FALSE(b.last().status & RP_ST_WATCHDOG_TRIPPED);
    EXPECT_EQ(b.last().last_cmd_seq, 1000);
}

TEST(BoardCore, CorruptedFramesAreCountedAndNotActedUpon)
{
    Board b;
    Bytes good = wheel_cmd(7, 5000, 5000);
    Bytes bad_crc = good;
    bad_crc[3] ^= 0x10;
    rp_frame_t v{};
    v.type = RP_T_WHEEL_CMD; v.seq = 8; v.u.wheel_cmd.left_mrad_s = 5000;
    Bytes bad_ver = wire_of(v);
    { // forge version 2 with a valid CRC
        v.version = 2;
        uint8_t out[RP_MAX_WIRE];
        size_t n = rp_encode(&v, out, sizeof out);
        bad_ver.assign(out, out + n);
    }
    for (int i = 0; i < 20; ++i) { b.send(bad_crc); b.send(bad_ver); b.send({0x05, 0x01, 0x00}); b.step(); }
    EXPECT_EQ(b.last().err_crc, 20);
    EXPECT_EQ(b.last().err_version, 20);
    EXPECT_EQ(b.last().err_cobs, 20);
    EXPECT_EQ(b.last().pwm_left, 0);
    EXPECT_FALSE(b.last().status & (RP_ST_MOTORS_ENABLED | RP_ST_HOST_SEEN));
    EXPECT_EQ(b.left.omega, 0.0);
}

TEST(BoardCore, ConfigAppliedOrRejectedWhole)
{
    Board b;
    rp_frame_t f{};
    f.type = RP_T_CONFIG;
    f.seq = 5;
    bc_default_config(&f.u.config);
    f.u.config.deadband_left = 30;
    f.u.config.watchdog_ms = 250; // beyond the 200 ms guarantee
    b.send(wire_of(f));
    b.step(2);
    EXPECT_EQ(b.last().rejected, 1);
    EXPECT_EQ(b.c.cfg.deadband_left, BC_DEFAULT_DEADBAND_LEFT);
    f.u.config.watchdog_ms = 100;
    b.send(wire_of(f));
    b.step(2);
    EXPECT_EQ(b.c.cfg.deadband_left, 30);
    EXPECT_EQ(b.c.cfg.watchdog_ms, 100);
    EXPECT_TRUE(b.last().status & RP_ST_CONFIG_APPLIED);
    EXPECT_EQ(b.last().last_cmd_seq, 5);
    EXPECT_FALSE(b.last().status & RP_ST_MOTORS_ENABLED); // config alone never enables
}

TEST(BoardCore, PingIsAnsweredWithPong)
{
    Board b;
    rp_frame_t f{};
    f.type = RP_T_PING;
    f.seq = 77;
    f.u.ping.nonce = 0xCAFEF00D;
    b.step(3);
    b.send(wire_of(f));
    b.step(1);
    bool found = false;
    for (const auto &r : b.rx)
        if (r.type == RP_T_PONG) { found = true; EXPECT_EQ(r.u.pong.nonce, 0xCAFEF00Du); EXPECT_EQ(r.u.pong.time_ms, 30u); }
    EXPECT_TRUE(found);
}

TEST(BoardCore, SpeedCommandIsClampedToTheLimit)
{
    Board b;
    for (int i = 0; i < 100; ++i) { b.send(wheel_cmd(uint16_t(i), 30000, 0)); b.step(); }
    EXPECT_FLOAT_EQ(b.c.target[0], 12.0f);
    EXPECT_EQ(b.last().pwm_right, 0);
}

TEST(BoardCore, SensorsPassThroughToTelemetry)
{
    Board b;
    for (int i = 0; i < 6; ++i) b.in.ir[i] = uint16_t(100 * i + 7);
    b.in.accel[2] = 16384;
    b.in.imu_ok = 1;
    b.step(2);
    EXPECT_EQ(b.last().ir[5], 507);
    EXPECT_EQ(b.last().accel[2], 16384);
    EXPECT_FALSE(b.last().status & RP_ST_IMU_MISSING);
    b.in.imu_ok = 0;
    b.step(2);
    EXPECT_TRUE(b.last().status & RP_ST_IMU_MISSING);
    EXPECT_EQ(b.last().accel[2], 0);
}

TEST(BoardCore, CommandAgeCountsFromTheLastWheelCommandOnly)
{
    Board b;
    rp_frame_t ping{};
    ping.type = RP_T_PING;
    ping.seq = 1;
    b.step(5);
    b.send(wire_of(ping));
    b.step(2);
    EXPECT_TRUE(b.last().status & RP_ST_HOST_SEEN);
    EXPECT_EQ(b.last().cmd_age_ms, 0xFFFF); // a ping is not a command
    b.send(wheel_cmd(2, 1000, 1000)); // applied at board time 70 ms
    b.step(4);
    EXPECT_EQ(b.last().time_ms, 100u);
    EXPECT_EQ(b.last().cmd_age_ms, 30);
}

TEST(BoardCore, BoardToHostFramesAreIgnored)
{
    Board b;
    rp_frame_t t{};
    t.type = RP_T_TELEMETRY;
    t.seq = 9;
    b.send(wire_of(t)); // e.g. the line looped back
    b.step(2);
    EXPECT_FALSE(b.last().status & RP_ST_HOST_SEEN);
    EXPECT_EQ(b.last().last_cmd_seq, 0);
    EXPECT_EQ(b.last().err_type, 0);
}
