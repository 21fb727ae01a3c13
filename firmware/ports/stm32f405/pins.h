/*
 * Pin map of the boards this port supports (firmware/README.md has the wiring).
 * A build selects one with -DAIREXO_BOARD_FEATHER_F405; the default is a generic
 * STM32F405RG board, which is also what QEMU's netduinoplus2 runs.
 */
#ifndef STM32F405_PINS_H
#define STM32F405_PINS_H

#include <stdint.h>

#include "regs.h"

struct pin {
    uint8_t port; /* GPIO_PORT_A.. */
    uint8_t num;  /* 0..15 */
};

struct uart_map {
    uint32_t base;
    uint8_t irq;
    uint8_t apb2; /* 1: clocked from APB2 (USART1/6), 0: APB1 */
    uint8_t af;   /* alternate function number of tx/rx */
    uint32_t en_bit;
    struct pin tx, rx, de;
};

#if defined(AIREXO_BOARD_FEATHER_F405)
/* Adafruit Feather STM32F405 Express: 12 MHz crystal, red LED on PC1 (D13). Only USART1,
 * USART3 and USART6 reach the headers, so the two arm buses use USART3 and USART6. */
#define BOARD_NAME "feather-f405"
#define BOARD_HSE_HZ 12000000u
#define BOARD_NUM_BUSES 2u
#define BOARD_LED_PIN ((struct pin){GPIO_PORT_C, 1})
#define BOARD_LED_ACTIVE_HIGH 1
#define BOARD_HOST_UART                                                                          \
    {USART1_BASE, IRQ_USART1, 1, 7, RCC_APB2ENR_USART1, {GPIO_PORT_B, 6}, {GPIO_PORT_B, 7}, {0xFF, 0}}
#define BOARD_BUS_UARTS                                                                          \
    {                                                                                            \
        {USART3_BASE, IRQ_USART3, 0, 7, RCC_APB1ENR_USART3, {GPIO_PORT_B, 10}, {GPIO_PORT_B, 11},  \
         {GPIO_PORT_C, 3}},                                                                      \
        {USART6_BASE, IRQ_USART6, 1, 8, RCC_APB2ENR_USART6, {GPIO_PORT_C, 6}, {GPIO_PORT_C, 7},    \
         {GPIO_PORT_C, 2}},                                                                      \
    }
#else
/* Generic STM32F405RG board (LQFP64), 8 MHz crystal, LED on PC13 to 3V3 (active low).
 * Bus order is the QEMU -serial order after USART1: USART2, USART3, UART4, UART5. */
#define BOARD_NAME "stm32f405"
#ifndef BOARD_HSE_HZ
#define BOARD_HSE_HZ 8000000u
#endif
#define BOARD_NUM_BUSES 4u
#define BOARD_LED_PIN ((struct pin){GPIO_PORT_C, 13})
#define BOARD_LED_ACTIVE_HIGH 0
#define BOARD_HOST_UART                                                                          \
    {USART1_BASE, IRQ_USART1, 1, 7, RCC_APB2ENR_USART1, {GPIO_PORT_A, 9}, {GPIO_PORT_A, 10}, {0xFF, 0}}
#define BOARD_BUS_UARTS                                                                          \
    {                                                                                            \
        {USART2_BASE, IRQ_USART2, 0, 7, RCC_APB1ENR_USART2, {GPIO_PORT_A, 2}, {GPIO_PORT_A, 3},    \
         {GPIO_PORT_C, 0}},                                                                      \
        {USART3_BASE, IRQ_USART3, 0, 7, RCC_APB1ENR_USART3, {GPIO_PORT_B, 10}, {GPIO_PORT_B, 11},  \
         {GPIO_PORT_C, 1}},                                                                      \
        {UART4_BASE, IRQ_UART4, 0, 8, RCC_APB1ENR_UART4, {GPIO_PORT_C, 10}, {GPIO_PORT_C, 11},     \
         {GPIO_PORT_C, 2}},                                                                      \
        {UART5_BASE, IRQ_UART5, 0, 8, RCC_APB1ENR_UART5, {GPIO_PORT_C, 12}, {GPIO_PORT_D, 2},      \
         {GPIO_PORT_C, 3}},                                                                      \
    }
#endif

/* CAN1 on PB8 (RX) / PB9 (TX), AF9, on both boards (Feather D9/D10). */
#define BOARD_CAN_RX ((struct pin){GPIO_PORT_B, 8})
#define BOARD_CAN_TX ((struct pin){GPIO_PORT_B, 9})
#define BOARD_CAN_AF 9u

#ifndef BOARD_HOST_BAUD
#define BOARD_HOST_BAUD 2000000u /* FT232H / CP2102N class USB-serial adapters */
#endif

#endif /* STM32F405_PINS_H */
