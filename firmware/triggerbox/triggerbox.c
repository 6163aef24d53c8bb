/*
 * labrig triggerbox firmware for the Arduino Uno (ATmega328P, 16 MHz).
 *
 * Why: every camera frame of a labrig trial is taken on a pulse from this box.
 * It speaks the Straw Lab triggerbox protocol 14 byte for byte, so the Straw
 * Lab host tools work with it unchanged, and adds (as new command letters a
 * protocol-14 host never sends):
 *   I?                      -> 'I' packet: value = LABRIG_EXTENSION,
 *                              count = ICR1, tcnt = prescaler (8 or 64)
 *   X= n0 n1 n2 n3 key      -> stop the timer when the pulse count reaches
 *                              n (u32 LE, 0 = no limit); 'X' packet, value = key
 * and defines the first pulse by construction: S0 forces D9 low; a fresh
 * start (after boot or S0: count 0, TCNT1 0) forces D9 high (FOC1A) as the
 * timer starts from BOTTOM, so the first compare match ends a real pulse on
 * silicon too (the Straw Lab firmware's first match ends a pulse that never
 * rose). Electrical pulse k (0-based) is high while the count reads k; its
 * falling edge makes the count k + 1. simavr drives D9 high at start by
 * itself, so silicon and emulator agree.
 *
 * Pins: D9 = OC1A trigger (active high, 1001 ticks wide), D10 = OC1B (same),
 * D2 = LED (high when stopped), D7 = MCP4822 chip select, D11/D13 = SPI.
 * The wire protocol is documented in labrig/triggerbox/protocol.py and
 * firmware/triggerbox/README.md; a test checks the constants below agree.
 */
#include <avr/eeprom.h>
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <stdint.h>
#include <util/atomic.h>

#define PROTOCOL_VERSION 14
#define LABRIG_EXTENSION 1
#define PACKET_PAYLOAD 7
#define TRIGGER_OCR1A 1000
#define BOOT_ICR1 10000
#define TCCR1A_PWM 0xAA        /* COM1A1 | COM1B1 | WGM11 */
#define TCCR1B_STOPPED 0x18    /* WGM13 | WGM12, no clock */
#define TCCR1B_DIV8 0x1A
#define TCCR1B_DIV64 0x1B
#define KEY_DIV8 '1'
#define KEY_DIV64 '2'
#define CMD_TIMEOUT_MS 50
#define NAME_LEN 8
#define RX_SIZE 64             /* power of two */
#define UBRR_115200 16         /* U2X: 117647 baud (-2.1%, as the Arduino bootloader) */
#define UBRR_9600 207          /* U2X: 9615 baud (+0.2%) */
#ifndef NAME_WINDOW_MS
#define NAME_WINDOW_MS 5000    /* arduino-udev name handshake at 9600 baud after reset */
#endif

static volatile uint32_t pulse_count;
static volatile uint32_t stop_at;          /* 0 = no limit */
static volatile uint8_t running;
static uint8_t tccr1b_run = TCCR1B_DIV64;  /* prescaler used at the next S1 */
static volatile uint16_t millis;
static volatile uint8_t rx_buf[RX_SIZE];
static volatile uint8_t rx_head, rx_tail;
static volatile uint8_t rx_framing_error;
static uint8_t tx_sent;
static uint8_t name_eeprom[NAME_LEN] EEMEM = {'l', 'a', 'b', 'r', 'i', 'g', 0, 0};

/* ---- UART0, 115200 8N1 (U2X, UBRR = 16: the Arduino bootloader's setting) ---- */
static void uart_init(uint8_t ubrr) {
    UCSR0A = _BV(U2X0);
    UBRR0 = ubrr;
    UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);
    UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
}

static void tx_drain(void) {          /* wait until the last byte has left the shift register */
    if (!(UCSR0B & _BV(TXEN0))) return;
    while (!(UCSR0A & _BV(UDRE0))) {}
    if (tx_sent) while (!(UCSR0A & _BV(TXC0))) {}
}

ISR(USART_RX_vect) {
    if (UCSR0A & _BV(FE0)) rx_framing_error = 1;   /* e.g. 115200-baud bytes in the 9600 window */
    uint8_t b = UDR0;
    uint8_t next = (rx_head + 1) & (RX_SIZE - 1);
    if (next != rx_tail) {     /* on overflow the byte is lost; the host resynchronises */
        rx_buf[rx_head] = b;
        rx_head = next;
    }
}

