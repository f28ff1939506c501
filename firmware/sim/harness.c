/*
 * fw_harness - run the UNMODIFIED motor-board ELF in simavr with its world:
 *   UART0 <-> a pty of our own (path printed on stdout as "PTY /dev/pts/N"),
 *   Timer4 compare registers + direction pins -> two motor models -> quadrature
 *   edges on INT4/INT5 (left) and INT2/INT3 (right),
 *   fixed IR voltages on ADC0..5, an MPU-6050 on TWI at 0x68 (or none).
 * Real time by default (--speed 0 runs as fast as the host allows).
 *
 * usage: fw_harness [options] firmware.elf
 *   --pty-file PATH     also write the pty path to PATH (atomically)
 *   --ir MV,MV,...      six ADC input voltages in mV (default 400,800,1200,1600,2000,2400)
 *   --imu present|absent  answer the MPU-6050 or leave the bus empty (default present)
 *   --accel X,Y,Z --gyro X,Y,Z   raw IMU values served (default 0,0,16384 / 10,-20,30)
 *   --deadzone L,R      true motor dead zones in PWM (default 40,42)
 *   --tau S             motor time constant (default 0.08)
 *   --omega-max W       rad/s at PWM 255 (default 12)
 *   --ticks N           quadrature edges per wheel revolution (default 360)
 *   --speed X           simulated seconds per wall second (default 1; 0 = unthrottled)
 *   --seconds S         stop after S simulated seconds (default: run until SIGINT/SIGTERM)
 *   --trace PATH        CSV log: "pwm,t_us,left,right" on each PWM change and
 *                       "rx,t_us,n" when n host bytes enter the AVR's UART
 */
#define _GNU_SOURCE
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "avr_adc.h"
#include "avr_ioport.h"
#include "avr_twi.h"
#include "avr_uart.h"
#include "sim_avr.h"
#include "sim_cycle_timers.h"
#include "sim_elf.h"
#include "sim_irq.h"
#include "sim_time.h"

#include "motor_model.h"
#include "pty_bridge.h"

#define F_CPU_HZ 16000000u
#define MODEL_PERIOD_US 50u /* < one encoder edge per period up to ~20k edges/s */

/* ATmega2560 data-space addresses (datasheet register summary). The harness reads
 * the compare registers directly: they hold the duty whatever simavr's waveform
 * support, and the COM bits tell whether the output is connected at all. */
#define REG_PORTA 0x22u
#define REG_TCCR4A 0xA0u
#define REG_OCR4AL 0xA8u
#define REG_OCR4BL 0xAAu
#define BIT_COM4A1 7u
#define BIT_COM4B1 5u
#define PIN_DIR_L 0u /* PA0 */
#define PIN_DIR_R 1u /* PA1 */

static volatile sig_atomic_t g_stop;

typedef struct {
    avr_t *avr;
    pty_bridge_t pty;
    motor_model_t left, right;
    avr_irq_t *enc_irq[4]; /* left A, left B, right A, right B */
    avr_irq_t *uart_in;
    int uart_xon;
    unsigned char tx[8192];
    size_t tx_len;
    unsigned char rx[4096];
    size_t rx_len, rx_pos;
    int pwm_l, pwm_r;
    FILE *trace;
    /* MPU-6050 model */
    int imu_present;
    uint8_t imu_regs[128];
    uint8_t imu_ptr;
    int imu_selected;
    int imu_first_write;
} harness_t;

static harness_t H;

static void on_signal(int sig)
{
    (void)sig;
    g_stop = 1;
}

static double sim_us(void)
{
    return (double)H.avr->cycle * 1e6 / (double)H.avr->frequency;
}

static int parse_list(const char *s, double *out, int n)
{
    for (int i = 0; i < n; ++i) {
        char *end;
        out[i] = strtod(s, &end);
        if (end == s) return -1;
        s = end;
        if (i + 1 < n) {
            if (*s != ',') return -1;
            s++;
        }
    }
    return *s == '\0' ? 0 : -1;
}

/* ---------------------------------------------------------------- UART <-> pty */

static void uart_out_hook(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    if (H.tx_len < sizeof H.tx) {
        H.tx[H.tx_len++] = (unsigned char)value; /* else dropped, like a line nobody reads */
    }
}

static void uart_xon_hook(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)value;
    (void)param;
    H.uart_xon = 1;
}

static void uart_xoff_hook(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)value;
    (void)param;
    H.uart_xon = 0;
}

