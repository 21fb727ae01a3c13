/*
 * board.h for the STM32F405: interrupt-driven U(S)ARTs with ring buffers (the core only
 * polls, so a byte never waits on the core's loop), RS-485 driver enable, bxCAN, LED and
 * the independent watchdog.
 */
#include <stddef.h>

#include "board.h"
#include "clock.h"
#include "pins.h"
#include "port.h"
#include "regs.h"

/* ---- single-producer single-consumer byte rings (power-of-two sizes) ---- */
struct ring {
    uint8_t *buf;
    uint16_t mask;
    volatile uint16_t head; /* written by the producer only */
    volatile uint16_t tail; /* written by the consumer only */
};

static size_t ring_used(const struct ring *r)
{
    return (uint16_t)(r->head - r->tail) & r->mask;
}

static size_t ring_free(const struct ring *r)
{
    return r->mask - ring_used(r); /* one slot stays empty to tell full from empty */
}

static bool ring_put(struct ring *r, uint8_t b)
{
    uint16_t h = r->head;
    uint16_t next = (uint16_t)(h + 1u) & r->mask;
    if (next == r->tail) {
        return false;
    }
    r->buf[h] = b;
    r->head = next;
    return true;
}

static bool ring_get(struct ring *r, uint8_t *b)
{
    uint16_t t = r->tail;
    if (t == r->head) {
        return false;
    }
    *b = r->buf[t];
    r->tail = (uint16_t)(t + 1u) & r->mask;
    return true;
}

/* ---- U(S)ART ports ---- */
struct uart_port {
    struct uart_map map;
    struct ring tx, rx;
    volatile bool de_armed; /* driver on: drop it when the last stop bit has left */
    bool open;
};

#define HOST_TX_SIZE 1024u /* > 10 samples at 2 Mbaud: the core never waits on the link */
#define HOST_RX_SIZE 256u
#define BUS_TX_SIZE 32u /* one request is 8 bytes */
#define BUS_RX_SIZE 64u /* one reply is 7..9 bytes */

static uint8_t host_tx_buf[HOST_TX_SIZE], host_rx_buf[HOST_RX_SIZE];
static uint8_t bus_tx_buf[BOARD_NUM_BUSES][BUS_TX_SIZE], bus_rx_buf[BOARD_NUM_BUSES][BUS_RX_SIZE];

static struct uart_port host = {.map = BOARD_HOST_UART};
static struct uart_port buses[BOARD_NUM_BUSES];
static const struct uart_map bus_maps[BOARD_NUM_BUSES] = BOARD_BUS_UARTS;

static void gpio_mode(struct pin p, uint32_t mode, uint32_t pull)
{
    uint32_t shift = 2u * p.num;
    GPIO_MODER(p.port) = (GPIO_MODER(p.port) & ~(3u << shift)) | (mode << shift);
    GPIO_OSPEEDR(p.port) |= 3u << shift;
    GPIO_PUPDR(p.port) = (GPIO_PUPDR(p.port) & ~(3u << shift)) | (pull << shift);
    GPIO_OTYPER(p.port) &= ~(1u << p.num);
}

static void gpio_af(struct pin p, uint32_t af, uint32_t pull)
{
    uint32_t reg = p.num >> 3, shift = 4u * (p.num & 7u);
    GPIO_AFR(p.port, reg) = (GPIO_AFR(p.port, reg) & ~(0xFu << shift)) | (af << shift);
    gpio_mode(p, 2u, pull);
}

static void gpio_write(struct pin p, bool high)
{
    GPIO_BSRR(p.port) = high ? (1u << p.num) : (1u << (p.num + 16u));
}

/* BRR for `baud`: 16x oversampling where the clock allows, else 8x (USARTDIV in 1/16 or
 * 1/8 units is pclk / baud either way); refuses a rate whose error exceeds 2 % (8N1
 * tolerates ~3.7 % in total, shared with the other end). */
static bool uart_brr(uint32_t pclk, uint32_t baud, uint32_t *brr, uint32_t *over8)
{
    if (baud == 0u || baud > pclk / 8u) {
        return false;
    }
    uint32_t div = (pclk + baud / 2u) / baud;
    if (div >= 16u) {
        *brr = div;
        *over8 = 0;
    } else {
        *brr = ((div >> 3) << 4) | (div & 7u); /* OVER8: fraction is 3 bits, bit 3 stays 0 */
        *over8 = USART_CR1_OVER8;
    }
    uint32_t actual = pclk / div;
    uint32_t err = actual > baud ? actual - baud : baud - actual;
    return err <= baud / 50u;
}

