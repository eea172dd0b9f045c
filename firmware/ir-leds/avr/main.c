/*
 * main.c: the IR LED board firmware for the ATmega328P at 16 MHz (Arduino
 * Uno / Nano).
 *
 * What: UART 115200 8N1 (U2X) into an interrupt-fed ring buffer, a
 * millisecond tick from Timer1, the protocol core (core/ir_leds_core.c) fed
 * byte by byte, and its bar levels applied to four hardware PWM outputs:
 *
 *   bar 0: OC0A = PD6 (Arduino D6)     bar 1: OC0B = PD5 (D5)
 *   bar 2: OC2A = PB3 (Arduino D11)    bar 3: OC2B = PD3 (D3)
 *
 * Why these pins: Timer0 and Timer2 are both 8-bit and run the same fast PWM
 * at 16 MHz / 64 / 256 = 977 Hz, so the four bars share one PWM setup; Timer1
 * (16-bit) is left free for the exact 1 ms tick. Level 0 disconnects the pin
 * from the timer and drives it low (fast PWM would still emit a one-tick
 * spike at OCR = 0), level 255 drives it high (fully on).
 *
 * The AVR's own watchdog (250 ms) resets the MCU if the main loop hangs; on
 * reset every pin is an input and the gate pull-downs turn the bars off.
 */
#include <stdint.h>

#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/wdt.h>
#include <util/atomic.h>

#include "../core/ir_leds_core.h"

#define BAUD 115200UL
#define BARS 4u
#define RX_SIZE 64u /* power of two */

static volatile uint8_t rx_buf[RX_SIZE];
static volatile uint8_t rx_head; /* written by the ISR */
static volatile uint8_t rx_tail; /* written by the main loop */
static volatile uint32_t ms_now;

static struct irl board;

/* Keep the reset cause from re-enabling the watchdog before main runs. */
void wdt_off_early(void) __attribute__((naked, used, section(".init3")));
void wdt_off_early(void)
{
    MCUSR = 0;
    wdt_disable();
}

ISR(USART_RX_vect)
{
    uint8_t byte = UDR0;
    uint8_t next = (uint8_t)((rx_head + 1u) & (RX_SIZE - 1u));
    if (next != rx_tail) { /* full: drop the byte (the host retries) */
        rx_buf[rx_head] = byte;
        rx_head = next;
    }
}

ISR(TIMER1_COMPA_vect)
{
    ms_now++;
}

static uint32_t millis(void)
{
    uint32_t t;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE)
    {
        t = ms_now;
    }
    return t;
}

static void uart_init(void)
{
    UCSR0A = (uint8_t)(1u << U2X0);
    /* U2X: UBRR = F_CPU / (8 * BAUD) - 1, rounded: 16 (117647 baud, +2.1%). */
    UBRR0 = (uint16_t)((F_CPU + 4UL * BAUD) / (8UL * BAUD) - 1UL);
    UCSR0B = (uint8_t)((1u << RXEN0) | (1u << TXEN0) | (1u << RXCIE0));
    UCSR0C = (uint8_t)((1u << UCSZ01) | (1u << UCSZ00)); /* 8N1 */
}

static void uart_send(const uint8_t *data, uint8_t n)
{
    uint8_t i;
    for (i = 0; i < n; i++) {
        while (!(UCSR0A & (1u << UDRE0))) {
        }
        UDR0 = data[i];
    }
}

static void timers_init(void)
{
    /* Outputs low before the timers connect to them. */
    PORTD &= (uint8_t)~((1u << PD6) | (1u << PD5) | (1u << PD3));
    PORTB &= (uint8_t)~(1u << PB3);
    DDRD |= (uint8_t)((1u << PD6) | (1u << PD5) | (1u << PD3));
    DDRB |= (uint8_t)(1u << PB3);

    /* Timer0 and Timer2: fast PWM (mode 3), clock / 64, outputs disconnected
     * until a level is set. */
    TCCR0A = (uint8_t)((1u << WGM01) | (1u << WGM00));
    TCCR0B = (uint8_t)((1u << CS01) | (1u << CS00));
    TCCR2A = (uint8_t)((1u << WGM21) | (1u << WGM20));
    TCCR2B = (uint8_t)(1u << CS22); /* Timer2's clock / 64 */
    OCR0A = 0;
    OCR0B = 0;
    OCR2A = 0;
    OCR2B = 0;

    /* Timer1: CTC (mode 4), clock / 64, 250 counts = 1 ms. */
    TCCR1A = 0;
    TCCR1B = (uint8_t)((1u << WGM12) | (1u << CS11) | (1u << CS10));
    OCR1A = 249;
    TIMSK1 = (uint8_t)(1u << OCIE1A);
}

/* Apply one bar's level: PWM for 1..=254, a steady pin for 0 and 255. */
static void apply(uint8_t bar, uint8_t level)
{
    volatile uint8_t *tccr;
    volatile uint8_t *ocr;
    volatile uint8_t *port;
    uint8_t com;
    uint8_t pin;

    switch (bar) {
    case 0:
        tccr = &TCCR0A; ocr = &OCR0A; com = (uint8_t)(1u << COM0A1); port = &PORTD; pin = PD6;
        break;
    case 1:
        tccr = &TCCR0A; ocr = &OCR0B; com = (uint8_t)(1u << COM0B1); port = &PORTD; pin = PD5;
        break;
    case 2:
        tccr = &TCCR2A; ocr = &OCR2A; com = (uint8_t)(1u << COM2A1); port = &PORTB; pin = PB3;
        break;
    default:
        tccr = &TCCR2A; ocr = &OCR2B; com = (uint8_t)(1u << COM2B1); port = &PORTD; pin = PD3;
        break;
    }
    if (level == 0u || level == 255u) {
        *tccr &= (uint8_t)~com;
        if (level) {
            *port |= (uint8_t)(1u << pin);
        } else {
            *port &= (uint8_t)~(1u << pin);
        }
    } else {
        *ocr = level;
        *tccr |= com;
    }
}

int main(void)
{
    uint8_t reply[IRL_MAX_FRAME];
    uint8_t shown[BARS];
    uint8_t i;

    timers_init();
    uart_init();
    irl_init(&board, BARS, IRL_WATCHDOG_MS, 0);
    for (i = 0; i < BARS; i++) {
        shown[i] = 0;
        apply(i, 0);
    }
    wdt_enable(WDTO_250MS);
    sei();

    for (;;) {
        uint32_t now = millis();
        wdt_reset();
        while (rx_tail != rx_head) {
            uint8_t byte = rx_buf[rx_tail];
            size_t n;
            rx_tail = (uint8_t)((rx_tail + 1u) & (RX_SIZE - 1u));
            n = irl_rx(&board, byte, now, reply, sizeof reply);
            if (n > 0u) {
                uart_send(reply, (uint8_t)n);
            }
        }
        irl_tick(&board, now);
        for (i = 0; i < BARS; i++) {
            if (board.levels[i] != shown[i]) {
                shown[i] = board.levels[i];
                apply(i, shown[i]);
            }
        }
    }
}
