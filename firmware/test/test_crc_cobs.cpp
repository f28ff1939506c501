// Known-answer tests for the CRC and COBS primitives, independent of the fixtures.
#include <gtest/gtest.h>

#include <vector>

#include "robot_protocol.h"

using Bytes = std::vector<uint8_t>;

static Bytes enc(const Bytes &in)
{
    Bytes out(in.size() + in.size() / 254 + 2);
    out.resize(rp_cobs_encode(in.data(), in.size(), out.data()));
    return out;
}

static int dec(const Bytes &in, Bytes *out)
{
    out->assign(300, 0);
    size_t n = 0;
    int r = rp_cobs_decode(in.data(), in.size(), out->data(), out->size(), &n);
    out->resize(r == 0 ? n : 0);
    return r;
}

TEST(Crc16, CcittFalseCheckValue)
{
    const uint8_t s[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
    EXPECT_EQ(rp_crc16(s, sizeof s), 0x29B1);
    EXPECT_EQ(rp_crc16(nullptr, 0), 0xFFFF);
    uint16_t c = rp_crc16_update(0xFFFF, s, 4);
    EXPECT_EQ(rp_crc16_update(c, s + 4, 5), 0x29B1);
}

// Vectors from the COBS paper / Wikipedia "Consistent Overhead Byte Stuffing".
TEST(Cobs, KnownVectors)
{
    struct V { Bytes raw, coded; };
    Bytes run254, run254c = {0xFF}, run255, run255c = {0xFF};
    for (int i = 1; i <= 254; ++i) { run254.push_back(uint8_t(i)); run254c.push_back(uint8_t(i)); }
    run255 = run254; run255.push_back(0xFF);
    for (int i = 1; i <= 254; ++i) run255c.push_back(uint8_t(i));
    run255c.push_back(0x02); run255c.push_back(0xFF);
    std::vector<V> vs = {
        {{0x00}, {0x01, 0x01}},
        {{0x00, 0x00}, {0x01, 0x01, 0x01}},
        {{0x00, 0x11, 0x00}, {0x01, 0x02, 0x11, 0x01}},
        {{0x11, 0x22, 0x00, 0x33}, {0x03, 0x11, 0x22, 0x02, 0x33}},
        {{0x11, 0x22, 0x33, 0x44}, {0x05, 0x11, 0x22, 0x33, 0x44}},
        {{0x11, 0x00, 0x00, 0x00}, {0x02, 0x11, 0x01, 0x01, 0x01}},
        {run254, run254c},
        {run255, run255c},
    };
    for (const V &v : vs) {
        EXPECT_EQ(enc(v.raw), v.coded);
        Bytes back;
        ASSERT_EQ(dec(v.coded, &back), 0);
        EXPECT_EQ(back, v.raw);
    }
}

TEST(Cobs, RejectsMalformed)
{
    Bytes out;
    EXPECT_EQ(dec({}, &out), -1);                      // empty
    EXPECT_EQ(dec({0x05, 0x11, 0x22}, &out), -1);      // code runs past the end
    EXPECT_EQ(dec({0x03, 0x11, 0x00, 0x01}, &out), -1); // zero inside a block
    EXPECT_EQ(dec({0x00}, &out), -1);                  // zero code
}

TEST(Cobs, RespectsCapacity)
{
    Bytes in = {0x05, 0x11, 0x22, 0x33, 0x44};
    uint8_t out[3];
    size_t n = 0;
    EXPECT_EQ(rp_cobs_decode(in.data(), in.size(), out, sizeof out, &n), -1);
}