static uint8_t rx_available(void) { return (uint8_t)(rx_head - rx_tail) & (RX_SIZE - 1); }

static uint8_t rx_peek(uint8_t i) { return rx_buf[(rx_tail + i) & (RX_SIZE - 1)]; }

static void rx_drop(uint8_t n) { rx_tail = (rx_tail + n) & (RX_SIZE - 1); }

static void tx(uint8_t b) {
    while (!(UCSR0A & _BV(UDRE0))) {}
    UCSR0A = _BV(U2X0) | _BV(TXC0);    /* writing 1 clears TXC0 (FE0/DOR0/UPE0 must be written 0) */
    UDR0 = b;
    tx_sent = 1;
}

/* ---- Timer0: 1 kHz millisecond tick for command timeouts ---- */
static void millis_init(void) {
    TCCR0A = _BV(WGM01);             /* CTC */
    OCR0A = 249;                     /* 16 MHz / 64 / 250 = 1 kHz */
    TIMSK0 = _BV(OCIE0A);
    TCCR0B = _BV(CS01) | _BV(CS00);
}

ISR(TIMER0_COMPA_vect) { millis++; }

static uint16_t now_ms(void) {
    uint16_t m;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { m = millis; }
    return m;
}

/* ---- Timer1: the trigger ---- */
ISR(TIMER1_COMPA_vect) {               /* the falling edge of a pulse */
    pulse_count++;
    if (stop_at && pulse_count >= stop_at) {    /* exactly-N: stop while D9 is low */
        TCCR1B = TCCR1B_STOPPED;
        stop_at = 0;
        running = 0;
        PORTD |= _BV(PD2);
    }
}

/* Force OC1A/OC1B high or low while stopped: normal mode, "set"/"clear on
 * match", force compare (FOC1x works only outside PWM modes), back to mode 14. */
static void force_outputs(uint8_t high) {
    TCCR1B = TCCR1B_STOPPED & ~(_BV(WGM13) | _BV(WGM12));
    if (!high) {       /* also drive the pins low as plain outputs (simavr has no FOC1x) */
        TCCR1A = 0;
        PORTB &= ~(_BV(PB1) | _BV(PB2));
    }
    TCCR1A = high ? (_BV(COM1A1) | _BV(COM1A0) | _BV(COM1B1) | _BV(COM1B0)) : (_BV(COM1A1) | _BV(COM1B1));
    TCCR1C = _BV(FOC1A) | _BV(FOC1B);
    TCCR1A = TCCR1A_PWM;
    TCCR1B = TCCR1B_STOPPED;
}

static void timer_stop(void) {
    TCCR1B = TCCR1B_STOPPED;
    running = 0;
    PORTD |= _BV(PD2);
}

static void timer_start(void) {
    if (running) {             /* as v14: S1 applies the latest T= (its prescaler) while running too */
        TCCR1B = tccr1b_run;
        return;
    }
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
        if (pulse_count == 0 && TCNT1 == 0) {
            force_outputs(1);  /* fresh start: D9 rises now, pulse 0 is the period starting here */
        }
        running = 1;
        TCCR1B = tccr1b_run;
    }
    PORTD &= ~_BV(PD2);
}

static void timer_reset(void) {       /* S0: stop, TCNT1 = 0, count = 0, D9 low */
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
        timer_stop();
        force_outputs(0);
        TCNT1 = 0;
        TIFR1 = _BV(OCF1A);
        pulse_count = 0;
    }
}

static void timer_init(void) {
    DDRB |= _BV(PB1) | _BV(PB2);      /* D9 = OC1A, D10 = OC1B (also SPI SS: must be output) */
    OCR1A = TRIGGER_OCR1A;
    OCR1B = TRIGGER_OCR1A;
    ICR1 = BOOT_ICR1;
    TIMSK1 = _BV(OCIE1A);
    timer_reset();
    tccr1b_run = TCCR1B_DIV64;
    timer_start();                     /* boots running at /64, ICR1 = 10000 (25 Hz) */
}

