/* simavr harness for the APES pan-tilt firmware.
 *
 * Runs the real arduino_pantilt .elf on a simulated ATmega328P @ 16 MHz,
 * exposes UART0 as a pty (first stdout line: "PTY /dev/pts/N") and closes
 * the loop with motor_model.c: every 100 us of simulated time it samples
 * the Motor Shield pins (Timer2 OCR/COM bits, DIR/BRAKE port bits), steps
 * both axes and drives the pot (A2/A3) and current-sense (A0/A1) ADC inputs.
 *
 * The UART bridge is our own single-threaded pty pump instead of simavr's
 * uart_pty part: uart_pty prints to stdout, creates a shared
 * /tmp/simavr-uart0 symlink, runs a thread and can hang in uart_pty_stop().
 * Here bytes move in simulated time (paced at the line rate), so the link
 * behaves the same at any real-time factor.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "sim_avr.h"
#include "sim_elf.h"
#include "sim_irq.h"
#include "sim_io.h"
#include "sim_time.h"
#include "sim_cycle_timers.h"
#include "avr_adc.h"
#include "avr_uart.h"

#include "motor_model.h"

#define F_CPU_HZ 16000000u
#define MODEL_PERIOD_US 100u
#define BRIDGE_PERIOD_US 500u
#define RX_BYTES_PER_POLL 5   /* 5 B / 500 us ~ 100 kbit/s, below the sim UART's ~107 kbit/s */

/* ATmega328P data-space addresses */
#define R_PORTB 0x25
#define R_DDRB 0x24
#define R_PORTD 0x2B
#define R_DDRD 0x2A
#define R_TCCR2A 0xB0
#define R_OCR2A 0xB3
#define R_OCR2B 0xB4

static struct {
    double rtf;
    const char *elf;
    double noise_mv;
    unsigned seed;
    double init_deg[2];
    double jam_at[2];
    double duration;
    const char *trace;
    int exit_on_eof;
    int verbose;
} opt = {1.0, NULL, 0.0, 1, {0, 0}, {-1, -1}, 0, NULL, 0, 0};

static avr_t *avr;
static axis_params_t prm[2];
static axis_state_t st[2];
static axis_drive_t drv[2];
static FILE *trace_fp;
static uint32_t model_ticks;

static int pty_master = -1, pty_slave = -1;
static char pty_name[128];
static avr_irq_t *uart_in;
static int uart_full;
static uint8_t txbuf[1 << 16];
static size_t tx_head, tx_tail; /* ring, indices mod size */

static void on_signal(int sig)
{
    (void)sig;
    _exit(0); /* no cleanup: simavr parts can hang on teardown */
}

static double gauss(void)
{
    double u1 = (rand() + 1.0) / (RAND_MAX + 2.0), u2 = (rand() + 1.0) / (RAND_MAX + 2.0);
    return sqrt(-2.0 * log(u1)) * cos(2 * M_PI * u2);
}

static uint32_t mv_out(double mv)
{
    if (opt.noise_mv > 0)
        mv += opt.noise_mv * gauss();
    if (mv < 0)
        mv = 0;
    if (mv > 5000)
        mv = 5000;
    return (uint32_t)lround(mv);
}

static int pin(uint8_t port_reg, uint8_t ddr_reg, uint8_t bit)
{
    /* an input pin does not drive the shield: read as low (pull-downs) */
    return (avr->data[ddr_reg] >> bit) & (avr->data[port_reg] >> bit) & 1;
}

static void sample_drive(void)
{
    uint8_t tccr2a = avr->data[R_TCCR2A];
    /* pan = channel A: PWM pin 3 = PD3/OC2B, DIR 12 = PB4, BRAKE 9 = PB1 */
    if (tccr2a & (1 << 5)) /* COM2B1: PWM connected, phase-correct duty = OCR/255 */
        drv[0].duty = avr->data[R_OCR2B] / 255.0;
    else
        drv[0].duty = pin(R_PORTD, R_DDRD, 3);
    drv[0].dir = pin(R_PORTB, R_DDRB, 4);
    drv[0].brake = pin(R_PORTB, R_DDRB, 1);
    /* tilt = channel B: PWM pin 11 = PB3/OC2A, DIR 13 = PB5, BRAKE 8 = PB0 */
    if (tccr2a & (1 << 7)) /* COM2A1 */
        drv[1].duty = avr->data[R_OCR2A] / 255.0;
    else
        drv[1].duty = pin(R_PORTB, R_DDRB, 3);
    drv[1].dir = pin(R_PORTB, R_DDRB, 5);
    drv[1].brake = pin(R_PORTB, R_DDRB, 0);
}

