/* ADC, AVcc reference, 125 kHz ADC clock (16 MHz / 128: inside the 50-200 kHz
 * range for full 10-bit accuracy). One conversion is ~104 us; six at 50 Hz is
 * 3% of the CPU, so a polled read is simpler than an interrupt chain. */
#include <avr/io.h>

#include "hw.h"

void adc_init(void)
{
    ADMUX = _BV(REFS0);
    ADCSRB = 0;
    ADCSRA = _BV(ADEN) | _BV(ADPS2) | _BV(ADPS1) | _BV(ADPS0);
    DIDR0 = 0x3F; /* ADC0..5 are analog only: digital input buffers off */
}

uint16_t adc_read(uint8_t channel)
{
    ADMUX = (uint8_t)(_BV(REFS0) | (channel & 0x07u));
    ADCSRA |= _BV(ADSC);
    /* bounded: a conversion is 13 ADC clocks = 1664 CPU cycles */
    for (uint16_t guard = 0; (ADCSRA & _BV(ADSC)) && guard < 20000u; ++guard) {
    }
    return ADC;
}
