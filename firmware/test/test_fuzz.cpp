// Fuzz-style tests of the C decoder: random and mutated bytes must never crash
// (the host-test build runs under ASan/UBSan), never overrun, and a mutated
// command must never be accepted as a different valid command.
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <vector>

#include "robot_protocol.h"

TEST(Fuzz, RandomBytesIntoReader)
{
    std::mt19937 rng(12345);
    rp_reader_t r;
    rp_reader_init(&r);
    rp_frame_t f;
    long good = 0;
    for (int i = 0; i < 2000000; ++i) {
        // bias toward zeros so frames of every length get closed
        uint8_t b = (rng() % 16 == 0) ? 0 : uint8_t(rng());
        good += rp_reader_push(&r, b, &f);
    }
    long bad = 0;
    for (int k = RP_ERR_CRC; k < RP_ERR_COUNT; ++k) bad += r.errors[k];
    EXPECT_GT(bad, 10000);
    // A random frame passing a 16-bit CRC and the header checks is ~1e-5 likely per frame.
    EXPECT_LT(good, 20);
}

TEST(Fuzz, RandomBuffersIntoDecode)
{
    std::mt19937 rng(777);
    rp_frame_t f;
    for (int i = 0; i < 200000; ++i) {
        size_t n = rng() % (RP_MAX_ENCODED + 20);
        std::vector<uint8_t> buf(n);
        for (auto &b : buf) b = uint8_t(rng());
        rp_error_t e = rp_decode(buf.data(), n, &f);
        ASSERT_LT(int(e), int(RP_ERR_COUNT));
    }
}

static std::vector<uint8_t> raw_of(const rp_frame_t &f)
{
    uint8_t wire[RP_MAX_WIRE];
    size_t n = rp_encode(&f, wire, sizeof wire);
    std::vector<uint8_t> raw(RP_MAX_RAW);
    size_t m = 0;
    EXPECT_EQ(rp_cobs_decode(wire, n - 1, raw.data(), raw.size(), &m), 0);
    raw.resize(m);
    return raw;
}

TEST(Fuzz, EverySingleByteMutationOfACommandIsRejected)
{
    rp_frame_t f{};
    f.version = RP_VERSION;
    f.type = RP_T_WHEEL_CMD;
    f.seq = 321;
    f.u.wheel_cmd.left_mrad_s = 2500;
    f.u.wheel_cmd.right_mrad_s = -2500;
    std::vector<uint8_t> raw = raw_of(f);
    long tried = 0;
    for (size_t pos = 0; pos < raw.size(); ++pos) {
        for (int v = 0; v < 256; ++v) {
            if (v == raw[pos]) continue;
            std::vector<uint8_t> m = raw;
            m[pos] = uint8_t(v);
            uint8_t wire[RP_MAX_WIRE];
            size_t n = rp_cobs_encode(m.data(), m.size(), wire);
            rp_frame_t out;
            // CRC-16 detects every error burst of 16 bits or less.
            ASSERT_NE(rp_decode(wire, n, &out), RP_OK) << "pos " << pos << " val " << v;
            ++tried;
        }
    }
    EXPECT_EQ(tried, long(raw.size()) * 255);
}

TEST(Fuzz, MutatedWireBytesNeverYieldADifferentCommand)
{
    rp_frame_t f{};
    f.version = RP_VERSION;
    f.type = RP_T_WHEEL_CMD;
    f.seq = 99;
    f.u.wheel_cmd.left_mrad_s = 1000;
    f.u.wheel_cmd.right_mrad_s = 1000;
    uint8_t wire[RP_MAX_WIRE];
    size_t n = rp_encode(&f, wire, sizeof wire);
    std::mt19937 rng(4242);
    for (int i = 0; i < 100000; ++i) {
        std::vector<uint8_t> m(wire, wire + n);
        int k = 1 + rng() % 2; // 1-2 byte substitutions on the COBS bytes: <= 16-bit burst only if adjacent
        size_t p0 = rng() % (n - 1);
        for (int j = 0; j < k; ++j) m[std::min(p0 + j, n - 2)] = uint8_t(rng());
        rp_reader_t r;
        rp_reader_init(&r);
        rp_frame_t out;
        int got = 0;
        for (uint8_t b : m) got += rp_reader_push(&r, b, &out);
        if (got) {
            // Only possible when the mutation rewrote bytes to their own values.
            ASSERT_EQ(std::memcmp(m.data(), wire, n), 0);
            ASSERT_EQ(out.u.wheel_cmd.left_mrad_s, 1000);
        }
    }
}
