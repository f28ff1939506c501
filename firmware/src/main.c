/* Motor board main loop: the hardware shell around board_core.
 * Fixed rates: control (encoders + PID + watchdog) at 100 Hz, IR ADC and IMU at
 * 50 Hz, telemetry at 50 Hz (from the core). Motors are off from reset until the
 * core has a valid WHEEL_CMD. The AVR watchdog resets the board (motors off) if
 * this loop ever stalls for 250 ms. */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/wdt.h>

#include "board_core.h"
#include "hw.h"

static bc_core_t g_core; /* static: the stack stays small and its size is known */

/* A watchdog reset leaves the WDT running; stop it before init can take longer. */
void early_wdt_off(void) __attribute__((naked, used, section(".init3")));
void early_wdt_off(void)
{
    MCUSR = 0;
    wdt_disable();
}

static void sample_sensors(bc_inputs_t *in)
{
    for (uint8_t ch = 0; ch < RP_IR_COUNT; ++ch) {
        in->ir[ch] = adc_read(ch);
    }
    in->imu_ok = imu_collect(in->accel, in->gyro); /* started one tick ago */
}

int main(void)
{
    bc_inputs_t in = {0};
    motors_init(); /* first: outputs low before anything else can run */
    motors_set(0, 0);
    bc_init(&g_core);
    clock_init();
    uart_init();
    encoders_init();
    adc_init();
    imu_init();
    wdt_enable(WDTO_250MS);
    sei();

    uint32_t next_ctrl = clock_ms() + BC_CONTROL_PERIOD_MS;
    uint8_t tick = 0;
    for (;;) {
        wdt_reset();
        int16_t c;
        while ((c = uart_getc()) >= 0) {
            uint8_t b = (uint8_t)c;
            bc_feed_rx(&g_core, &b, 1);
        }
        if (uart_rx_overflowed()) {
            bc_raise_flag(&g_core, RP_ST_RX_OVERFLOW);
        }

        uint32_t now = clock_ms();
        if ((int32_t)(now - next_ctrl) >= 0) {
            /* catch up one period at a time, but never replay a long stall */
            next_ctrl = ((int32_t)(now - next_ctrl) > 5 * (int32_t)BC_CONTROL_PERIOD_MS)
                            ? now + BC_CONTROL_PERIOD_MS
                            : next_ctrl + BC_CONTROL_PERIOD_MS;
            if ((tick++ & 1u) == 0) {
                sample_sensors(&in); /* 50 Hz */
            } else {
                imu_start(); /* 50 Hz, collected on the next tick */
            }
            encoders_read(&in.enc_left, &in.enc_right);
            bc_step(&g_core, BC_CONTROL_PERIOD_MS, &in);
            int16_t l, r;
            bc_pwm(&g_core, &l, &r);
            motors_set(l, r);
        }

        uint8_t chunk[32];
        uint8_t room = uart_tx_free();
        size_t n = bc_tx_take(&g_core, chunk, room < sizeof chunk ? room : sizeof chunk);
        for (size_t i = 0; i < n; ++i) {
            uart_putc(chunk[i]);
        }
    }
}