/* ---- replies ---- */
static void send_raw_packet(uint8_t header, uint8_t value, uint32_t count, uint16_t tcnt) {
    uint8_t p[PACKET_PAYLOAD] = {value, (uint8_t)count, (uint8_t)(count >> 8), (uint8_t)(count >> 16),
                                 (uint8_t)(count >> 24), (uint8_t)tcnt, (uint8_t)(tcnt >> 8)};
    uint8_t sum = 0;
    tx(header);
    tx(PACKET_PAYLOAD);
    for (uint8_t i = 0; i < PACKET_PAYLOAD; i++) {
        tx(p[i]);
        sum += p[i];
    }
    tx(sum);
}

static void send_packet(uint8_t header, uint8_t value) {
    uint32_t count;
    uint16_t tcnt;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {   /* latch count and TCNT1 together */
        tcnt = TCNT1;
        count = pulse_count;
        /* a compare match that fired inside this block has not been counted yet */
        if ((TIFR1 & _BV(OCF1A)) && tcnt > TRIGGER_OCR1A) count++;
    }
    send_raw_packet(header, value, count, tcnt);
}

static uint8_t crc8_maxim(const uint8_t *d, uint8_t n) {
    uint8_t crc = 0;
    while (n--) {
        crc ^= *d++;
        for (uint8_t i = 0; i < 8; i++) crc = (crc & 1) ? (crc >> 1) ^ 0x8C : crc >> 1;
    }
    return crc;
}

static const char HEX[] = "0123456789ABCDEF";

/* CRC as upper-case hex without a leading zero (Arduino print(crc, HEX)):
 * protocol-14 hosts compare the text with format!("{:X}") */
static void send_name_crc(uint8_t crc) {
    if (crc >> 4) tx(HEX[crc >> 4]);
    tx(HEX[crc & 15]);
}

static void send_name(void) {
    uint8_t name[NAME_LEN];
    eeprom_read_block(name, name_eeprom, NAME_LEN);
    for (uint8_t i = 0; i < NAME_LEN; i++) tx(name[i]);
    send_name_crc(crc8_maxim(name, NAME_LEN));
}

static int8_t hexval(uint8_t c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    return -1;
}

/* ---- MCP4822 DAC on SPI, CS on D7 ---- */
static void dac_init(void) {
    DDRB |= _BV(PB2) | _BV(PB3) | _BV(PB5);   /* SS (= D10/OC1B) output first, or MSTR may drop; MOSI, SCK */
    DDRD |= _BV(PD7);
    PORTD |= _BV(PD7);
    SPCR = _BV(SPE) | _BV(MSTR);       /* mode 0, f/4 */
}

static void dac_write(uint8_t channel, uint16_t value) {
    uint16_t word = ((uint16_t)channel << 15) | 0x1000 | (value & 0x0FFF);   /* gain 2x, active */
    PORTD &= ~_BV(PD7);
    SPDR = word >> 8;
    while (!(SPSR & _BV(SPIF))) {}
    SPDR = word & 0xFF;
    while (!(SPSR & _BV(SPIF))) {}
    PORTD |= _BV(PD7);
}

/* ---- command parser ---- */
/* Bytes a command needs in total, 0 when (cmd, value) is not a command. */
static uint8_t needed(uint8_t c, uint8_t v) {
    switch (c) {
    case 'V': case 'P': return 2;
    case 'S': return (v == '0' || v == '1' || v == '2') ? 2 : 0;
    case 'N': return v == '?' ? 2 : (v == '=' ? 12 : 0);
    case 'T': return v == '=' ? 5 : 0;
    case 'O': return v == '=' ? 7 : 0;
    case 'X': return v == '=' ? 7 : 0;
    case 'I': return v == '?' ? 2 : 0;
    default: return 0;
    }
}

