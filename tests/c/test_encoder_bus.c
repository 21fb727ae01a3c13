/* The bus state machine on its own: phases, deadlines, sweep bounds, stuck UART, chatter,
 * echo of our own request, refused bus, and what a slot reports between samples. */
#include "check.h"
#include "encoder_bus.h"
#include "fake_board.h"

static struct ax_buses B;

static struct ax_config one_bus(uint8_t n_enc)
{
    struct ax_config c;
    memset(&c, 0, sizeof c);
    c.n_buses = 1;
    c.n_encoders = n_enc;
    c.bus[0] = (struct ax_bus_cfg){115200, 1750, 5000};
    for (uint8_t s = 0; s < n_enc; s++) {
        c.enc[s] = (struct ax_enc_cfg){0, (uint8_t)(s + 1), AX_PROFILE_AIREXO};
    }
    return c;
}

static void at(uint32_t t)
{
    fb.now = t;
    ax_buses_poll(&B, t);
}

static void schedule_rx(uint8_t bus, uint32_t t, uint8_t byte)
{
    struct fb_bus *b = &fb.bus[bus];
    size_t i = (b->rx_head + b->rx_count) % FB_RX_MAX;
    b->rx[i] = byte;
    b->rx_at[i] = t;
    b->rx_count++;
}

static void test_phases_and_deadlines(void)
{
    const uint32_t T = 0xFFFFF000u; /* the clock wraps during this test */
    fb_reset(T);
    struct ax_config c = one_bus(1);
    ax_buses_configure(&B, &c);
    CHECK_EQ(ax_buses_open(&B, T), -1);
    CHECK(ax_buses_have_work(&B));
    CHECK_EQ(ax_buses_next_deadline(&B, T), AX_NO_DEADLINE); /* no sweep yet */
    ax_buses_start_sweep(&B, T);
    CHECK(ax_buses_sweep_active(&B));
    CHECK_EQ(B.sweep_start_us, T);
    CHECK_EQ(ax_buses_next_deadline(&B, T), 1750);
    at(T + 1000);
    CHECK_EQ(B.bus[0].phase, AX_BUS_SILENCE);
    CHECK_EQ(ax_buses_next_deadline(&B, T + 1000), 750);
    at(T + 1749);
    CHECK_EQ(fb.bus[0].requests, 0); /* not one microsecond early */
    at(T + 1750);
    CHECK_EQ(fb.bus[0].requests, 1);
    CHECK_EQ(B.bus[0].phase, AX_BUS_TX);
    CHECK(fb.bus[0].driver);
    /* 8 bytes of 10 bits at 115200 = 694.4 us: the hint must not sleep past the end (696 here) */
    CHECK_EQ(ax_buses_next_deadline(&B, T + 1750), 695);
    at(T + 1750 + 695);
    CHECK_EQ(B.bus[0].phase, AX_BUS_TX);
    at(T + 1750 + 696);
    CHECK_EQ(B.bus[0].phase, AX_BUS_RX);
    CHECK(!fb.bus[0].driver);
    const uint32_t cap = T + 1750 + 696;
    CHECK_EQ(ax_buses_next_deadline(&B, cap + 100), 4900);
    at(cap + 4999); /* no slave: nothing arrives */
    CHECK(ax_buses_sweep_active(&B));
    fb.now = cap + 5000;
    CHECK(ax_buses_poll(&B, cap + 5000)); /* this call completes the sweep */
    CHECK(!ax_buses_sweep_active(&B));
    CHECK_EQ(B.sweep_end_us, cap + 5000);
    CHECK_EQ(B.sweeps, 1);
    CHECK_EQ(ax_buses_next_deadline(&B, cap + 5000), AX_NO_DEADLINE);
    CHECK_EQ(ax_buses_take_status(&B, 0), AX_ST_TIMEOUT);
    CHECK_EQ(B.by_status[AX_ST_TIMEOUT], 1);
    CHECK_EQ(B.faults[0], 1);
}

static void test_reply_completes_in_one_call(void)
{
    fb_reset(100);
    fb_add_slaves(0, 1, 2, AX_PROFILE_AIREXO, 0x300);
    struct ax_config c = one_bus(2);
    ax_buses_configure(&B, &c);
    ax_buses_open(&B, 100);
    ax_buses_start_sweep(&B, 100);
    at(100 + 1750);
    at(100 + 1750 + 696);
    const uint32_t cap = 100 + 1750 + 696;
    /* reply: turnaround 20 + 7 bytes of 87 us */
    at(cap + 20 + 6 * 87);
    CHECK_EQ(B.bus[0].phase, AX_BUS_RX);
    at(cap + 20 + 7 * 87);
    CHECK_EQ(B.bus[0].phase, AX_BUS_SILENCE); /* classified in the call that got the last byte */
    CHECK_EQ(B.slot[0].last_status, AX_ST_OK);
    CHECK_EQ(B.slot[0].angle, 0x301 << 4);
    CHECK_EQ(B.slot[0].t_good, cap); /* capture = end of the request */
    CHECK_EQ(ax_buses_next_deadline(&B, cap + 20 + 7 * 87), 1750);
}

