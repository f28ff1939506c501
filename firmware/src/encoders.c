/* Quadrature decoding on INT2..INT5, any-edge: every edge of A and of B counts,
 * so one encoder line cycle is 4 counts (ticks_per_rev counts these edges).
 * A leading B (00 -> 10 -> 11 -> 01) is forward. Invalid double transitions
 * (both lines changed between two interrupts) are ignored rather than guessed. */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/atomic.h>

#include "hw.h"
#include "pins.h"

static const int8_t QDEC[16] = {0, -1, +1, 0, +1, 0, 0, -1, -1, 0, 0, +1, 0, +1, -1, 0};

static volatile int32_t count_l, count_r;
static volatile uint8_t state_l, state_r;

static inline uint8_t read_l(void)
{
    uint8_t p = PINE;
    return (uint8_t)((((p >> ENC_L_A_PIN) & 1u) << 1) | ((p >> ENC_L_B_PIN) & 1u));
}

static inline uint8_t read_r(void)
{
    uint8_t p = PIND;
    return (uint8_t)((((p >> ENC_R_A_PIN) & 1u) << 1) | ((p >> ENC_R_B_PIN) & 1u));
}

static inline void step_l(void)
{
    uint8_t s = read_l();
    count_l += QDEC[(state_l << 2) | s];
    state_l = s;
}

static inline void step_r(void)
{
    uint8_t s = read_r();
    count_r += QDEC[(state_r << 2) | s];
    state_r = s;
}

ISR(INT4_vect) { step_l(); }
ISR(INT5_vect) { step_l(); }
ISR(INT2_vect) { step_r(); }
ISR(INT3_vect) { step_r(); }

void encoders_init(void)
{
    DDRE &= (uint8_t)~(_BV(ENC_L_A_PIN) | _BV(ENC_L_B_PIN));
    PORTE |= _BV(ENC_L_A_PIN) | _BV(ENC_L_B_PIN); /* pull-ups: open-collector encoders */
    DDRD &= (uint8_t)~(_BV(ENC_R_A_PIN) | _BV(ENC_R_B_PIN));
    PORTD |= _BV(ENC_R_A_PIN) | _BV(ENC_R_B_PIN);
    state_l = read_l();
    state_r = read_r();
    /* ISCn1:0 = 01: any logical change */
    EICRA = (uint8_t)((EICRA & 0x0Fu) | _BV(ISC20) | _BV(ISC30));
    EICRB = (uint8_t)((EICRB & 0xF0u) | _BV(ISC40) | _BV(ISC50));
    EIFR = _BV(INTF2) | _BV(INTF3) | _BV(INTF4) | _BV(INTF5);
    EIMSK |= _BV(INT2) | _BV(INT3) | _BV(INT4) | _BV(INT5);
}

void encoders_read(int32_t *left, int32_t *right)
{
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE)
    {
        *left = count_l;
        *right = count_r;
    }
}