static bool uart_open(struct uart_port *p, uint32_t baud)
{
    const struct clock_info *ck = clock_get();
    uint32_t brr, over8;
    if (!uart_brr(p->map.apb2 ? ck->pclk2_hz : ck->pclk1_hz, baud, &brr, &over8)) {
        return false;
    }
    uint32_t b = p->map.base;
    rcc_enable(p->map.apb2 ? &RCC_APB2ENR : &RCC_APB1ENR, p->map.en_bit);
    USART_CR1(b) = 0; /* UE off while reconfiguring */
    uint32_t s = irq_save();
    p->tx.head = p->tx.tail = 0;
    p->rx.head = p->rx.tail = 0;
    p->de_armed = false;
    irq_restore(s);
    gpio_af(p->map.tx, p->map.af, 0u);
    gpio_af(p->map.rx, p->map.af, 1u); /* pull-up: a floating receiver output reads idle */
    if (p->map.de.port != 0xFFu) {
        gpio_write(p->map.de, false);
        gpio_mode(p->map.de, 1u, 0u); /* push-pull output; an external pull-down holds it in reset */
    }
    USART_BRR(b) = brr;
    USART_CR2(b) = 0; /* 1 stop bit */
    USART_CR3(b) = 0;
    USART_CR1(b) = over8 | USART_CR1_UE | USART_CR1_TE | USART_CR1_RE | USART_CR1_RXNEIE;
    nvic_enable(p->map.irq, p->map.de.port != 0xFFu ? 1u : 2u);
    p->open = true;
    return true;
}

/* Load the data register while it is empty. On silicon that is one or two bytes (TXE
 * clears as soon as a byte is in the holding register) and the TXE interrupt does the rest;
 * QEMU 7.2 raises no TXE/TC interrupts but keeps TXE set, so there this moves everything.
 * Runs with interrupts off so it and the ISR are never both taking from the ring. */
static void uart_pump(struct uart_port *p)
{
    uint32_t b = p->map.base;
    uint32_t s = irq_save();
    uint8_t byte;
    while ((USART_SR(b) & USART_SR_TXE) && ring_get(&p->tx, &byte)) {
        USART_DR(b) = byte;
    }
    irq_restore(s);
}

static size_t uart_write(struct uart_port *p, const uint8_t *data, size_t len)
{
    size_t n = 0;
    while (n < len && ring_put(&p->tx, data[n])) {
        n++;
    }
    if (n > 0u) {
        uint32_t s = irq_save();
        USART_CR1(p->map.base) |= USART_CR1_TXEIE;
        irq_restore(s);
        uart_pump(p);
    }
    return n;
}

static size_t uart_read(struct uart_port *p, uint8_t *buf, size_t max)
{
    size_t n = 0;
    while (n < max && ring_get(&p->rx, &buf[n])) {
        n++;
    }
    return n;
}

static void uart_isr(struct uart_port *p)
{
    uint32_t b = p->map.base;
    uint32_t sr = USART_SR(b);
    if (sr & (USART_SR_RXNE | USART_SR_ORE)) {
        uint8_t byte = (uint8_t)USART_DR(b); /* also clears ORE; a full ring drops the byte */
        (void)ring_put(&p->rx, byte);
    }
    uint32_t cr1 = USART_CR1(b);
    if ((cr1 & USART_CR1_TXEIE) && (sr & USART_SR_TXE)) {
        uint8_t byte;
        if (ring_get(&p->tx, &byte)) {
            USART_DR(b) = byte;
        } else {
            /* Nothing left to load: wait for TC (last stop bit out) to release the driver. */
            cr1 = (cr1 & ~USART_CR1_TXEIE) | (p->de_armed ? USART_CR1_TCIE : 0u);
            USART_CR1(b) = cr1;
        }
    }
    if ((cr1 & USART_CR1_TCIE) && (sr & USART_SR_TC) && ring_used(&p->tx) == 0u) {
        USART_CR1(b) = cr1 & ~USART_CR1_TCIE;
        if (p->de_armed) {
            gpio_write(p->map.de, false);
            p->de_armed = false;
        }
    }
}

