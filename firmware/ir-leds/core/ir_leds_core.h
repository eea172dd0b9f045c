/*
 * ir_leds_core: the IR LED board's protocol core, in plain C99.
 *
 * What: the frame parser, the command handling, the bar levels and the
 * watchdog of the IR LED board (protocol: docs/ir-leds-protocol.md).
 * Why plain C99 with time passed in: the same file runs on the ATmega328P
 * (avr/main.c feeds it UART bytes and a millisecond tick and copies the levels
 * to the PWM) and on the host inside the emulator (crates/ir-leds-emulator),
 * so the tests exercise the firmware's real logic.
 *
 * No malloc, no stdio, no hardware headers. The caller owns the struct.
 */
#ifndef IR_LEDS_CORE_H
#define IR_LEDS_CORE_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Protocol version reported by HELLO. */
#define IRL_PROTOCOL_VERSION 1u
/* Firmware version reported by HELLO. */
#define IRL_FW_MAJOR 1u
#define IRL_FW_MINOR 0u

/* Framing. */
#define IRL_START 0xA5u
#define IRL_MIN_LEN 2u  /* SEQ + CMD */
#define IRL_MAX_LEN 32u /* payload bytes */
#define IRL_MAX_FRAME (IRL_MAX_LEN + 3u) /* START LEN payload CRC */

/* The most bars a board may drive (a GET ack carries one byte per bar). */
#define IRL_MAX_BARS 16u
/* Default watchdog: all bars off after this long without a valid frame. */
#define IRL_WATCHDOG_MS 1000u
/* A partial frame older than this (no byte for this long) is dropped. */
#define IRL_GAP_MS 20u

/* Requests. An ack carries the request's CMD | IRL_ACK and its SEQ. */
#define IRL_HELLO 0x01u
#define IRL_SET 0x02u
#define IRL_ALL 0x03u
#define IRL_GET 0x04u
#define IRL_PING 0x05u
#define IRL_ACK 0x80u
#define IRL_NAK 0x7Fu

/* NAK codes (first argument of a NAK; the second is the request's CMD). */
#define IRL_NAK_UNKNOWN_CMD 1u
#define IRL_NAK_BAD_BAR 2u
#define IRL_NAK_BAD_LEN 3u

/* The board's state. Fields may be read (levels for the PWM); change them
 * only through the functions below, except `version` (see irl_init). */
struct irl {
    uint8_t bars;                 /* bars driven, 1..=IRL_MAX_BARS */
    uint8_t version;              /* protocol version HELLO reports */
    uint16_t watchdog_ms;         /* watchdog period */
    uint8_t levels[IRL_MAX_BARS]; /* 0 off .. 255 full, one per bar */
    uint8_t rx[IRL_MAX_FRAME];    /* bytes of the frame being received */
    uint8_t rx_n;                 /* how many */
    uint32_t last_byte_ms;        /* when the last byte arrived */
    uint32_t last_valid_ms;       /* when the last valid frame arrived */
    uint16_t watchdog_trips;      /* how often the watchdog turned the bars off */
    uint16_t bad_frames;          /* frames dropped (bad length or CRC) */
};

/* CRC-8, polynomial 0x07, init 0x00, no reflection, no final xor. */
uint8_t irl_crc8(const uint8_t *data, size_t n);

/* Reset the state: `bars` bars (clamped to 1..=IRL_MAX_BARS), all off, the
 * watchdog period `watchdog_ms` (0 means IRL_WATCHDOG_MS), and `version` set
 * to IRL_PROTOCOL_VERSION (the emulator may overwrite it to test a host's
 * version check). `now_ms` starts the watchdog period. */
void irl_init(struct irl *s, uint8_t bars, uint16_t watchdog_ms, uint32_t now_ms);

/* Feed one received byte. When it completes a valid request, the reply frame
 * is written to `reply` (at most `cap` bytes; IRL_MAX_FRAME always suffices)
 * and its length returned; otherwise 0 (nothing to send). */
size_t irl_rx(struct irl *s, uint8_t byte, uint32_t now_ms, uint8_t *reply, size_t cap);

/* Run the watchdog: call it often (every millisecond or so). Returns 1 when
 * it has just turned the bars off, else 0. */
int irl_tick(struct irl *s, uint32_t now_ms);

/* Bar `bar`'s level (0 for a bar out of range). */
uint8_t irl_level(const struct irl *s, uint8_t bar);

/* sizeof(struct irl), for callers that hold the struct as opaque storage. */
size_t irl_sizeof(void);

/* Overwrite the protocol version HELLO reports (emulator fault control). */
void irl_set_version(struct irl *s, uint8_t version);

#ifdef __cplusplus
}
#endif

#endif /* IR_LEDS_CORE_H */
