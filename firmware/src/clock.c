/* 1 ms system tick on Timer0 (CTC, 16 MHz / 64 / 250). Timer4 stays free for PWM. */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/atomic.h>

#include "hw.h"

static volatile uint32_t g_ms;

ISR(TIMER0_COMPA_vect)
{
    g_ms++;
}

void clock_init(void)
{
    TCCR0A = _BV(WGM01);
    TCCR0B = _BV(CS01) | _BV(CS00);
    OCR0A = (uint8_t)(F_CPU / 64u / 1000u - 1u);
    TIMSK0 = _BV(OCIE0A);
}

uint32_t clock_ms(void)
{
    uint32_t t;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { t = g_ms; }
    return t;
}
