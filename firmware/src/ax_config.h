/*
 * In-memory form of the configuration block (wire layout in airexo_proto.h).
 * A port or the simulator reads the live one with device_config().
 */
#ifndef AX_CONFIG_H
#define AX_CONFIG_H

#include <stdint.h>

#include "airexo_proto.h"

struct ax_bus_cfg {
    uint32_t baud;
    uint16_t silence_us; /* gap before each request, measured from the last bus activity */
    uint16_t timeout_us; /* from the end of a request to a complete reply */
};

struct ax_enc_cfg {
    uint8_t bus;     /* 0..n_buses-1 */
    uint8_t id;      /* Modbus slave id, 1..247 */
    uint8_t profile; /* enum ax_profile */
};

struct ax_config {
    uint8_t n_buses;    /* 1..AX_MAX_BUSES */
    uint8_t n_encoders; /* slots 0..n_encoders-1 are used, the rest are AX_ST_DISABLED */
    uint16_t rate_hz;   /* 0 = one sample per completed sweep */
    uint8_t flags;      /* AX_CFG_FLAG_* */
    struct ax_bus_cfg bus[AX_MAX_BUSES];
    struct ax_enc_cfg enc[AX_NUM_ENCODERS];
};

/* Shortest legal silence for a baud rate: 3.5 characters of 10 bits (8N1), rounded up. */
uint32_t ax_min_silence_us(uint32_t baud);

#endif /* AX_CONFIG_H */
