// Decode the committed byte fixtures (shared with tests/firmware in Python) and check
// every field against fixtures.json; re-encode good frames and require identical bytes.
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "robot_protocol.h"

using json = nlohmann::json;
using Bytes = std::vector<uint8_t>;

#ifndef FIXTURE_DIR
#error "FIXTURE_DIR must point at firmware/fixtures"
#endif

static json load_index()
{
    std::ifstream f(std::string(FIXTURE_DIR) + "/fixtures.json");
    EXPECT_TRUE(f.good()) << "fixtures.json missing";
    return json::parse(f);
}

static Bytes load_bin(const std::string &name)
{
    std::ifstream f(std::string(FIXTURE_DIR) + "/" + name + ".bin", std::ios::binary);
    EXPECT_TRUE(f.good()) << name;
    return Bytes(std::istreambuf_iterator<char>(f), {});
}

static std::string type_name(uint8_t t)
{
    switch (t) {
    case RP_T_WHEEL_CMD: return "wheel_cmd";
    case RP_T_CONFIG: return "config";
    case RP_T_PING: return "ping";
    case RP_T_PONG: return "pong";
    case RP_T_TELEMETRY: return "telemetry";
    default: return "?";
    }
}

template <typename T> static json arr(const T *v, size_t n)
{
    json a = json::array();
    for (size_t i = 0; i < n; ++i) a.push_back(v[i]);
    return a;
}

// Field names as in robot_protocol.h (and the Python dataclasses).
static json to_json(const rp_frame_t &f)
{
    json j;
    j["seq"] = f.seq;
    switch (f.type) {
    case RP_T_WHEEL_CMD:
        j["left_mrad_s"] = f.u.wheel_cmd.left_mrad_s;
        j["right_mrad_s"] = f.u.wheel_cmd.right_mrad_s;
        break;
    case RP_T_CONFIG: {
        const rp_config_t &k = f.u.config;
        j["kp_q16"] = k.kp_q16; j["ki_q16"] = k.ki_q16; j["kd_q16"] = k.kd_q16;
        j["i_limit_pwm"] = k.i_limit_pwm; j["deadband_left"] = k.deadband_left;
        j["deadband_right"] = k.deadband_right; j["pwm_limit"] = k.pwm_limit;
        j["watchdog_ms"] = k.watchdog_ms; j["ticks_per_rev"] = k.ticks_per_rev;
        j["speed_limit_mrad_s"] = k.speed_limit_mrad_s;
        break;
    }
    case RP_T_PING: j["nonce"] = f.u.ping.nonce; break;
    case RP_T_PONG: j["nonce"] = f.u.pong.nonce; j["time_ms"] = f.u.pong.time_ms; break;
    case RP_T_TELEMETRY: {
        const rp_telemetry_t &t = f.u.telemetry;
        j["time_ms"] = t.time_ms; j["enc_left"] = t.enc_left; j["enc_right"] = t.enc_right;
        j["ir"] = arr(t.ir, RP_IR_COUNT); j["accel"] = arr(t.accel, 3); j["gyro"] = arr(t.gyro, 3);
        j["status"] = t.status; j["err_crc"] = t.err_crc; j["err_cobs"] = t.err_cobs;
        j["err_version"] = t.err_version; j["err_length"] = t.err_length; j["err_type"] = t.err_type;
        j["rejected"] = t.rejected; j["last_cmd_seq"] = t.last_cmd_seq; j["cmd_age_ms"] = t.cmd_age_ms;
        j["pwm_left"] = t.pwm_left; j["pwm_right"] = t.pwm_right;
        j["speed_left_mrad_s"] = t.speed_left_mrad_s; j["speed_right_mrad_s"] = t.speed_right_mrad_s;
        break;
    }
    }
    return j;
}

TEST(Fixtures, CrcCheckValueMatchesIndex)
{
    json idx = load_index();
    std::string s = idx["crc_check"]["input_ascii"];
    EXPECT_EQ(rp_crc16(reinterpret_cast<const uint8_t *>(s.data()), s.size()),
              idx["crc_check"]["crc16_ccitt_false"].get<int>());
}

TEST(Fixtures, EveryCaseDecodesAsExpected)
{
    json idx = load_index();
    ASSERT_GE(idx["cases"].size(), 10u);
    for (const json &c : idx["cases"]) {
        std::string name = c["name"];
        SCOPED_TRACE(name);
        Bytes wire = load_bin(name);
        ASSERT_FALSE(wire.empty());
        ASSERT_EQ(wire.back(), 0x00) << "fixture must end with the delimiter";
        rp_frame_t f;
        rp_error_t e = rp_decode(wire.data(), wire.size() - 1, &f);
        EXPECT_EQ(std::string(rp_error_name(e)), c["kind"].get<std::string>());
        if (e != RP_OK) continue;
        EXPECT_EQ(type_name(f.type), c["type"].get<std::string>());
        EXPECT_EQ(to_json(f), c["fields"]);
        // The C encoder must reproduce the exact committed bytes.
        uint8_t out[RP_MAX_WIRE];
        size_t n = rp_encode(&f, out, sizeof out);
        EXPECT_EQ(Bytes(out, out + n), wire);
    }
}

TEST(Fixtures, StreamReaderMatchesIndex)
{
    json idx = load_index();
    for (const json &s : idx["streams"]) {
        std::string name = s["name"];
        SCOPED_TRACE(name);
        Bytes wire = load_bin(name);
        rp_reader_t r;
        rp_reader_init(&r);
        json got = json::array();
        rp_frame_t f;
        for (uint8_t b : wire) {
            if (rp_reader_push(&r, b, &f)) got.push_back({{"type", type_name(f.type)}, {"seq", f.seq}});
        }
        EXPECT_EQ(got, s["frames"]);
        for (int k = RP_ERR_CRC; k < RP_ERR_COUNT; ++k) {
            std::string kind = rp_error_name(static_cast<rp_error_t>(k));
            EXPECT_EQ(r.errors[k], s["errors"][kind].get<int>()) << kind;
        }
    }
}
