/* MPU-6050 over TWI at 400 kHz, interrupt driven so the control loop never waits
 * on the bus. The main loop starts a transaction on one control tick and collects
 * it on the next (10 ms later; a 14-byte read takes ~0.45 ms). A transaction still
 * running at collection time means a stuck bus: it is aborted by resetting the
 * TWI unit. Either way a missing IMU is a status flag, never a hang. */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/twi.h>

#include "hw.h"
#include "pins.h"

#define MPU_PWR_MGMT_1 0x6Bu
#define MPU_ACCEL_XOUT_H 0x3Bu
#define MPU_BURST 14u /* accel xyz, temperature, gyro xyz; big-endian pairs */
#define TWCR_GO (_BV(TWINT) | _BV(TWEN) | _BV(TWIE))

enum { OP_IDLE, OP_WAKE, OP_READ };
enum { PH_SLA_W, PH_TX, PH_SLA_R, PH_RX };

static volatile uint8_t g_op, g_phase, g_idx, g_done, g_ok;
static volatile uint8_t g_buf[MPU_BURST];
static uint8_t g_last_op;
static uint8_t g_ready; /* the wake-up write was acknowledged */

static void finish(uint8_t ok)
{
    TWCR = _BV(TWINT) | _BV(TWEN) | _BV(TWSTO); /* STOP, interrupts off until the next start */
    g_ok = ok;
    g_done = 1;
    g_op = OP_IDLE;
}

ISR(TWI_vect)
{
    uint8_t st = TW_STATUS;
    switch (st) {
    case TW_START:
        TWDR = (uint8_t)(IMU_ADDR << 1) | TW_WRITE;
        g_phase = PH_SLA_W;
        TWCR = TWCR_GO;
        break;
    case TW_REP_START:
        TWDR = (uint8_t)(IMU_ADDR << 1) | TW_READ;
        g_phase = PH_SLA_R;
        TWCR = TWCR_GO;
        break;
    case TW_MT_SLA_ACK:
    case TW_MT_DATA_ACK:
        /* The phase, not the status, says whether the address or a data byte was
         * acknowledged: simavr 1.6 reports an acknowledged SLA+W as 0x28. */
        if (g_phase == PH_SLA_W) {
            g_phase = PH_TX;
            g_idx = 0;
        }
        if (g_op == OP_WAKE) {
            if (g_idx == 0) {
                TWDR = MPU_PWR_MGMT_1;
            } else if (g_idx == 1) {
                TWDR = 0x00; /* leave sleep, internal oscillator */
            } else {
                finish(1);
                break;
            }
            g_idx++;
            TWCR = TWCR_GO;
        } else if (g_idx == 0) {
            TWDR = MPU_ACCEL_XOUT_H;
            g_idx = 1;
            TWCR = TWCR_GO;
        } else {
            TWCR = TWCR_GO | _BV(TWSTA); /* repeated start, then read */
        }
        break;
    case TW_MR_SLA_ACK:
        g_phase = PH_RX;
        g_idx = 0;
        TWCR = TWCR_GO | _BV(TWEA);
        break;
    case TW_MR_DATA_ACK:
        g_buf[g_idx++] = TWDR;
        /* ACK every byte but the last, so the slave releases the bus after it */
        TWCR = (uint8_t)(g_idx < MPU_BURST - 1u ? TWCR_GO | _BV(TWEA) : TWCR_GO);
        break;
    case TW_MR_DATA_NACK:
        g_buf[g_idx++] = TWDR;
        finish(g_idx == MPU_BURST);
        break;
    default: /* NACK (absent IMU), arbitration lost, bus error */
        finish(0);
        break;
    }
}

void imu_init(void)
{
    TWSR = 0;                                        /* prescaler 1 */
    TWBR = (uint8_t)((F_CPU / 400000ul - 16u) / 2u); /* 400 kHz */
    TWCR = _BV(TWEN);
    g_op = OP_IDLE;
    g_done = 0;
    g_ready = 0;
}

void imu_start(void)
{
    if (g_op != OP_IDLE) {
        return; /* imu_collect aborts a stuck transaction; never start over one */
    }
    g_last_op = g_ready ? OP_READ : OP_WAKE; /* retried at the IMU rate: a late IMU is picked up */
    g_done = 0;
    g_idx = 0;
    g_op = g_last_op;
    TWCR = TWCR_GO | _BV(TWSTA);
}

uint8_t imu_collect(int16_t accel[3], int16_t gyro[3])
{
    if (g_op != OP_IDLE) {
        /* still running 10 ms later: the bus is stuck (SDA held low, no pull-ups...) */
        TWCR = 0; /* disabling the TWI unit releases the lines and resets its state */
        g_op = OP_IDLE;
        g_done = 0;
        g_ready = 0;
        TWCR = _BV(TWEN);
        return 0;
    }
    if (!g_done) {
        return 0;
    }
    g_done = 0;
    if (g_last_op == OP_WAKE) {
        g_ready = g_ok;
        return 0; /* awake now; data comes with the next read */
    }
    if (!g_ok) {
        g_ready = 0;
        return 0;
    }
    for (uint8_t i = 0; i < 3; ++i) {
        accel[i] = (int16_t)((uint16_t)(g_buf[2 * i] << 8) | g_buf[2 * i + 1]);
        gyro[i] = (int16_t)((uint16_t)(g_buf[8 + 2 * i] << 8) | g_buf[8 + 2 * i + 1]); /* skip temperature */
    }
    return 1;
}