static void uart_isr_for(uint32_t base)
{
    if (host.map.base == base) {
        uart_isr(&host);
        return;
    }
    for (unsigned i = 0; i < BOARD_NUM_BUSES; i++) {
        if (buses[i].map.base == base) {
            uart_isr(&buses[i]);
            return;
        }
    }
}

void USART1_IRQHandler(void) { uart_isr_for(USART1_BASE); }
void USART2_IRQHandler(void) { uart_isr_for(USART2_BASE); }
void USART3_IRQHandler(void) { uart_isr_for(USART3_BASE); }
void UART4_IRQHandler(void) { uart_isr_for(UART4_BASE); }
void UART5_IRQHandler(void) { uart_isr_for(UART5_BASE); }
void USART6_IRQHandler(void) { uart_isr_for(USART6_BASE); }

/* ---- RS-485 buses ---- */
bool board_bus_open(uint8_t bus, uint32_t baud)
{
    if (bus >= BOARD_NUM_BUSES) {
        return false;
    }
    struct uart_port *p = &buses[bus];
    p->map = bus_maps[bus];
    p->tx = (struct ring){bus_tx_buf[bus], BUS_TX_SIZE - 1u, 0, 0};
    p->rx = (struct ring){bus_rx_buf[bus], BUS_RX_SIZE - 1u, 0, 0};
    return uart_open(p, baud);
}

void board_bus_set_driver(uint8_t bus, bool enable)
{
    if (bus >= BOARD_NUM_BUSES || !buses[bus].open) {
        return;
    }
    struct uart_port *p = &buses[bus];
    uint32_t s = irq_save();
    p->de_armed = enable;
    gpio_write(p->map.de, enable);
    irq_restore(s);
}

size_t board_bus_write(uint8_t bus, const uint8_t *data, size_t len)
{
    return (bus < BOARD_NUM_BUSES && buses[bus].open) ? uart_write(&buses[bus], data, len) : 0u;
}

bool board_bus_tx_done(uint8_t bus)
{
    if (bus >= BOARD_NUM_BUSES || !buses[bus].open) {
        return true;
    }
    uart_pump(&buses[bus]);
    /* TC is cleared by the SR-read-then-DR-write of every byte loaded, so with the ring
     * empty it means the last stop bit has left. */
    return ring_used(&buses[bus].tx) == 0u && (USART_SR(buses[bus].map.base) & USART_SR_TC) != 0u;
}

size_t board_bus_read(uint8_t bus, uint8_t *buf, size_t max)
{
    return (bus < BOARD_NUM_BUSES && buses[bus].open) ? uart_read(&buses[bus], buf, max) : 0u;
}

void board_bus_flush_rx(uint8_t bus)
{
    if (bus < BOARD_NUM_BUSES) {
        buses[bus].rx.tail = buses[bus].rx.head; /* the consumer may move tail at any time */
    }
}

/* ---- host link ---- */
size_t board_host_tx_space(void)
{
    uart_pump(&host);
    return ring_free(&host.tx);
}

size_t board_host_write(const uint8_t *data, size_t len)
{
    return uart_write(&host, data, len);
}

size_t board_host_read(uint8_t *buf, size_t max)
{
    return uart_read(&host, buf, max);
}

/* ---- bxCAN 1 at 1 Mbit/s, transmit only ---- */
#define CAN_POLLS 200000u /* leaving init mode needs 11 recessive bits: ~11 µs on a live bus */
static bool can_ok;

static bool can_wait(uint32_t mask, uint32_t value)
{
    for (uint32_t i = 0; i < CAN_POLLS; i++) {
        if ((CAN_MSR & mask) == value) {
            return true;
        }
    }
    return false;
}

static void can_init(void)
{
    uint32_t pclk1 = clock_get()->pclk1_hz, brp = 1, tq = 0;
    for (; brp <= 64u; brp++) { /* 8..19 time quanta per bit (TS1 <= 16), integer */
        if (pclk1 % (brp * 1000000u) == 0u && pclk1 / (brp * 1000000u) <= 19u) {
            tq = pclk1 / (brp * 1000000u);
            break;
        }
    }
    if (tq < 8u) {
        return;
    }
    rcc_enable(&RCC_APB1ENR, RCC_APB1ENR_CAN1);
    gpio_af(BOARD_CAN_RX, BOARD_CAN_AF, 1u);
    gpio_af(BOARD_CAN_TX, BOARD_CAN_AF, 0u);
    CAN_MCR = CAN_MCR_INRQ; /* leave sleep, request init */
    if (!can_wait(CAN_MSR_INAK, CAN_MSR_INAK)) {
        return; /* no bxCAN answering (QEMU models none): CAN stays off */
    }
    /* TS2 = 2 tq, the rest in TS1: sample point 85.7 % at 42 MHz (14 tq), 87.5 % at 16. */
    CAN_BTR = (brp - 1u) | ((tq - 4u) << 16) | (1u << 20) | (0u << 24);
    CAN_MCR = CAN_MCR_ABOM | CAN_MCR_TXFP; /* mailboxes in request order: frames stay in sequence */
    can_ok = can_wait(CAN_MSR_INAK, 0u);
}