static void test_take_status_semantics(void)
{
    fb_reset(0);
    struct ax_config c = one_bus(3);
    ax_buses_configure(&B, &c);
    ax_buses_open(&B, 0);
    CHECK_EQ(ax_buses_take_status(&B, 0), AX_ST_STALE);    /* never read: not OK */
    CHECK_EQ(ax_buses_take_status(&B, 3), AX_ST_DISABLED); /* beyond n_encoders */
    CHECK_EQ(ax_buses_take_status(&B, 15), AX_ST_DISABLED);
    B.slot[0].attempted = true;
    B.slot[0].last_status = AX_ST_OK;
    B.slot[0].has_good = true;
    CHECK_EQ(ax_buses_take_status(&B, 0), AX_ST_OK);
    CHECK_EQ(ax_buses_take_status(&B, 0), AX_ST_STALE); /* the same read is not fresh twice */
    B.slot[1].attempted = true;
    B.slot[1].last_status = AX_ST_BAD_CRC;
    CHECK_EQ(ax_buses_take_status(&B, 1), AX_ST_BAD_CRC);
    /* no new attempt: the fault stays shown (STALE would claim the last read was good) */
    CHECK_EQ(ax_buses_take_status(&B, 1), AX_ST_BAD_CRC);
}

static void test_stuck_uart_times_out(void)
{
    fb_reset(0);
    fb_add_slaves(0, 1, 1, AX_PROFILE_AIREXO, 0);
    fb.bus[0].tx_stuck = true;
    struct ax_config c = one_bus(1);
    ax_buses_configure(&B, &c);
    ax_buses_open(&B, 0);
    ax_buses_start_sweep(&B, 0);
    at(1750);
    CHECK(fb.bus[0].driver);
    CHECK_EQ(B.bus[0].tx_us, 695);
    at(1750 + 695 + 4999); /* gives up timeout_us after the request should have left */
    CHECK(ax_buses_sweep_active(&B));
    at(1750 + 695 + 5000);
    CHECK(!ax_buses_sweep_active(&B));
    CHECK(!fb.bus[0].driver); /* the line is released */
    CHECK_EQ(ax_buses_take_status(&B, 0), AX_ST_TIMEOUT);
}

static void test_chatter_restarts_silence_and_echo_is_flushed(void)
{
    fb_reset(0);
    fb_add_slaves(0, 1, 1, AX_PROFILE_AIREXO, 0x0AB);
    struct ax_config c = one_bus(1);
    ax_buses_configure(&B, &c);
    ax_buses_open(&B, 0);
    ax_buses_start_sweep(&B, 0);
    schedule_rx(0, 1000, 0x55); /* someone still talking 1 ms into our gap */
    at(1000);
    at(1750);
    CHECK_EQ(fb.bus[0].requests, 0);
    at(2749);
    CHECK_EQ(fb.bus[0].requests, 0);
    /* the request goes out 1750 us after the last byte; its echo (a transceiver with the
     * receiver always on) arrives while we transmit and must not be taken as the reply */
    at(2750);
    CHECK_EQ(fb.bus[0].requests, 1);
    for (uint32_t k = 0; k < 8; k++) {
        schedule_rx(0, 2750 + 87 * (k + 1) - 1, fb.bus[0].req[k]);
    }
    /* schedule_rx appends after the reply, so reorder: move the echo first */
    struct fb_bus *b = &fb.bus[0];
    uint8_t tmp[32];
    uint32_t tat[32];
    size_t n = b->rx_count;
    for (size_t i = 0; i < n; i++) {
        tmp[i] = b->rx[(b->rx_head + i) % FB_RX_MAX];
        tat[i] = b->rx_at[(b->rx_head + i) % FB_RX_MAX];
    }
    b->rx_count = 0;
    for (size_t i = 7; i < n; i++) {
        schedule_rx(0, tat[i], tmp[i]);
    }
    for (size_t i = 0; i < 7; i++) {
        schedule_rx(0, tat[i], tmp[i]);
    }
    at(2750 + 696);
    for (uint32_t t = 2750 + 696; t < 2750 + 696 + 700; t += 10) {
        at(t);
    }
    CHECK(!ax_buses_sweep_active(&B));
    CHECK_EQ(ax_buses_take_status(&B, 0), AX_ST_OK);
    CHECK_EQ(B.slot[0].angle, 0x0AC << 4);
}

static void test_refused_bus(void)
{
    fb_reset(0);
    fb.bus[1].exists = false;
    struct ax_config c = one_bus(2);
    c.n_buses = 2;
    c.bus[1] = c.bus[0];
    c.enc[1].bus = 1;
    ax_buses_configure(&B, &c);
    CHECK_EQ(ax_buses_open(&B, 0), 1);
    CHECK(ax_buses_have_work(&B)); /* bus 0 still has a slot */
    CHECK_EQ(ax_buses_take_status(&B, 1), AX_ST_TIMEOUT);
    c.enc[0].bus = 1;
    ax_buses_configure(&B, &c);
    ax_buses_open(&B, 0);
    CHECK(!ax_buses_have_work(&B));
}

int main(void)
{
    test_phases_and_deadlines();
    test_reply_completes_in_one_call();
    test_take_status_semantics();
    test_stuck_uart_times_out();
    test_chatter_restarts_silence_and_echo_is_flushed();
    test_refused_bus();
    return check_report("encoder_bus");
}
