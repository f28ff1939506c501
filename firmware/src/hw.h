/* Hardware shell of the motor board: one small driver per peripheral. */
#ifndef HW_H
#define HW_H

#include <stdint.h>

/* clock.c: Timer0 1 kHz tick */
void clock_init(void);
uint32_t clock_ms(void);

/* uart.c: USART0 at 115200 8N1, interrupt driven */
void uart_init(void);
int16_t uart_getc(void);       /* -1 when empty */
uint8_t uart_tx_free(void);    /* bytes that fit in the TX ring */
void uart_putc(uint8_t b);     /* caller checks uart_tx_free first */
uint8_t uart_rx_overflowed(void); /* returns and clears the overflow latch */

/* encoders.c: quadrature counts, positive = forward */
void encoders_init(void);
void encoders_read(int32_t *left, int32_t *right);

/* motors.c: signed PWM -255..255 */
void motors_init(void);
void motors_set(int16_t left, int16_t right);

/* adc.c */
void adc_init(void);
uint16_t adc_read(uint8_t channel);

/* imu.c: MPU-6050 over interrupt-driven TWI; start on one tick, collect on the next */
void imu_init(void);
void imu_start(void);
uint8_t imu_collect(int16_t accel[3], int16_t gyro[3]); /* 1 fresh data, 0 missing/failed */

#endif