static void execute(uint8_t *c) {
    switch (c[0]) {
    case 'V': send_packet('V', PROTOCOL_VERSION); break;
    case 'P': send_packet('P', c[1]); break;
    case 'S':
        if (c[1] == '0') timer_reset();
        else if (c[1] == '1') timer_start();
        else timer_stop();
        break;
    case 'T': {        /* ICR1 at once; prescaler at the next S1 */
        uint16_t top = ((uint16_t)c[3] << 8) | c[2];
        ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
            ICR1 = top;
            /* a counter already past the new TOP would run on to 0xFFFF (one period of up
             * to 262 ms): wrap at the next tick instead */
            if (TCNT1 > top) TCNT1 = top;
        }
        if (c[4] == KEY_DIV8) tccr1b_run = TCCR1B_DIV8;
        else if (c[4] == KEY_DIV64) tccr1b_run = TCCR1B_DIV64;
        break;
    }
    case 'O':
        dac_write(0, ((uint16_t)c[3] << 8) | c[2]);
        dac_write(1, ((uint16_t)c[5] << 8) | c[4]);
        send_packet('O', c[6]);
        break;
    case 'N':
        if (c[1] == '?') {
            send_name();
        } else {
            int8_t hi = hexval(c[10]), lo = hexval(c[11]);
            if (hi >= 0 && lo >= 0 && (uint8_t)((hi << 4) | lo) == crc8_maxim(c + 2, NAME_LEN))
                eeprom_update_block(c + 2, name_eeprom, NAME_LEN);
        }
        break;
    case 'I':
        send_raw_packet('I', LABRIG_EXTENSION, ICR1, tccr1b_run == TCCR1B_DIV8 ? 8 : 64);
        break;
    case 'X': {
        uint32_t n = (uint32_t)c[2] | ((uint32_t)c[3] << 8) | ((uint32_t)c[4] << 16) | ((uint32_t)c[5] << 24);
        ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
            stop_at = n;
            if (n && running && pulse_count >= n) {
                stop_at = 0;
                timer_stop();
            }
        }
        send_packet('X', c[6]);
        break;
    }
    }
}

int main(void) {
    DDRD |= _BV(PD2);
    PORTD |= _BV(PD2);
    dac_init();
    timer_init();
    millis_init();
    uart_init(UBRR_9600);
    sei();
    uint8_t cmd[12];
    uint16_t partial_since = 0;
    uint8_t partial = 0;
    uint8_t name_window = 1;
    for (;;) {
        uint8_t avail = rx_available();
        if (name_window) {
            /* arduino-udev: for 5 s after reset answer "N?" and store "N=" name crc
             * at 9600 baud. The first byte that is not part of "N?"/"N=" (or a framing
             * error: a 115200-baud host) ends the window early; bytes that were valid
             * stay queued as commands. */
            uint8_t end = rx_framing_error || now_ms() >= NAME_WINDOW_MS;
            if (!end && avail >= 1 && rx_peek(0) != 'N') end = 1;
            if (!end && avail >= 2 && rx_peek(1) != '?' && rx_peek(1) != '=') end = 1;
            if (!end && avail >= 2 && rx_peek(1) == '?') {
                rx_drop(2);
                send_name();
                continue;
            }
            if (!end && avail >= 12) {   /* N= name[8] crc[2]: stored like at 115200 */
                for (uint8_t i = 0; i < 12; i++) cmd[i] = rx_peek(i);
                rx_drop(12);
                execute(cmd);
                continue;
            }
            if (end) {
                tx_drain();
                UBRR0 = UBRR_115200;   /* only the divisor: toggling RXEN would lose queued bytes */
                if (rx_framing_error) rx_drop(rx_available());
                rx_framing_error = 0;
                name_window = 0;
            }
            continue;
        }
        if (avail < 2) {
            if (avail == 0) partial = 0;
            /* idle until the next interrupt (UART byte, 1 ms tick, timer): race-free idiom */
            set_sleep_mode(SLEEP_MODE_IDLE);
            cli();
            if (rx_available() < 2) {
                sleep_enable();
                sei();
                sleep_cpu();
                sleep_disable();
            }
            sei();
            continue;
        }
        uint8_t need = needed(rx_peek(0), rx_peek(1));
        if (need == 0) {           /* not a command: drop one byte and resynchronise */
            rx_drop(1);
            partial = 0;
            continue;
        }
        if (avail < need) {        /* wait for the rest, but not forever */
            if (!partial) {
                partial = 1;
                partial_since = now_ms();
            } else if ((uint16_t)(now_ms() - partial_since) > CMD_TIMEOUT_MS) {
                rx_drop(avail);
                partial = 0;
            }
            continue;
        }
        for (uint8_t i = 0; i < need; i++) cmd[i] = rx_peek(i);
        rx_drop(need);
        partial = 0;
        execute(cmd);
    }
}
