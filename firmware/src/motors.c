/* Motor PWM on Timer4, 8-bit fast PWM at 16 MHz / 8 / 256 = 7.8 kHz (set up here
 * rather than by analogWrite(), whose phase-correct mode simavr does not model).
 * A zero duty disconnects the compare output and drives the pin low: fast PWM
 * with OCR = 0 still emits a one-clock pulse every period. */
#include <avr/io.h>

#include "hw.h"
#include "pins.h"

void motors_init(void)
{
    PORTH &= (uint8_t)~(_BV(MOT_L_PWM_PIN) | _BV(MOT_R_PWM_PIN));
    DDRH |= _BV(MOT_L_PWM_PIN) | _BV(MOT_R_PWM_PIN);
    PORTA &= (uint8_t)~(_BV(MOT_L_DIR_PIN) | _BV(MOT_R_DIR_PIN));
    DDRA |= _BV(MOT_L_DIR_PIN) | _BV(MOT_R_DIR_PIN);
    OCR4A = 0;
    OCR4B = 0;
    TCCR4A = _BV(WGM40);             /* WGM4 = 0101: fast PWM, 8-bit, TOP 0xFF */
    TCCR4B = _BV(WGM42) | _BV(CS41); /* clk/8 */
}

static uint8_t mag(int16_t v)
{
    if (v < 0) v = (int16_t)-v;
    return v > 255 ? 255 : (uint8_t)v;
}

void motors_set(int16_t left, int16_t right)
{
    uint8_t l = mag(left), r = mag(right);
    if (left >= 0) PORTA |= _BV(MOT_L_DIR_PIN); else PORTA &= (uint8_t)~_BV(MOT_L_DIR_PIN);
    if (right >= 0) PORTA |= _BV(MOT_R_DIR_PIN); else PORTA &= (uint8_t)~_BV(MOT_R_DIR_PIN);
    OCR4A = l;
    OCR4B = r;
    uint8_t a = TCCR4A & (uint8_t)~(_BV(COM4A1) | _BV(COM4A0) | _BV(COM4B1) | _BV(COM4B0));
    if (l) a |= _BV(COM4A1); /* non-inverting */
    if (r) a |= _BV(COM4B1);
    TCCR4A = a;
}