static void service_uart(void)
{
    if (H.tx_len) {
        ssize_t w = pty_bridge_write(&H.pty, H.tx, H.tx_len);
        if (w < 0 || (size_t)w == H.tx_len || H.tx_len == sizeof H.tx) {
            H.tx_len = 0; /* written, or nobody reads: do not grow without bound */
        } else if (w > 0) {
            memmove(H.tx, H.tx + w, H.tx_len - (size_t)w);
            H.tx_len -= (size_t)w;
        }
    }
    if (H.rx_pos == H.rx_len) {
        ssize_t n = pty_bridge_read(&H.pty, H.rx, sizeof H.rx);
        H.rx_pos = 0;
        H.rx_len = n > 0 ? (size_t)n : 0;
    }
    size_t fed = 0;
    while (H.rx_pos < H.rx_len && H.uart_xon) {
        avr_raise_irq(H.uart_in, H.rx[H.rx_pos++]);
        fed++;
    }
    if (fed && H.trace) fprintf(H.trace, "rx,%.0f,%zu\n", sim_us(), fed);
}

/* ---------------------------------------------------------------- motors + encoders */

static int read_pwm(uint8_t ocr_reg, unsigned com_bit, unsigned dir_bit)
{
    const uint8_t *d = H.avr->data;
    int duty = (d[REG_TCCR4A] >> com_bit) & 1u ? d[ocr_reg] : 0;
    int forward = (d[REG_PORTA] >> dir_bit) & 1u;
    return forward ? duty : -duty;
}

static void emit_edge(motor_model_t *m, avr_irq_t *a_irq, avr_irq_t *b_irq)
{
    int64_t target = motor_model_target_count(m);
    if (target == m->count) return;
    m->count += target > m->count ? 1 : -1; /* one edge per period: each gets its own interrupt */
    int a, b;
    motor_model_levels(m->count, &a, &b);
    avr_raise_irq(a_irq, (uint32_t)a);
    avr_raise_irq(b_irq, (uint32_t)b);
}

static avr_cycle_count_t model_tick(struct avr_t *avr, avr_cycle_count_t when, void *param)
{
    (void)param;
    int l = read_pwm(REG_OCR4AL, BIT_COM4A1, PIN_DIR_L);
    int r = read_pwm(REG_OCR4BL, BIT_COM4B1, PIN_DIR_R);
    if ((l != H.pwm_l || r != H.pwm_r) && H.trace) {
        fprintf(H.trace, "pwm,%.0f,%d,%d\n", sim_us(), l, r);
    }
    H.pwm_l = l;
    H.pwm_r = r;
    double dt = MODEL_PERIOD_US * 1e-6;
    motor_model_step(&H.left, l, dt);
    motor_model_step(&H.right, r, dt);
    emit_edge(&H.left, H.enc_irq[0], H.enc_irq[1]);
    emit_edge(&H.right, H.enc_irq[2], H.enc_irq[3]);
    return when + avr_usec_to_cycles(avr, MODEL_PERIOD_US);
}

/* ---------------------------------------------------------------- MPU-6050 on TWI */

static void twi_reply(uint8_t msg, uint8_t addr, uint8_t data)
{
    avr_raise_irq(avr_io_getirq(H.avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_INPUT), avr_twi_irq_msg(msg, addr, data));
}

static void twi_out_hook(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    avr_twi_msg_irq_t v;
    v.u.v = value;
    if (getenv("FW_HARNESS_TWI_DEBUG")) fprintf(stderr, "twi msg %02x addr %02x data %02x\n", v.u.twi.msg, v.u.twi.addr, v.u.twi.data);
    if (v.u.twi.msg & TWI_COND_STOP) {
        H.imu_selected = 0;
    }
    if (v.u.twi.msg & TWI_COND_START) {
        H.imu_selected = 0;
        if (H.imu_present && (v.u.twi.addr >> 1) == 0x68) {
            H.imu_selected = 1;
            H.imu_first_write = 1;
            twi_reply(TWI_COND_ACK, v.u.twi.addr, 1);
        }
        return;
    }
    if (!H.imu_selected) return; /* nobody on the bus: the master sees a NACK */
    if (v.u.twi.msg & TWI_COND_WRITE) {
        twi_reply(TWI_COND_ACK, v.u.twi.addr, 1);
        if (H.imu_first_write) {
            H.imu_ptr = v.u.twi.data & 0x7F; /* first byte selects the register */
            H.imu_first_write = 0;
        } else {
            H.imu_regs[H.imu_ptr & 0x7F] = v.u.twi.data;
            H.imu_ptr++;
        }
    }
    if (v.u.twi.msg & TWI_COND_READ) {
        twi_reply(TWI_COND_READ, v.u.twi.addr, H.imu_regs[H.imu_ptr & 0x7F]);
        H.imu_ptr++;
    }
}

