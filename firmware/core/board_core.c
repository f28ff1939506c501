/* The motor board's logic, free of hardware: what a frame does, when the motors
 * must stop, how PWM follows the wheel set-points, what telemetry says. */
#include "board_core.h"

#include "kinematics.h"

void bc_default_config(rp_config_t *k)
{
    k->kp_q16 = (int32_t)(BC_DEFAULT_KP * 65536.0f);
    k->ki_q16 = (int32_t)(BC_DEFAULT_KI * 65536.0f);
    k->kd_q16 = (int32_t)(BC_DEFAULT_KD * 65536.0f);
    k->i_limit_pwm = BC_DEFAULT_I_LIMIT;
    k->deadband_left = BC_DEFAULT_DEADBAND_LEFT;
    k->deadband_right = BC_DEFAULT_DEADBAND_RIGHT;
    k->pwm_limit = BC_DEFAULT_PWM_LIMIT;
    k->watchdog_ms = BC_DEFAULT_WATCHDOG_MS;
    k->ticks_per_rev = BC_DEFAULT_TICKS_PER_REV;
    k->speed_limit_mrad_s = BC_DEFAULT_SPEED_LIMIT_MRAD_S;
}

static void derive_gains(bc_core_t *c)
{
    for (uint8_t w = 0; w < 2; ++w) {
        c->gains[w].kp = kin_q16_to_float(c->cfg.kp_q16);
        c->gains[w].ki = kin_q16_to_float(c->cfg.ki_q16);
        c->gains[w].kd = kin_q16_to_float(c->cfg.kd_q16);
        c->gains[w].i_limit = (float)c->cfg.i_limit_pwm;
        c->gains[w].out_limit = (float)c->cfg.pwm_limit;
    }
}

static void stop_motors(bc_core_t *c)
{
    for (uint8_t w = 0; w < 2; ++w) {
        c->target[w] = 0.0f;
        c->pwm[w] = 0;
        pid_reset(&c->pid[w]);
    }
    c->cmd_active = 0;
}

void bc_init(bc_core_t *c)
{
    rp_reader_init(&c->reader);
    bc_default_config(&c->cfg);
    derive_gains(c);
    stop_motors(c); /* motors stay off until the host speaks */
    for (uint8_t w = 0; w < 2; ++w) {
        c->speed[w] = 0.0f;
    }
    c->hist_len = 0;
    c->hist_head = 0;
    c->now_ms = 0;
    c->last_cmd_ms = 0;
    c->cmd_seen = 0;
    c->flags = 0;
    c->sat_flags = 0;
    c->last_cmd_seq = 0;
    c->rejected = 0;
    c->tx_seq = 0;
    c->telem_acc_ms = 0;
    c->tx_len = 0;
    c->in.enc_left = 0;
    c->in.enc_right = 0;
    for (uint8_t i = 0; i < RP_IR_COUNT; ++i) c->in.ir[i] = 0;
    for (uint8_t i = 0; i < 3; ++i) {
        c->in.accel[i] = 0;
        c->in.gyro[i] = 0;
    }
    c->in.imu_ok = 0;
}

void bc_raise_flag(bc_core_t *c, uint16_t flag)
{
    c->flags |= flag;
}

static void queue_frame(bc_core_t *c, rp_frame_t *f)
{
    uint8_t wire[RP_MAX_WIRE];
    f->version = RP_VERSION;
    f->seq = c->tx_seq++;
    size_t n = rp_encode(f, wire, sizeof wire);
    if (n == 0 || c->tx_len + n > BC_TX_CAP) {
        c->flags |= RP_ST_TX_OVERFLOW; /* drop whole frames, never half of one */
        return;
    }
    for (size_t i = 0; i < n; ++i) {
        c->tx[c->tx_len++] = wire[i];
    }
}

