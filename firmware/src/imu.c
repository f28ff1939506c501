/* MPU-6050 over TWI at 400 kHz, polled, every wait bounded. A missing or stuck
 * IMU must cost a status flag, never the control loop: each TWINT wait gives up
 * after ~0.5 ms and the transaction is abandoned with a STOP. */
#include <avr/io.h>
#include <util/twi.h>

#include "hw.h"
#include "pins.h"

#define TWI_WAIT_LOOPS 2000u /* ~0.5 ms at 16 MHz, > 10 bit times at 400 kHz */
#define MPU_PWR_MGMT_1 0x6Bu
#define MPU_ACCEL_XOUT_H 0x3Bu

static uint8_t g_ready; /* the wake-up write succeeded */

static uint8_t twi_wait(void)
{
    for (uint16_t i = 0; i < TWI_WAIT_LOOPS; ++i) {
        if (TWCR & _BV(TWINT)) return 1;
    }
    return 0;
}

static void twi_stop(void)
{
    TWCR = _BV(TWINT) | _BV(TWEN) | _BV(TWSTO);
}

static uint8_t twi_start(uint8_t sla, uint8_t want)
{
    TWCR = _BV(TWINT) | _BV(TWEN) | _BV(TWSTA);
    if (!twi_wait() || (TW_STATUS != TW_START && TW_STATUS != TW_REP_START)) return 0;
    TWDR = sla;
    TWCR = _BV(TWINT) | _BV(TWEN);
    if (!twi_wait()) return 0;
    uint8_t st = TW_STATUS;
    /* simavr 1.6 reports an acknowledged SLA+W as 0x28 (data ACK) instead of 0x18.
     * Hardware never gives 0x28 here, so accepting both is safe; a NACK (0x20,
     * 0x48) is still a missing IMU. */
    return st == want || (want == TW_MT_SLA_ACK && st == TW_MT_DATA_ACK);
}

static uint8_t twi_write(uint8_t b)
{
    TWDR = b;
    TWCR = _BV(TWINT) | _BV(TWEN);
    return twi_wait() && TW_STATUS == TW_MT_DATA_ACK;
}

static uint8_t twi_read(uint8_t ack, uint8_t *b)
{
    TWCR = (uint8_t)(_BV(TWINT) | _BV(TWEN) | (ack ? _BV(TWEA) : 0));
    if (!twi_wait() || TW_STATUS != (ack ? TW_MR_DATA_ACK : TW_MR_DATA_NACK)) return 0;
    *b = TWDR;
    return 1;
}

static uint8_t wake(void)
{
    uint8_t ok = twi_start((uint8_t)(IMU_ADDR << 1) | TW_WRITE, TW_MT_SLA_ACK) && twi_write(MPU_PWR_MGMT_1) &&
                 twi_write(0x00); /* leave sleep, internal oscillator */
    twi_stop();
    return ok;
}

void imu_init(void)
{
    TWSR = 0;                                        /* prescaler 1 */
    TWBR = (uint8_t)((F_CPU / 400000ul - 16u) / 2u); /* 400 kHz */
    TWCR = _BV(TWEN);
    g_ready = wake();
}

uint8_t imu_read(int16_t accel[3], int16_t gyro[3])
{
    uint8_t raw[14];
    if (!g_ready) {
        g_ready = wake(); /* retried at the IMU rate: an IMU plugged in late is picked up */
        if (!g_ready) return 0;
    }
    uint8_t ok = twi_start((uint8_t)(IMU_ADDR << 1) | TW_WRITE, TW_MT_SLA_ACK) && twi_write(MPU_ACCEL_XOUT_H) &&
                 twi_start((uint8_t)(IMU_ADDR << 1) | TW_READ, TW_MR_SLA_ACK);
    for (uint8_t i = 0; ok && i < sizeof raw; ++i) {
        ok = twi_read(i + 1u < sizeof raw, &raw[i]);
    }
    twi_stop();
    if (!ok) {
        g_ready = 0;
        return 0;
    }
    for (uint8_t i = 0; i < 3; ++i) {
        accel[i] = (int16_t)((uint16_t)(raw[2 * i] << 8) | raw[2 * i + 1]);          /* big-endian on the chip */
        gyro[i] = (int16_t)((uint16_t)(raw[8 + 2 * i] << 8) | raw[8 + 2 * i + 1]); /* skip temperature */
    }
    return 1;
}