static void drive_adc(void)
{
    avr_raise_irq(avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0), mv_out(axis_sense_mv(&prm[0], &st[0])));
    avr_raise_irq(avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC1), mv_out(axis_sense_mv(&prm[1], &st[1])));
    avr_raise_irq(avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC2), mv_out(axis_pot_mv(&prm[0], &st[0])));
    avr_raise_irq(avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC3), mv_out(axis_pot_mv(&prm[1], &st[1])));
}

static avr_cycle_count_t model_timer(avr_t *a, avr_cycle_count_t when, void *param)
{
    double t;
    int i;
    (void)param;
    (void)a;
    model_ticks++;
    t = model_ticks * (MODEL_PERIOD_US * 1e-6);
    sample_drive();
    for (i = 0; i < 2; i++) {
        if (opt.jam_at[i] >= 0 && t >= opt.jam_at[i] && !st[i].jammed) {
            st[i].jammed = 1;
            fprintf(stderr, "sim: t=%.3f %s jammed\n", t, i ? "tilt" : "pan");
        }
        axis_step(&prm[i], &st[i], &drv[i], MODEL_PERIOD_US * 1e-6);
    }
    drive_adc();
    if (trace_fp && model_ticks % 10 == 0)
        fprintf(trace_fp, "%.4f,%.4f,%.4f,%.2f,%.2f,%.3f,%.3f,%d,%d,%d,%d,%.4f,%.4f\n", t,
                st[0].theta * 180 / M_PI, st[1].theta * 180 / M_PI, st[0].omega * 180 / M_PI,
                st[1].omega * 180 / M_PI, drv[0].duty, drv[1].duty, drv[0].dir, drv[1].dir,
                drv[0].brake, drv[1].brake, st[0].current, st[1].current);
    return when + avr_usec_to_cycles(avr, MODEL_PERIOD_US);
}

/* ---- UART <-> pty ----------------------------------------------------- */

static void uart_out_hook(avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    if (tx_head - tx_tail < sizeof(txbuf)) /* else drop: nobody is reading */
        txbuf[tx_head++ % sizeof(txbuf)] = (uint8_t)value;
}

static void uart_xoff_hook(avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    uart_full = value != 0;
}

static void uart_xon_hook(avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    if (value)
        uart_full = 0;
}

static void flush_tx(void)
{
    while (tx_tail != tx_head) {
        size_t off = tx_tail % sizeof(txbuf);
        size_t n = tx_head - tx_tail;
        ssize_t w;
        if (n > sizeof(txbuf) - off)
            n = sizeof(txbuf) - off;
        w = write(pty_master, txbuf + off, n);
        if (w <= 0) {
            if (w < 0 && errno == EINTR)
                continue;
            /* pty queue full (no reader): drop, a real UART would too */
            if (tx_head - tx_tail > 8192)
                tx_tail = tx_head;
            return;
        }
        tx_tail += (size_t)w;
    }
}

static avr_cycle_count_t bridge_timer(avr_t *a, avr_cycle_count_t when, void *param)
{
    uint8_t buf[RX_BYTES_PER_POLL];
    ssize_t n, i;
    (void)a;
    (void)param;
    flush_tx();
    if (!uart_full) {
        n = read(pty_master, buf, sizeof(buf));
        for (i = 0; i < n; i++)
            avr_raise_irq(uart_in, buf[i]);
    }
    return when + avr_usec_to_cycles(avr, BRIDGE_PERIOD_US);
}

static int open_pty(void)
{
    struct termios tio;
    if (openpty(&pty_master, &pty_slave, pty_name, NULL, NULL) < 0)
        return -1;
    /* raw on the slave side: no echo of firmware output back into its RX */
    tcgetattr(pty_slave, &tio);
    cfmakeraw(&tio);
    tcsetattr(pty_slave, TCSANOW, &tio);
    /* keep our slave fd open: clients can come and go without a hangup */
    fcntl(pty_master, F_SETFL, fcntl(pty_master, F_GETFL) | O_NONBLOCK);
    fcntl(pty_master, F_SETFD, FD_CLOEXEC);
    fcntl(pty_slave, F_SETFD, FD_CLOEXEC);
    return 0;
}