static int config_ok(const rp_config_t *k)
{
    return k->kp_q16 >= 0 && k->ki_q16 >= 0 && k->kd_q16 >= 0 && k->pwm_limit >= 1 &&
           k->deadband_left <= k->pwm_limit && k->deadband_right <= k->pwm_limit &&
           k->watchdog_ms >= BC_WATCHDOG_MIN_MS && k->watchdog_ms <= BC_WATCHDOG_MAX_MS &&
           k->ticks_per_rev >= 1 && k->speed_limit_mrad_s >= 1 && k->speed_limit_mrad_s <= 32767;
}

static float clamp_target(const bc_core_t *c, int16_t mrad)
{
    int32_t lim = (int32_t)c->cfg.speed_limit_mrad_s;
    int32_t m = mrad;
    if (m > lim) m = lim;
    if (m < -lim) m = -lim;
    return (float)m / 1000.0f;
}

/* Only frames that passed every check reach here. */
static void apply(bc_core_t *c, const rp_frame_t *f)
{
    if (f->type == RP_T_TELEMETRY || f->type == RP_T_PONG) {
        return; /* valid, but board-to-host (an echo or loopback): not the host speaking */
    }
    c->flags |= RP_ST_HOST_SEEN;
    switch (f->type) {
    case RP_T_WHEEL_CMD:
        c->target[0] = clamp_target(c, f->u.wheel_cmd.left_mrad_s);
        c->target[1] = clamp_target(c, f->u.wheel_cmd.right_mrad_s);
        c->cmd_active = 1;
        c->cmd_seen = 1;
        c->last_cmd_ms = c->now_ms;
        c->flags &= (uint16_t)~RP_ST_WATCHDOG_TRIPPED;
        c->last_cmd_seq = f->seq;
        break;
    case RP_T_CONFIG:
        if (!config_ok(&f->u.config)) {
            c->rejected++;
            return;
        }
        if (f->u.config.ticks_per_rev != c->cfg.ticks_per_rev) {
            c->hist_len = 0; /* old counts are in the old unit */
        }
        c->cfg = f->u.config;
        derive_gains(c);
        c->flags |= RP_ST_CONFIG_APPLIED;
        c->last_cmd_seq = f->seq;
        break;
    case RP_T_PING: {
        rp_frame_t pong;
        pong.type = RP_T_PONG;
        pong.u.pong.nonce = f->u.ping.nonce;
        pong.u.pong.time_ms = c->now_ms;
        queue_frame(c, &pong);
        c->last_cmd_seq = f->seq;
        break;
    }
    default:
        break;
    }
}

void bc_feed_rx(bc_core_t *c, const uint8_t *data, size_t n)
{
    rp_frame_t f;
    for (size_t i = 0; i < n; ++i) {
        if (rp_reader_push(&c->reader, data[i], &f)) {
            apply(c, &f);
        }
    }
}

static void measure_speed(bc_core_t *c, const bc_inputs_t *in)
{
    /* ring of the last BC_SPEED_WINDOW+1 (count, time) samples */
    uint8_t n = BC_SPEED_WINDOW + 1;
    c->hist_count[0][c->hist_head] = in->enc_left;
    c->hist_count[1][c->hist_head] = in->enc_right;
    c->hist_time[c->hist_head] = c->now_ms;
    if (c->hist_len < n) c->hist_len++;
    uint8_t oldest = (uint8_t)((c->hist_head + n - (c->hist_len - 1)) % n);
    uint32_t dt_ms = c->now_ms - c->hist_time[oldest];
    for (uint8_t w = 0; w < 2; ++w) {
        int32_t d = c->hist_count[w][c->hist_head] - c->hist_count[w][oldest];
        c->speed[w] = dt_ms ? kin_ticks_to_rad_s(d, (float)dt_ms / 1000.0f, c->cfg.ticks_per_rev) : 0.0f;
    }
    c->hist_head = (uint8_t)((c->hist_head + 1) % n);
}

