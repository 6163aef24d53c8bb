/*
 * simavr harness: run the real triggerbox firmware ELF as an ATmega328P with
 * UART0 on a pseudo-terminal, and record every D9 (OC1A, PORTB1) edge with
 * its emulated time.
 *
 * Why: the host driver's behaviour suite runs against the real firmware in CI
 * without hardware. simavr's own binary has no UART-to-pty option, and its
 * parts library hard-codes a /tmp symlink (parallel runs collide), hence
 * this small harness (see shared/reference/firmware-emulation.md).
 *
 * usage: harness [-r] [-s SPEED] [-o FILE] [-u] [-t SECONDS] firmware.elf
 *   -r          throttle to real time (for clock-model tests)
 *   -s SPEED    with -r: emulated seconds per wall second (default 1; 0.5 keeps pace on a loaded machine)
 *   -o FILE     write records to FILE instead of stdout
 *   -u          also record UART bytes (R = into the MCU, T = out of it)
 *   -t SECONDS  stop after this much emulated time (default: run until killed)
 * stdout first line: "PTY /dev/pts/N"; then records, one per line:
 *   E <cycle> <level> <host CLOCK_MONOTONIC ns>     D9 edge
 *   R|T <cycle> <byte hex>                          UART byte (with -u)
 * Emulated time = cycle / 16e6 s.
 *
 * Baud rates are modelled on the way in: the host's rate is the pty's termios
 * speed (what pyserial set), the MCU's comes from UBRR0/U2X0; a byte sent at
 * a rate more than 5% off the MCU's arrives garbled; bytes are paced at the
 * host's rate (10 bit times each) (as 0x00, what a UART
 * samples from a slower line), as on silicon - so a host talking 115200 into
 * the 9600-baud name window loses its first bytes, and one talking 9600 after
 * the switch loses them all.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <pty.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <simavr/avr_ioport.h>
#include <simavr/avr_uart.h>
#include <simavr/sim_avr.h>
#include <simavr/sim_elf.h>
#include <simavr/sim_irq.h>
#include <simavr/sim_time.h>

#define POLL_US 100
#define F_CPU_HZ 16000000UL

typedef struct {
    avr_t *avr;
    int master;
    FILE *out;
    int log_uart;
    int throttle;
    double speed;
    int xon;                  /* the firmware's UART can take input */
    uint8_t pending[4096];    /* pty bytes not yet given to the MCU */
    size_t npending, ipending;
    uint64_t t0_ns;
    avr_irq_t *uart_in;
    int slave;
    double host_baud;         /* pty speed when the pending bytes were read */
    avr_cycle_count_t next_feed;   /* a byte takes 10 bit times on the host's line */
    int last_level;
} harness_t;

static uint64_t mono_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000000ull + (uint64_t)ts.tv_nsec;
}

static void on_uart_out(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    harness_t *h = param;
    uint8_t b = (uint8_t)value;
    ssize_t n;
    /* record first (line-buffered): a host that read the byte can always find its record */
    if (h->log_uart) fprintf(h->out, "T %llu %02x\n", (unsigned long long)h->avr->cycle, b);
    do {
        n = write(h->master, &b, 1);
    } while (n < 0 && errno == EINTR);
    /* EAGAIN: nobody reads the pty and its buffer is full; the byte is lost like on a dead USB link */
}

static void on_xon(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq; (void)value;
    ((harness_t *)param)->xon = 1;
}

static void on_xoff(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq; (void)value;
    ((harness_t *)param)->xon = 0;
}

static void on_d9(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    harness_t *h = param;
    int level = value ? 1 : 0;
    if (level == h->last_level) return;
    h->last_level = level;
    fprintf(h->out, "E %llu %d %llu\n", (unsigned long long)h->avr->cycle, level,
            (unsigned long long)mono_ns());
}

static double pty_baud(int fd) {
    struct termios t;
    if (tcgetattr(fd, &t) != 0) return 0;
    switch (cfgetispeed(&t)) {
    case B9600: return 9600;
    case B19200: return 19200;
    case B38400: return 38400;
    case B57600: return 57600;
    case B115200: return 115200;
    case B230400: return 230400;
    default: return 0;
    }
}

static double mcu_baud(avr_t *avr) {      /* ATmega328P: UCSR0A 0xC0 (U2X0 = bit 1), UBRR0L 0xC4, UBRR0H 0xC5 */
    unsigned ubrr = avr->data[0xC4] | ((avr->data[0xC5] & 0x0F) << 8);
    int u2x = (avr->data[0xC0] >> 1) & 1;
    return (double)F_CPU_HZ / ((u2x ? 8.0 : 16.0) * (ubrr + 1));
}