/* ---- main ------------------------------------------------------------- */

static void sim_sleep_none(avr_t *a, avr_cycle_count_t how_long)
{
    /* simavr's default usleep()s through MCU sleep; we pace ourselves */
    (void)a;
    (void)how_long;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void usage(void)
{
    fprintf(stderr,
            "usage: pantilt_sim --elf FW.elf [--rtf R (1; 0 = max speed)] [--noise-mv SIGMA]\n"
            "       [--seed N] [--pan DEG] [--tilt DEG] [--jam-pan T] [--jam-tilt T]\n"
            "       [--duration S] [--trace FILE.csv] [--exit-on-stdin-eof] [--verbose]\n");
    _exit(2);
}

static void parse_args(int argc, char **argv)
{
    int i;
    for (i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
#define NEEDV                                                                                      \
    do {                                                                                           \
        if (!v)                                                                                    \
            usage();                                                                               \
        i++;                                                                                       \
    } while (0)
        if (!strcmp(a, "--rtf")) {
            NEEDV;
            opt.rtf = atof(v);
        } else if (!strcmp(a, "--elf")) {
            NEEDV;
            opt.elf = v;
        } else if (!strcmp(a, "--noise-mv")) {
            NEEDV;
            opt.noise_mv = atof(v);
        } else if (!strcmp(a, "--seed")) {
            NEEDV;
            opt.seed = (unsigned)atol(v);
        } else if (!strcmp(a, "--pan")) {
            NEEDV;
            opt.init_deg[0] = atof(v);
        } else if (!strcmp(a, "--tilt")) {
            NEEDV;
            opt.init_deg[1] = atof(v);
        } else if (!strcmp(a, "--jam-pan")) {
            NEEDV;
            opt.jam_at[0] = atof(v);
        } else if (!strcmp(a, "--jam-tilt")) {
            NEEDV;
            opt.jam_at[1] = atof(v);
        } else if (!strcmp(a, "--duration")) {
            NEEDV;
            opt.duration = atof(v);
        } else if (!strcmp(a, "--trace")) {
            NEEDV;
            opt.trace = v;
        } else if (!strcmp(a, "--exit-on-stdin-eof")) {
            opt.exit_on_eof = 1;
        } else if (!strcmp(a, "--verbose")) {
            opt.verbose = 1;
        } else {
            usage();
        }
    }
    if (!opt.elf || opt.rtf < 0)
        usage();
}

static void check_stdin(void)
{
    struct pollfd p = {0, POLLIN, 0};
    char b[64];
    if (poll(&p, 1, 0) > 0) {
        ssize_t n = read(0, b, sizeof(b));
        if (n == 0 || (n < 0 && errno != EINTR && errno != EAGAIN)) {
            fprintf(stderr, "sim: stdin closed, exiting\n");
            _exit(0);
        }
    }
}

int main(int argc, char **argv)
{
    static union {
        elf_firmware_t fw;
        char pad[sizeof(elf_firmware_t) + 8192]; /* libsimavr may be built with ELF_SYMBOLS */
    } fwu;
    elf_firmware_t *fw = &fwu.fw;
    uint32_t flags = 0;
    int fd, i, pty_line_fd;
    double wall0, next_report = 1.0, sim_s, behind;
    avr_cycle_count_t next_pace = 0;
    const avr_cycle_count_t pace_cycles = F_CPU_HZ / 2000; /* pace every 0.5 ms simulated */
    unsigned pace_count = 0;
    avr_cycle_count_t sleep_cycles = 0;

    /* valid fds 0-2, so openpty never hands out fd 0..2 */
    for (fd = 0; fd < 3; fd++)
        if (fcntl(fd, F_GETFD) < 0 && open("/dev/null", O_RDWR) != fd)
            return 1;
    /* stdout carries only the PTY line: everything simavr prints ("Loaded
     * ... .text", "UART-0 configured ...") goes to stderr */
    pty_line_fd = dup(1);
    dup2(2, 1);
    signal(SIGTERM, on_signal);
    signal(SIGINT, on_signal);
    signal(SIGHUP, on_signal);
    signal(SIGPIPE, SIG_IGN);
    parse_args(argc, argv);
    srand(opt.seed);

    if (elf_read_firmware(opt.elf, fw) != 0) {
        fprintf(stderr, "sim: cannot read %s\n", opt.elf);
        return 1;
    }
    /* no AVR_MCU section in the firmware: set MCU, clock and rails here */
    strcpy(fw->mmcu, "atmega328p");
    fw->frequency = F_CPU_HZ;
    fw->vcc = fw->avcc = fw->aref = 5000;
    avr = avr_make_mcu_by_name("atmega328p");
    if (!avr) {
        fprintf(stderr, "sim: atmega328p not supported by this simavr\n");
        return 1;
    }
    avr_init(avr);
    avr_load_firmware(avr, fw);
    avr->frequency = F_CPU_HZ;
    avr->vcc = avr->avcc = avr->aref = 5000;
    avr->sleep = sim_sleep_none;
    avr->log = LOG_ERROR; /* Timer2 "mode 0 UNSUPPORTED" would flood at every OCR write */

    avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
    flags &= ~(uint32_t)(AVR_UART_FLAG_STDIO | AVR_UART_FLAG_POLL_SLEEP);
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);

    if (open_pty() != 0) {
        perror("sim: openpty");
        return 1;
    }
    uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), uart_out_hook, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF), uart_xoff_hook, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON), uart_xon_hook, NULL);

    for (i = 0; i < 2; i++) {
        axis_default_params(&prm[i], i);
        axis_init_state(&st[i], opt.init_deg[i]);
    }
    drive_adc();
    avr_cycle_timer_register(avr, avr_usec_to_cycles(avr, MODEL_PERIOD_US), model_timer, NULL);
    avr_cycle_timer_register(avr, avr_usec_to_cycles(avr, BRIDGE_PERIOD_US), bridge_timer, NULL);

    if (opt.trace) {
        trace_fp = fopen(opt.trace, "w");
        if (trace_fp)
            fprintf(trace_fp, "t,pan_deg,tilt_deg,pan_dps,tilt_dps,pan_duty,tilt_duty,pan_dir,tilt_dir,"
                              "pan_brake,tilt_brake,pan_a,tilt_a\n");
    }
    if (opt.verbose)
        fprintf(stderr, "sim: J=%.4f kg m^2, Kt=%.3f N m/A, tau_m=%.1f ms, no-load %.1f deg/s\n",
                axis_inertia(&prm[0]), axis_torque_const(&prm[0]), axis_mech_tau(&prm[0]) * 1e3,
                axis_no_load_speed_dps(&prm[0]));

    dprintf(pty_line_fd, "PTY %s\n", pty_name);
    close(pty_line_fd);

    wall0 = now_s();
    for (;;) {
        avr_cycle_count_t c0 = avr->cycle;
        int s = avr_run(avr);
        if (s == cpu_Sleeping)
            sleep_cycles += avr->cycle - c0;
        if (s == cpu_Done || s == cpu_Crashed) {
            fprintf(stderr, "sim: MCU stopped (state %d) at %.3f s\n", s,
                    avr_cycles_to_nsec(avr, avr->cycle) * 1e-9);
            _exit(3);
        }
        if (avr->cycle < next_pace)
            continue;
        next_pace = avr->cycle + pace_cycles;
        sim_s = avr->cycle / (double)F_CPU_HZ;
        if (opt.rtf > 0) {
            behind = now_s() - wall0 - sim_s / opt.rtf;
            if (behind < -2e-4) {
                struct timespec ts;
                ts.tv_sec = 0;
                ts.tv_nsec = (long)(-behind * 1e9);
                nanosleep(&ts, NULL);
            } else if (behind > 0.0005) {
                /* can't keep up: slip the schedule instead of sprinting later,
                 * so wall-clock latencies seen by the host stay honest */
                wall0 += behind - 0.0005;
            }
        }
        if (++pace_count % 20 == 0) { /* every 10 ms simulated */
            if (opt.exit_on_eof)
                check_stdin();
            if (trace_fp)
                fflush(trace_fp);
        }
        if (opt.verbose && sim_s >= next_report) {
            fprintf(stderr, "sim: t=%.1f s wall=%.2f s mcu idle %.0f %%\n", sim_s, now_s() - wall0,
                    100.0 * sleep_cycles / (double)avr->cycle);
            next_report += 1.0;
        }
        if (opt.duration > 0 && sim_s >= opt.duration) {
            if (trace_fp)
                fflush(trace_fp);
            _exit(0);
        }
    }
}
