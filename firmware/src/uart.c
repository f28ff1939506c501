/* USART0 (the USB serial of the Mega) with interrupt-driven ring buffers, so a
 * 70-byte telemetry frame never blocks the control loop. U2X with UBRR=16 gives
 * 117647 baud (+2.1%), the usual setting for 115200 at 16 MHz. */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/atomic.h>

#include "hw.h"
#include "robot_protocol.h"

#define RX_SIZE 128u /* power of two: indices wrap with a mask */
#define TX_SIZE 256u

static volatile uint8_t rx_buf[RX_SIZE];
static volatile uint8_t rx_head, rx_tail, rx_over;
static volatile uint8_t tx_buf[TX_SIZE];
static volatile uint8_t tx_head, tx_tail; /* uint8_t wraps at 256 == TX_SIZE */

ISR(USART0_RX_vect)
{
    uint8_t b = UDR0;
    uint8_t next = (uint8_t)((rx_head + 1u) & (RX_SIZE - 1u));
    if (next == rx_tail) {
        rx_over = 1; /* drop: the frame it belonged to will fail its CRC */
        return;
    }
    rx_buf[rx_head] = b;
    rx_head = next;
}

ISR(USART0_UDRE_vect)
{
    if (tx_head == tx_tail) {
        UCSR0B &= (uint8_t)~_BV(UDRIE0);
        return;
    }
    UDR0 = tx_buf[tx_tail];
    tx_tail++;
}

void uart_init(void)
{
    UCSR0A = _BV(U2X0);
    UBRR0 = (uint16_t)(F_CPU / (8ul * RP_BAUD) - 1ul);
    UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);
    UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
}

int16_t uart_getc(void)
{
    if (rx_head == rx_tail) {
        return -1;
    }
    uint8_t b = rx_buf[rx_tail];
    rx_tail = (uint8_t)((rx_tail + 1u) & (RX_SIZE - 1u));
    return b;
}

uint8_t uart_tx_free(void)
{
    return (uint8_t)(TX_SIZE - 1u - (uint8_t)(tx_head - tx_tail));
}

void uart_putc(uint8_t b)
{
    tx_buf[tx_head] = b;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE)
    {
        tx_head++;
        UCSR0B |= _BV(UDRIE0);
    }
}

uint8_t uart_rx_overflowed(void)
{
    uint8_t o;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE)
    {
        o = rx_over;
        rx_over = 0;
    }
    return o;
}
