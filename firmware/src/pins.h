/* Pin map of the motor board (ATmega2560, Arduino Mega numbering in brackets).
 * README.md carries the same table for whoever wires the board. */
#ifndef PINS_H
#define PINS_H

/* Encoders, full quadrature on external interrupts (INT0/INT1 = PD0/PD1 are I2C). */
#define ENC_L_A_PIN PE4 /* INT4 [D2] */
#define ENC_L_B_PIN PE5 /* INT5 [D3] */
#define ENC_R_A_PIN PD2 /* INT2 [D19] */
#define ENC_R_B_PIN PD3 /* INT3 [D18] */

/* Motor driver: PWM on Timer4 fast PWM, direction on port A. */
#define MOT_L_PWM_PIN PH3 /* OC4A [D6] */
#define MOT_R_PWM_PIN PH4 /* OC4B [D7] */
#define MOT_L_DIR_PIN PA0 /* [D22], high = forward */
#define MOT_R_DIR_PIN PA1 /* [D23], high = forward */

/* IR sensors on ADC0..ADC5 [A0..A5]; MPU-6050 on TWI SDA PD1 [D20], SCL PD0 [D21]. */
#define IMU_ADDR 0x68

#endif
