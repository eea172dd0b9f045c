/*
 * ir_leds_core.c: see ir_leds_core.h and docs/ir-leds-protocol.md.
 */
#include "ir_leds_core.h"

uint8_t irl_crc8(const uint8_t *data, size_t n)
{
    uint8_t crc = 0;
    size_t i;
    for (i = 0; i < n; i++) {
        uint8_t b;
        crc ^= data[i];
        for (b = 0; b < 8; b++) {
            crc = (uint8_t)((crc & 0x80u) ? ((unsigned)(crc << 1) ^ 0x07u) : (unsigned)(crc << 1));
        }
    }
    return crc;
}

void irl_init(struct irl *s, uint8_t bars, uint16_t watchdog_ms, uint32_t now_ms)
{
    uint8_t i;
    if (bars < 1u) {
        bars = 1u;
    }
    if (bars > IRL_MAX_BARS) {
        bars = IRL_MAX_BARS;
    }
    s->bars = bars;
    s->version = IRL_PROTOCOL_VERSION;
    s->watchdog_ms = watchdog_ms ? watchdog_ms : (uint16_t)IRL_WATCHDOG_MS;
    for (i = 0; i < IRL_MAX_BARS; i++) {
        s->levels[i] = 0;
    }
    s->rx_n = 0;
    s->last_byte_ms = now_ms;
    s->last_valid_ms = now_ms;
    s->watchdog_trips = 0;
    s->bad_frames = 0;
}

size_t irl_sizeof(void)
{
    return sizeof(struct irl);
}

void irl_set_version(struct irl *s, uint8_t version)
{
    s->version = version;
}

uint8_t irl_level(const struct irl *s, uint8_t bar)
{
    return bar < s->bars ? s->levels[bar] : 0u;
}

/* Frame `payload` (n bytes, 2..=IRL_MAX_LEN) into `out`; returns its length
 * or 0 when `cap` is too small. */
static size_t frame(const uint8_t *payload, uint8_t n, uint8_t *out, size_t cap)
{
    uint8_t i;
    if (cap < (size_t)n + 3u) {
        return 0;
    }
    out[0] = IRL_START;
    out[1] = n;
    for (i = 0; i < n; i++) {
        out[2u + i] = payload[i];
    }
    out[2u + n] = irl_crc8(&out[1], (size_t)n + 1u);
    return (size_t)n + 3u;
}

static uint8_t nak(uint8_t *out, uint8_t code, uint8_t cmd)
{
    out[1] = IRL_NAK;
    out[2] = code;
    out[3] = cmd;
    return 4;
}

/* Execute the request `p` (n payload bytes, CRC already checked) and frame
 * the reply. Every command is idempotent, so a retransmitted request is
 * simply executed again (see the protocol doc, "Retransmission"). */
static size_t handle(struct irl *s, const uint8_t *p, uint8_t n, uint8_t *reply, size_t cap)
{
    uint8_t out[IRL_MAX_LEN];
    uint8_t cmd = p[1];
    const uint8_t *args = &p[2];
    uint8_t nargs = (uint8_t)(n - 2u);
    uint8_t len = 2;
    uint8_t i;

    out[0] = p[0];
    out[1] = (uint8_t)(cmd | IRL_ACK);
    switch (cmd) {
    case IRL_HELLO:
        if (nargs != 0u) {
            len = nak(out, IRL_NAK_BAD_LEN, cmd);
            break;
        }
        out[2] = s->version;
        out[3] = IRL_FW_MAJOR;
        out[4] = IRL_FW_MINOR;
        out[5] = s->bars;
        out[6] = (uint8_t)(s->watchdog_ms & 0xFFu);
        out[7] = (uint8_t)(s->watchdog_ms >> 8);
        len = 8;
        break;
    case IRL_SET:
        if (nargs != 2u) {
            len = nak(out, IRL_NAK_BAD_LEN, cmd);
            break;
        }
        if (args[0] >= s->bars) {
            len = nak(out, IRL_NAK_BAD_BAR, cmd);
            break;
        }
        s->levels[args[0]] = args[1];
        out[2] = args[0];
        out[3] = args[1];
        len = 4;
        break;
    case IRL_ALL:
        if (nargs != 1u) {
            len = nak(out, IRL_NAK_BAD_LEN, cmd);
            break;
        }
        for (i = 0; i < s->bars; i++) {
            s->levels[i] = args[0];
        }
        out[2] = args[0];
        len = 3;
        break;
    case IRL_GET:
        if (nargs != 0u) {
            len = nak(out, IRL_NAK_BAD_LEN, cmd);
            break;
        }
        for (i = 0; i < s->bars; i++) {
            out[2u + i] = s->levels[i];
        }
        len = (uint8_t)(2u + s->bars);
        break;
    case IRL_PING:
        if (nargs != 0u) {
            len = nak(out, IRL_NAK_BAD_LEN, cmd);
        }
        break;
    default:
        len = nak(out, IRL_NAK_UNKNOWN_CMD, cmd);
        break;
    }
    return frame(out, len, reply, cap);
}

/* Drop the first `k` buffered bytes. */
static void consume(struct irl *s, uint8_t k)
{
    uint8_t i;
    if (k >= s->rx_n) {
        s->rx_n = 0;
        return;
    }
    for (i = k; i < s->rx_n; i++) {
        s->rx[i - k] = s->rx[i];
    }
    s->rx_n = (uint8_t)(s->rx_n - k);
}

size_t irl_rx(struct irl *s, uint8_t byte, uint32_t now_ms, uint8_t *reply, size_t cap)
{
    if (s->rx_n > 0u && (uint32_t)(now_ms - s->last_byte_ms) > IRL_GAP_MS) {
        s->rx_n = 0; /* a stale partial frame: the sender gave up on it */
    }
    s->last_byte_ms = now_ms;
    if (s->rx_n == 0u && byte != IRL_START) {
        return 0; /* hunting for a start byte */
    }
    s->rx[s->rx_n++] = byte;

    for (;;) {
        uint8_t len;
        if (s->rx_n == 0u) {
            return 0;
        }
        if (s->rx[0] != IRL_START) {
            consume(s, 1); /* resume hunting */
            continue;
        }
        if (s->rx_n < 2u) {
            return 0;
        }
        len = s->rx[1];
        if (len < IRL_MIN_LEN || len > IRL_MAX_LEN) {
            s->bad_frames++;
            consume(s, 1); /* not a start after all: hunt from the next byte */
            continue;
        }
        if (s->rx_n < (uint8_t)(len + 3u)) {
            return 0; /* more to come */
        }
        if (irl_crc8(&s->rx[1], (size_t)len + 1u) != s->rx[len + 2u]) {
            s->bad_frames++;
            consume(s, 1);
            continue;
        }
        {
            size_t n;
            s->last_valid_ms = now_ms; /* any valid frame feeds the watchdog */
            n = handle(s, &s->rx[2], len, reply, cap);
            consume(s, (uint8_t)(len + 3u));
            return n;
        }
    }
}

int irl_tick(struct irl *s, uint32_t now_ms)
{
    uint8_t i;
    uint8_t lit = 0;
    if ((uint32_t)(now_ms - s->last_valid_ms) < s->watchdog_ms) {
        return 0;
    }
    for (i = 0; i < s->bars; i++) {
        lit |= s->levels[i];
        s->levels[i] = 0;
    }
    if (lit) {
        s->watchdog_trips++;
        return 1;
    }
    return 0;
}