/* Every POLL_US of emulated time: move pty bytes into the UART, throttle if asked. */
static avr_cycle_count_t poll_timer(avr_t *avr, avr_cycle_count_t when, void *param) {
    harness_t *h = param;
    if (h->ipending == h->npending) {
        ssize_t n = read(h->master, h->pending, sizeof h->pending);
        h->ipending = 0;
        h->npending = n > 0 ? (size_t)n : 0;
        if (n > 0) h->host_baud = pty_baud(h->slave);
    }
    /* one byte per poll at most ~ 11.5 bytes/ms: a little above 115200 baud */
    if (h->xon && h->ipending < h->npending && avr->cycle >= h->next_feed) {
        if (h->host_baud > 0) h->next_feed = avr->cycle + (avr_cycle_count_t)(10.0 * F_CPU_HZ / h->host_baud);
        uint8_t b = h->pending[h->ipending++];
        double mcu = mcu_baud(avr);
        if (h->host_baud > 0 && mcu > 0 && (h->host_baud / mcu > 1.05 || mcu / h->host_baud > 1.05))
            b = 0x00;         /* wrong baud rate: the UART samples garbage */
        if (h->log_uart) fprintf(h->out, "R %llu %02x\n", (unsigned long long)avr->cycle, b);
        avr_raise_irq(h->uart_in, b);
    }
    if (h->throttle) {
        uint64_t emu_ns = (uint64_t)(avr->cycle * (1000000000.0 / F_CPU_HZ) / h->speed);
        uint64_t wall_ns = mono_ns() - h->t0_ns;
        if (emu_ns > wall_ns) {
            struct timespec ts = {(time_t)((emu_ns - wall_ns) / 1000000000ull),
                                  (long)((emu_ns - wall_ns) % 1000000000ull)};
            nanosleep(&ts, NULL);
        }
    }
    return when + avr_usec_to_cycles(avr, POLL_US);
}

/* simavr's default sleep callback usleep()s for the emulated idle time; we pace
 * ourselves (-r) or run flat out, so idle time is skipped instead. */
static void no_sleep(avr_t *avr, avr_cycle_count_t how_long) {
    (void)avr; (void)how_long;
}

static void usage(void) {
    fprintf(stderr, "usage: harness [-r] [-s SPEED] [-o FILE] [-u] [-t SECONDS] firmware.elf\n");
    exit(2);
}

int main(int argc, char **argv) {
    harness_t h = {0};
    const char *outpath = NULL;
    double max_s = 0;
    int opt;
    h.speed = 1.0;
    while ((opt = getopt(argc, argv, "rs:o:ut:")) != -1) {
        switch (opt) {
        case 'r': h.throttle = 1; break;
        case 's': h.speed = atof(optarg); if (h.speed <= 0) usage(); break;
        case 'o': outpath = optarg; break;
        case 'u': h.log_uart = 1; break;
        case 't': max_s = atof(optarg); break;
        default: usage();
        }
    }
    if (optind != argc - 1) usage();
    prctl(PR_SET_PDEATHSIG, SIGTERM);   /* never outlive the test that started us */

    elf_firmware_t fw;
    memset(&fw, 0, sizeof fw);
    if (elf_read_firmware(argv[optind], &fw) != 0) {
        fprintf(stderr, "harness: cannot read firmware %s\n", argv[optind]);
        return 1;
    }
    h.avr = avr_make_mcu_by_name("atmega328p");
    if (!h.avr) {
        fprintf(stderr, "harness: simavr has no atmega328p\n");
        return 1;
    }
    avr_init(h.avr);
    if (!fw.frequency) fw.frequency = F_CPU_HZ;
    avr_load_firmware(h.avr, &fw);
    h.avr->frequency = F_CPU_HZ;
    h.avr->sleep = no_sleep;

    h.out = stdout;
    setvbuf(stdout, NULL, _IOLBF, 0);
    if (outpath) {
        h.out = fopen(outpath, "w");
        if (!h.out) {
            perror("harness: output file");
            return 1;
        }
        setvbuf(h.out, NULL, _IOLBF, 0);
    }

    int slave;
    char name[256];
    if (openpty(&h.master, &slave, name, NULL, NULL) != 0) {
        perror("harness: openpty");
        return 1;
    }
    h.slave = slave;
    struct termios tio;
    tcgetattr(slave, &tio);
    cfmakeraw(&tio);
    cfsetspeed(&tio, B115200);
    tcsetattr(slave, TCSANOW, &tio);
    fcntl(h.master, F_SETFL, fcntl(h.master, F_GETFL) | O_NONBLOCK);
    /* the slave fd stays open: closing it would hang up the master when the host closes */

    uint32_t flags = 0;
    avr_ioctl(h.avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
    flags &= ~(AVR_UART_FLAG_POLL_SLEEP | AVR_UART_FLAG_STDIO);
    avr_ioctl(h.avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);

    h.uart_in = avr_io_getirq(h.avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    avr_irq_register_notify(avr_io_getirq(h.avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), on_uart_out, &h);
    avr_irq_register_notify(avr_io_getirq(h.avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON), on_xon, &h);
    avr_irq_register_notify(avr_io_getirq(h.avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF), on_xoff, &h);
    avr_irq_register_notify(avr_io_getirq(h.avr, AVR_IOCTL_IOPORT_GETIRQ('B'), 1), on_d9, &h);

    printf("PTY %s\n", name);
    if (h.out != stdout) fflush(stdout);

    h.t0_ns = mono_ns();
    avr_cycle_timer_register_usec(h.avr, POLL_US, poll_timer, &h);
    avr_cycle_count_t max_cycles = (avr_cycle_count_t)(max_s * F_CPU_HZ);
    for (;;) {
        int state = avr_run(h.avr);
        if (state == cpu_Done || state == cpu_Crashed) {
            fprintf(stderr, "harness: MCU %s at cycle %llu\n", state == cpu_Done ? "stopped" : "crashed",
                    (unsigned long long)h.avr->cycle);
            return state == cpu_Done ? 0 : 1;
        }
        if (max_cycles && h.avr->cycle >= max_cycles) break;
    }
    fprintf(h.out, "END %llu\n", (unsigned long long)h.avr->cycle);
    if (h.out != stdout) fclose(h.out);
    close(slave);
    return 0;
}
