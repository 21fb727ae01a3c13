/*
 * In-memory board for the core's tests: a settable microsecond clock, RS-485 buses with
 * scripted Modbus slaves that answer with byte-accurate timing, a host link with a settable
 * amount of room, and CAN mailboxes. Implements board.h.
 */
#ifndef FAKE_BOARD_H
#define FAKE_BOARD_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "airexo_proto.h"
#include "protocol.h"

enum fb_behavior {
    FB_OK = 0,
    FB_SILENT,       /* never answers */
    FB_BAD_CRC,      /* last CRC byte flipped */
    FB_WRONG_ID,     /* answers with id + 1 (valid CRC) */
    FB_EXCEPTION,    /* fc | 0x80, exc_code */
    FB_BAD_FUNCTION, /* function 0x04 instead of 0x03 (valid CRC, same length) */
    FB_BAD_COUNT,    /* byte count one register too many, with the data (valid CRC) */
    FB_TRUNCATED,    /* only the first truncate_to bytes */
};

struct fb_slave {
    bool present;
    uint8_t behavior;   /* enum fb_behavior */
    uint8_t profile;    /* enum ax_profile: which register map it answers */
    uint32_t value;     /* AIREXO: 16-bit register 0x0041; BRT: 32-bit value at 0x0000 */
    uint32_t turnaround_us;
    uint8_t truncate_to;
    uint8_t exc_code;
    uint32_t requests;  /* well-formed requests addressed to it */
};

#define FB_RX_MAX 512u

struct fb_bus {
    bool exists; /* board_bus_open succeeds */
    bool open;
    uint32_t baud;
    bool driver;
    bool tx_stuck;          /* board_bus_tx_done never becomes true */
    uint8_t req[16];        /* request being written */
    size_t req_len;
    uint32_t tx_end;        /* time the last queued byte has left */
    uint8_t rx[FB_RX_MAX];  /* scheduled reply bytes ... */
    uint32_t rx_at[FB_RX_MAX]; /* ... and when each has fully arrived */
    size_t rx_head, rx_count;
    struct fb_slave slave[256];
    uint32_t requests;       /* every request written */
    uint32_t bad_requests;   /* wrong CRC or length */
    uint32_t write_without_driver;
    uint32_t driver_on_at_reply; /* reply byte became readable while our driver was on */
    uint32_t last_request_end;
};

struct fb_state {
    uint32_t now;
    struct fb_bus bus[AX_MAX_BUSES];
    /* host link */
    uint8_t host_in[4096];
    size_t host_in_len, host_in_pos;
    uint8_t host_out[1 << 20];
    size_t host_out_len;
    size_t host_space; /* what board_host_tx_space reports */
    uint32_t partial_writes; /* board_host_write got more than the space it was told */
    /* CAN */
    struct ax_can_frame can[4096];
    size_t can_count;
    uint32_t can_free; /* mailboxes that accept a frame (decremented per frame, tests refill) */
    bool can_unlimited;
    int led;
    uint32_t led_changes;
    uint32_t kicks;
};

extern struct fb_state fb;

/* Reset everything: buses 0..AX_MAX_BUSES-1 exist, no slaves, clock at t0, lots of room. */
void fb_reset(uint32_t t0);
/* Slaves with the given ids 1..n on a bus answering OK with `value` + id. */
void fb_add_slaves(uint8_t bus, uint8_t first_id, uint8_t n, uint8_t profile, uint32_t value);
/* Runs device_poll until fb.now reaches t_end, skipping ahead by its hint but never past the
 * next byte event: this is how the simulator drives the core. */
void fb_run_until(uint32_t t_end);
void fb_run_for(uint32_t us);
/* Sends a host->device frame (appended to the input). */
void fb_send(uint8_t type, const uint8_t *payload, size_t len);
void fb_send_raw(const uint8_t *bytes, size_t len);

/* Frames the device wrote, decoded from the output so far. Every frame must decode: a
 * partial or corrupt frame counts in fb_out.bad. */
struct fb_frame {
    uint8_t type;
    size_t len;
    uint8_t payload[AX_MAX_BODY];
};
struct fb_out {
    struct fb_frame frame[4096];
    size_t count;
    size_t bad;
};
extern struct fb_out fb_out;
void fb_collect(void);  /* decodes host_out into fb_out (from the start) */
void fb_clear_out(void);

/* The device's default layout (2 buses at 115200, ids 1..8 per arm, AirExo profile, silence
 * 1750 us, timeout 5000 us), written out as a host would send it. */
struct ax_config fb_default_config(void);
/* Index of the n-th (0-based) frame of a type in fb_out, or -1. */
int fb_find(uint8_t type, int nth);
int fb_count(uint8_t type);

#endif