bool port_can_ok(void)
{
    return can_ok;
}

bool board_can_send(uint16_t id, const uint8_t *data, uint8_t len)
{
    uint32_t tsr = CAN_TSR;
    if (!can_ok || len > 8u || id > 0x7FFu || (tsr & (7u * CAN_TSR_TME0)) == 0u) {
        return false;
    }
    uint32_t m = (tsr >> CAN_TSR_CODE_SHIFT) & 3u; /* the hardware names a free mailbox */
    uint32_t lo = 0, hi = 0;
    for (uint8_t i = 0; i < len; i++) {
        if (i < 4u) {
            lo |= (uint32_t)data[i] << (8u * i);
        } else {
            hi |= (uint32_t)data[i] << (8u * (i - 4u));
        }
    }
    CAN_TDTR(m) = len;
    CAN_TDLR(m) = lo;
    CAN_TDHR(m) = hi;
    CAN_TIR(m) = ((uint32_t)id << CAN_TIR_STID_SHIFT) | CAN_TIR_TXRQ;
    return true;
}

/* ---- LED: 8 slots of 250 ms, one bit per slot, updated from SysTick and each kick ---- */
static volatile uint8_t led_mask = 0x01u;

void board_led(enum board_led_pattern pattern)
{
    static const uint8_t masks[] = {
        [BOARD_LED_STREAMING] = 0x33u,     /* 1 Hz, even blink           */
        [BOARD_LED_IDLE] = 0x01u,          /* short flash every 2 s      */
        [BOARD_LED_ENCODER_FAULT] = 0x55u, /* 2 Hz, fast blink           */
        [BOARD_LED_CONFIG_ERROR] = 0x05u,  /* double flash every 2 s     */
    };
    if ((unsigned)pattern < sizeof masks / sizeof masks[0]) {
        led_mask = masks[pattern];
    }
}

void port_led_tick(uint32_t ms)
{
    bool on = (led_mask >> ((ms / 250u) & 7u)) & 1u;
    gpio_write(BOARD_LED_PIN, on == (bool)BOARD_LED_ACTIVE_HIGH);
}

/* ---- independent watchdog ---- */
void port_watchdog_start(void)
{
    IWDG_KR = IWDG_KEY_START; /* starts the LSI too */
    IWDG_KR = IWDG_KEY_UNLOCK;
    IWDG_PR = 3u;    /* LSI (~32 kHz) / 32 = ~1 kHz */
    IWDG_RLR = 250u; /* ~250 ms (170..470 ms over the LSI's spread) */
    for (uint32_t i = 0; i < 100000u && IWDG_SR != 0u; i++) {
        /* the new values take effect once the LSI domain has them */
    }
    IWDG_KR = IWDG_KEY_RELOAD;
}

void board_watchdog_kick(void)
{
    IWDG_KR = IWDG_KEY_RELOAD;
    port_led_tick(board_micros() / 1000u);
}

const char *board_name(void)
{
    return BOARD_NAME;
}

void port_init(void)
{
    rcc_enable(&RCC_AHB1ENR, RCC_AHB1ENR_GPIOA | RCC_AHB1ENR_GPIOB | RCC_AHB1ENR_GPIOC | RCC_AHB1ENR_GPIOD);
    gpio_write(BOARD_LED_PIN, !BOARD_LED_ACTIVE_HIGH);
    gpio_mode(BOARD_LED_PIN, 1u, 0u);
    host.tx = (struct ring){host_tx_buf, HOST_TX_SIZE - 1u, 0, 0};
    host.rx = (struct ring){host_rx_buf, HOST_RX_SIZE - 1u, 0, 0};
    (void)uart_open(&host, BOARD_HOST_BAUD);
    can_init();
}
