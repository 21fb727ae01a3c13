/* Internal interface between the files of the STM32F405 port (not seen by the core). */
#ifndef STM32F405_PORT_H
#define STM32F405_PORT_H

#include <stdbool.h>
#include <stdint.h>

void port_init(void);           /* GPIO, host link, CAN, LED; after clock_init()          */
void port_led_tick(uint32_t ms); /* from the 1 kHz SysTick: runs the LED pattern           */
void port_watchdog_start(void);  /* IWDG, ~250 ms; board_watchdog_kick() reloads it         */
bool port_can_ok(void);          /* false when bxCAN did not answer (no CAN on this board) */

#endif
