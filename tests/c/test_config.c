/* Configuration block: encode/parse round trip and every refusal, with its field, index and text. */
#include "check.h"
#include "fake_board.h"
#include "protocol.h"

#define REFUSED(cfg, fld, idx, msg)                     \
    do {                                               \
        struct ax_cfg_error e_;                        \
        CHECK(!ax_config_validate(&(cfg), &e_));       \
        CHECK_EQ(e_.field, (fld));                     \
        CHECK_EQ(e_.index, (idx));                     \
        CHECK_STR(e_.text, (msg));                     \
    } while (0)

static void test_refusals(void)
{
    struct ax_config c = fb_default_config();
    struct ax_cfg_error e;
    CHECK(ax_config_validate(&c, &e));

    c.n_buses = 0;
    REFUSED(c, AX_CFG_F_N_BUSES, 0, "config: n_buses 0 outside 1..4");
    c.n_buses = 5;
    REFUSED(c, AX_CFG_F_N_BUSES, 0, "config: n_buses 5 outside 1..4");
    c = fb_default_config();
    c.n_encoders = 17;
    REFUSED(c, AX_CFG_F_N_ENCODERS, 0, "config: n_encoders 17 above 16");
    c = fb_default_config();
    c.rate_hz = 2001;
    REFUSED(c, AX_CFG_F_RATE, 0, "config: rate_hz 2001 above 2000 (0 = one sample per sweep)");
    c.rate_hz = 2000;
    CHECK(ax_config_validate(&c, &e));

    c = fb_default_config();
    c.bus[1].baud = 0;
    REFUSED(c, AX_CFG_F_BAUD, 1, "config: bus 2: baud 0 outside 1..10000000");
    c.bus[1].baud = AX_MAX_BAUD + 1;
    REFUSED(c, AX_CFG_F_BAUD, 1, "config: bus 2: baud 10000001 outside 1..10000000");
    c = fb_default_config();
    c.bus[0].silence_us = 303; /* 3.5 chars of 10 bits at 115200 = 303.8 us */
    REFUSED(c, AX_CFG_F_SILENCE, 0, "config: bus 1: silence 303 us below 3.5 chars (304 us)");
    c.bus[0].silence_us = 304;
    CHECK(ax_config_validate(&c, &e));
    c = fb_default_config();
    c.bus[0].timeout_us = 0;
    REFUSED(c, AX_CFG_F_TIMEOUT, 0, "config: bus 1: timeout 0 us; use 1..65535");

    c = fb_default_config();
    c.enc[3].bus = 2;
    REFUSED(c, AX_CFG_F_ENC_BUS, 3, "config: encoder 4: bus index 2 not below n_buses 2");
    c = fb_default_config();
    c.enc[15].id = 0;
    REFUSED(c, AX_CFG_F_ENC_ID, 15, "config: encoder 16: id 0 outside 1..247");
    c.enc[15].id = 248;
    REFUSED(c, AX_CFG_F_ENC_ID, 15, "config: encoder 16: id 248 outside 1..247");
    c = fb_default_config();
    c.enc[0].profile = AX_PROFILE_COUNT;
    REFUSED(c, AX_CFG_F_PROFILE, 0, "config: encoder 1: unknown profile 2 (0 airexo, 1 brt)");
    c = fb_default_config();
    c.enc[9].id = 1; /* slot 8 already has id 1 on bus 1 */
    REFUSED(c, AX_CFG_F_DUP_ID, 9, "config: encoder 10: id 1 already used on its bus by encoder 9");
    /* the same id on two different buses is fine (that is the default: ids 1..8 per arm) */
    c = fb_default_config();
    CHECK(c.enc[0].id == c.enc[8].id && c.enc[0].bus != c.enc[8].bus);
    CHECK(ax_config_validate(&c, &e));
    /* every id 1..247 is accepted */
    for (unsigned id = 1; id <= 247; id += 16) {
        c = fb_default_config();
        for (unsigned s = 0; s < 16; s++) {
            c.enc[s].id = (uint8_t)(id + s > 247 ? s + 1 : id + s);
        }
        CHECK(ax_config_validate(&c, &e));
    }
    /* an empty configuration (every slot disabled) is legal */
    c = fb_default_config();
    c.n_encoders = 0;
    CHECK(ax_config_validate(&c, &e));
}

static void test_min_silence(void)
{
    CHECK_EQ(ax_min_silence_us(115200), 304);
    CHECK_EQ(ax_min_silence_us(1000000), 35);
    CHECK_EQ(ax_min_silence_us(9600), 3646);
    CHECK_EQ(ax_min_silence_us(AX_MAX_BAUD), 4);
}

static void test_parse(void)
{
    struct ax_config c = fb_default_config();
    c.rate_hz = 300;
    c.flags = AX_CFG_FLAG_CAN;
    c.enc[5].profile = AX_PROFILE_BRT;
    uint8_t p[AX_CFG_MAX_LEN + 4];
    size_t n = ax_config_encode(&c, p);
    CHECK_EQ(n, 5 + 2 * 8 + 16 * 3);
    struct ax_config d;
    struct ax_cfg_error e;
    memset(&d, 0xAA, sizeof d);
    CHECK(ax_config_parse(p, n, &d, &e));
    CHECK_EQ(d.rate_hz, 300);
    CHECK_EQ(d.flags, AX_CFG_FLAG_CAN);
    CHECK_EQ(d.bus[1].baud, 115200);
    CHECK_EQ(d.bus[1].silence_us, 1750);
    CHECK_EQ(d.bus[1].timeout_us, 5000);
    CHECK_EQ(d.enc[5].profile, AX_PROFILE_BRT);
    CHECK_EQ(d.enc[15].id, 8);
    CHECK_EQ(d.enc[15].bus, 1);

    /* failures leave the output untouched */
    struct ax_config keep = d;
    CHECK(!ax_config_parse(p, 4, &d, &e));
    CHECK_EQ(e.field, AX_CFG_F_LENGTH);
    CHECK_STR(e.text, "config: block of 4 bytes, shorter than its 5-byte header");
    CHECK(!ax_config_parse(p, n - 1, &d, &e));
    CHECK_EQ(e.field, AX_CFG_F_LENGTH);
    CHECK_STR(e.text, "config: block of 68 bytes, counts need 69");
    CHECK(!ax_config_parse(p, n + 1, &d, &e));
    CHECK_EQ(e.field, AX_CFG_F_LENGTH);
    /* an impossible count is named as such rather than as a length mismatch */
    p[1] = 17;
    CHECK(!ax_config_parse(p, n, &d, &e));
    CHECK_EQ(e.field, AX_CFG_F_N_ENCODERS);
    p[1] = 16;
    p[5 + 16 + 15 * 3 + 1] = 0; /* encoder 16 id 0 */
    CHECK(!ax_config_parse(p, n, &d, &e));
    CHECK_EQ(e.field, AX_CFG_F_ENC_ID);
    CHECK_EQ(e.index, 15);
    CHECK_STR(e.text, "config: encoder 16: id 0 outside 1..247");
    CHECK(memcmp(&keep, &d, sizeof d) == 0);
}

int main(void)
{
    test_refusals();
    test_min_silence();
    test_parse();
    return check_report("config");
}