static void twi_status_hook(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    fprintf(stderr, "twi status %02x at %.1f us\n", value, sim_us());
}

static void imu_set(uint8_t reg, double v)
{
    int16_t x = (int16_t)v;
    H.imu_regs[reg] = (uint8_t)((uint16_t)x >> 8);
    H.imu_regs[reg + 1] = (uint8_t)x;
}

/* ---------------------------------------------------------------- main */

static void usage(void)
{
    fprintf(stderr, "usage: fw_harness [--pty-file P] [--ir mv*6] [--imu present|absent] [--accel x,y,z] "
                    "[--gyro x,y,z] [--deadzone l,r] [--tau s] [--omega-max w] [--ticks n] [--speed x] "
                    "[--seconds s] [--trace P] firmware.elf\n");
    exit(2);
}

int main(int argc, char **argv)
{
    const char *pty_file = NULL, *elf = NULL, *trace = NULL;
    double ir[6] = {400, 800, 1200, 1600, 2000, 2400};
    double accel[3] = {0, 0, 16384}, gyro[3] = {10, -20, 30}, dz[2] = {40, 42};
    double tau = 0.08, omega_max = 12.0, speed = 1.0, seconds = 0;
    int ticks = 360;
    H.imu_present = 1;
    for (int i = 1; i < argc; ++i) {
        const char *a = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        int ok = 1;
        if (!strcmp(a, "--pty-file") && v) pty_file = v;
        else if (!strcmp(a, "--ir") && v) ok = parse_list(v, ir, 6) == 0;
        else if (!strcmp(a, "--imu") && v) { H.imu_present = !strcmp(v, "present"); ok = H.imu_present || !strcmp(v, "absent"); }
        else if (!strcmp(a, "--accel") && v) ok = parse_list(v, accel, 3) == 0;
        else if (!strcmp(a, "--gyro") && v) ok = parse_list(v, gyro, 3) == 0;
        else if (!strcmp(a, "--deadzone") && v) ok = parse_list(v, dz, 2) == 0;
        else if (!strcmp(a, "--tau") && v) tau = atof(v);
        else if (!strcmp(a, "--omega-max") && v) omega_max = atof(v);
        else if (!strcmp(a, "--ticks") && v) ticks = atoi(v);
        else if (!strcmp(a, "--speed") && v) speed = atof(v);
        else if (!strcmp(a, "--seconds") && v) seconds = atof(v);
        else if (!strcmp(a, "--trace") && v) trace = v;
        else if (a[0] != '-' && !elf) { elf = a; continue; }
        else usage();
        if (!ok) usage();
        ++i;
    }
    if (!elf || tau <= 0 || ticks <= 0 || omega_max <= 0 || speed < 0) usage();

    /* stdout carries only the machine-readable PTY line: simavr's own chatter
     * ("Loaded ... .text") goes to stderr from here on. */
    FILE *out = fdopen(dup(STDOUT_FILENO), "w");
    if (!out || dup2(STDERR_FILENO, STDOUT_FILENO) < 0) {
        perror("fw_harness: stdout");
        return 1;
    }

    elf_firmware_t fw;
    memset(&fw, 0, sizeof fw);
    if (elf_read_firmware(elf, &fw) != 0) {
        fprintf(stderr, "fw_harness: cannot read %s\n", elf);
        return 1;
    }
    H.avr = avr_make_mcu_by_name("atmega2560");
    if (!H.avr) {
        fprintf(stderr, "fw_harness: simavr has no atmega2560\n");
        return 1;
    }
    avr_init(H.avr);
    avr_load_firmware(H.avr, &fw);
    /* The ELF carries no .mmcu section: without these simavr runs at 1 MHz and the
     * ADC reads 0. */
    H.avr->frequency = F_CPU_HZ;
    H.avr->vcc = H.avr->avcc = H.avr->aref = 5000;

    uint32_t flags = 0;
    avr_ioctl(H.avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
    flags &= ~(AVR_UART_FLAG_POLL_SLEEP | AVR_UART_FLAG_STDIO); /* no idle usleep, no console echo */
    avr_ioctl(H.avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    H.uart_in = avr_io_getirq(H.avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    avr_irq_register_notify(avr_io_getirq(H.avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), uart_out_hook, NULL);
    avr_irq_register_notify(avr_io_getirq(H.avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON), uart_xon_hook, NULL);
    avr_irq_register_notify(avr_io_getirq(H.avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF), uart_xoff_hook, NULL);
    H.uart_xon = 1;

    H.enc_irq[0] = avr_io_getirq(H.avr, AVR_IOCTL_IOPORT_GETIRQ('E'), 4);
    H.enc_irq[1] = avr_io_getirq(H.avr, AVR_IOCTL_IOPORT_GETIRQ('E'), 5);
    H.enc_irq[2] = avr_io_getirq(H.avr, AVR_IOCTL_IOPORT_GETIRQ('D'), 2);
    H.enc_irq[3] = avr_io_getirq(H.avr, AVR_IOCTL_IOPORT_GETIRQ('D'), 3);
    for (int i = 0; i < 4; ++i) avr_raise_irq(H.enc_irq[i], 0);
    motor_model_init(&H.left, dz[0], omega_max, tau, ticks);
    motor_model_init(&H.right, dz[1], omega_max, tau, ticks);

    for (int i = 0; i < 6; ++i) {
        avr_raise_irq(avr_io_getirq(H.avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0 + i), (uint32_t)ir[i]);
    }

    for (int i = 0; i < 3; ++i) {
        imu_set((uint8_t)(0x3B + 2 * i), accel[i]);
        imu_set((uint8_t)(0x43 + 2 * i), gyro[i]);
    }
    imu_set(0x41, 1000); /* temperature register, skipped by the firmware */
    H.imu_regs[0x75] = 0x68; /* WHO_AM_I */
    avr_irq_register_notify(avr_io_getirq(H.avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_OUTPUT), twi_out_hook, NULL);
    if (getenv("FW_HARNESS_TWI_DEBUG"))
        avr_irq_register_notify(avr_io_getirq(H.avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_STATUS), twi_status_hook, NULL);

    if (trace) {
        H.trace = fopen(trace, "w");
        if (!H.trace) {
            perror("fw_harness: trace");
            return 1;
        }
        setvbuf(H.trace, NULL, _IOLBF, 0);
    }
    avr_cycle_timer_register_usec(H.avr, MODEL_PERIOD_US, model_tick, NULL);

    if (pty_bridge_open(&H.pty) != 0) {
        perror("fw_harness: pty");
        return 1;
    }
    if (pty_file) {
        char tmp[4096];
        snprintf(tmp, sizeof tmp, "%s.tmp", pty_file);
        FILE *f = fopen(tmp, "w");
        if (!f || fprintf(f, "%s\n", H.pty.path) < 0 || fclose(f) != 0 || rename(tmp, pty_file) != 0) {
            perror("fw_harness: pty-file");
            return 1;
        }
    }
    fprintf(out, "PTY %s\n", H.pty.path);
    fflush(out);

    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    signal(SIGPIPE, SIG_IGN);

    struct timespec t0;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    int state = cpu_Running;
    while (!g_stop) {
        for (int i = 0; i < 2000; ++i) { /* ~0.1-0.2 ms of AVR time between services */
            state = avr_run(H.avr);
            if (state == cpu_Done || state == cpu_Crashed) break;
        }
        if (state == cpu_Done || state == cpu_Crashed) {
            fprintf(stderr, "fw_harness: AVR stopped (%s) at %.3f s\n", state == cpu_Done ? "done" : "crashed",
                    sim_us() / 1e6);
            break;
        }
        service_uart();
        double sim_s = sim_us() / 1e6;
        if (seconds > 0 && sim_s >= seconds) break;
        if (speed > 0) {
            struct timespec now;
            clock_gettime(CLOCK_MONOTONIC, &now);
            double wall = (double)(now.tv_sec - t0.tv_sec) + (double)(now.tv_nsec - t0.tv_nsec) * 1e-9;
            double ahead = sim_s / speed - wall;
            if (ahead < -0.02) {
                /* Fell behind (a loaded host): carry on from here instead of bursting to catch up, as a
                 * real board never runs faster than real time; the board's clock just lags the wall. */
                double lag = -ahead - 0.02;
                t0.tv_sec += (time_t)lag;
                t0.tv_nsec += (long)((lag - (double)(time_t)lag) * 1e9);
                if (t0.tv_nsec >= 1000000000L) {
                    t0.tv_sec += 1;
                    t0.tv_nsec -= 1000000000L;
                }
            } else if (ahead > 0.001) {
                struct timespec d = {0, (long)(ahead * 1e9)};
                nanosleep(&d, NULL);
            }
        }
    }
    fprintf(stderr, "fw_harness: stopped at %.3f s simulated; wheels %.3f / %.3f rad/s\n", sim_us() / 1e6,
            H.left.omega, H.right.omega);
    if (H.trace) fclose(H.trace);
    pty_bridge_close(&H.pty);
    return state == cpu_Crashed ? 1 : 0;
}