static void control(bc_core_t *c, float dt)
{
    c->sat_flags = 0;
    for (uint8_t w = 0; w < 2; ++w) {
        if (!c->cmd_active || c->target[w] == 0.0f) {
            /* a zero set-point means stop, not "hold zero against the load" */
            c->pwm[w] = 0;
            pid_reset(&c->pid[w]);
            continue;
        }
        uint8_t db = w == 0 ? c->cfg.deadband_left : c->cfg.deadband_right;
        float ff = c->target[w] > 0.0f ? (float)db : -(float)db;
        uint8_t sat = 0;
        float u = pid_update(&c->pid[w], &c->gains[w], c->target[w], c->speed[w], ff, dt, &sat);
        c->pwm[w] = (int16_t)(u >= 0.0f ? u + 0.5f : u - 0.5f);
        if (sat) c->sat_flags |= (w == 0) ? RP_ST_SAT_LEFT : RP_ST_SAT_RIGHT;
    }
}

static void send_telemetry(bc_core_t *c)
{
    rp_frame_t f;
    rp_telemetry_t *t = &f.u.telemetry;
    f.type = RP_T_TELEMETRY;
    t->time_ms = c->now_ms;
    t->enc_left = c->in.enc_left;
    t->enc_right = c->in.enc_right;
    for (uint8_t i = 0; i < RP_IR_COUNT; ++i) t->ir[i] = c->in.ir[i];
    for (uint8_t i = 0; i < 3; ++i) {
        t->accel[i] = c->in.imu_ok ? c->in.accel[i] : 0;
        t->gyro[i] = c->in.imu_ok ? c->in.gyro[i] : 0;
    }
    uint16_t st = c->flags | c->sat_flags;
    if (!c->in.imu_ok) st |= RP_ST_IMU_MISSING;
    if (c->cmd_active) st |= RP_ST_MOTORS_ENABLED;
    t->status = st;
    t->err_crc = c->reader.errors[RP_ERR_CRC];
    t->err_cobs = c->reader.errors[RP_ERR_COBS];
    t->err_version = c->reader.errors[RP_ERR_VERSION];
    t->err_length = c->reader.errors[RP_ERR_LENGTH];
    t->err_type = c->reader.errors[RP_ERR_TYPE];
    t->rejected = c->rejected;
    t->last_cmd_seq = c->last_cmd_seq;
    uint32_t age = c->cmd_seen ? c->now_ms - c->last_cmd_ms : 0xFFFFu;
    t->cmd_age_ms = age > 0xFFFFu ? 0xFFFFu : (uint16_t)age;
    t->pwm_left = c->pwm[0];
    t->pwm_right = c->pwm[1];
    t->speed_left_mrad_s = kin_rad_s_to_mrad(c->speed[0]);
    t->speed_right_mrad_s = kin_rad_s_to_mrad(c->speed[1]);
    queue_frame(c, &f);
    /* overflow flags are reported once, then cleared */
    c->flags &= (uint16_t)~(RP_ST_RX_OVERFLOW | RP_ST_TX_OVERFLOW);
}

void bc_step(bc_core_t *c, uint16_t dt_ms, const bc_inputs_t *in)
{
    c->now_ms += dt_ms;
    c->in = *in;
    measure_speed(c, in);
    if (c->cmd_active && c->now_ms - c->last_cmd_ms > c->cfg.watchdog_ms) {
        stop_motors(c);
        c->flags |= RP_ST_WATCHDOG_TRIPPED;
    }
    control(c, (float)dt_ms / 1000.0f);
    c->telem_acc_ms += dt_ms;
    if (c->telem_acc_ms >= BC_TELEMETRY_PERIOD_MS) {
        c->telem_acc_ms -= BC_TELEMETRY_PERIOD_MS;
        send_telemetry(c);
    }
}

void bc_pwm(const bc_core_t *c, int16_t *left, int16_t *right)
{
    *left = c->pwm[0];
    *right = c->pwm[1];
}

size_t bc_tx_take(bc_core_t *c, uint8_t *out, size_t cap)
{
    size_t n = c->tx_len < cap ? c->tx_len : cap;
    for (size_t i = 0; i < n; ++i) out[i] = c->tx[i];
    for (size_t i = n; i < c->tx_len; ++i) c->tx[i - n] = c->tx[i];
    c->tx_len = (uint16_t)(c->tx_len - n);
    return n;
}
